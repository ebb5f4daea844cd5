//! One definition of what the host and the shaders share: each uniform struct is declared once,
//! in Rust ([`gpu_struct!`](crate::gpu_struct)), and its WGSL declaration is generated from the same field list;
//! each enum knob's codes are declared once ([`gpu_enum!`](crate::gpu_enum)), as the function that fills the
//! uniform and the named WGSL constants the shaders compare with. The shader tests reflect every
//! generated struct with naga and check each field's offset against the Rust struct's.

use std::fmt::Write;

/// A Rust type the shaders read, and its WGSL spelling.
pub trait WgslType {
    /// The WGSL type of the same layout.
    const WGSL: &'static str;
}

impl WgslType for u32 {
    const WGSL: &'static str = "u32";
}

impl WgslType for f32 {
    const WGSL: &'static str = "f32";
}

impl WgslType for [f32; 3] {
    const WGSL: &'static str = "vec3<f32>";
}

impl WgslType for [u32; 3] {
    const WGSL: &'static str = "vec3<u32>";
}

impl WgslType for [f32; 4] {
    const WGSL: &'static str = "vec4<f32>";
}

impl WgslType for [[f32; 4]; 4] {
    const WGSL: &'static str = "mat4x4<f32>";
}

impl WgslType for [[f32; 4]; 9] {
    const WGSL: &'static str = "array<vec4<f32>, 9>";
}

/// A field of a [`GpuStruct`]: its name, its WGSL type and its byte offset in the Rust struct.
pub type GpuField = (&'static str, &'static str, usize);

/// A struct the host writes into a buffer and a shader reads, declared with [`gpu_struct!`](crate::gpu_struct).
pub trait GpuStruct: bytemuck::Pod {
    /// The struct's name, in Rust and WGSL.
    const NAME: &'static str;
    /// Its fields, in order.
    const FIELDS: &'static [GpuField];

    /// The WGSL declaration of the struct.
    fn wgsl() -> String {
        let mut text = format!("struct {} {{\n", Self::NAME);
        for (name, ty, _) in Self::FIELDS {
            let _ = writeln!(text, "    {name}: {ty},");
        }
        text + "}\n"
    }
}

/// Declares a uniform struct once: the `repr(C)` Rust struct (`Pod`, every field public) and its
/// [`GpuStruct`] description, from which the WGSL declaration is generated. Padding is spelled
/// out as fields, so that the Rust layout is WGSL's (the shader tests check every offset).
#[macro_export]
#[doc(hidden)]
macro_rules! gpu_struct {
    ($(#[$meta:meta])* $vis:vis struct $name:ident { $($(#[$field_meta:meta])* $field:ident: $ty:ty,)* }) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
        $vis struct $name {
            $($(#[$field_meta])* pub $field: $ty,)*
        }

        impl $crate::layout::GpuStruct for $name {
            const NAME: &'static str = stringify!($name);
            const FIELDS: &'static [$crate::layout::GpuField] = &[
                $((stringify!($field), <$ty as $crate::layout::WgslType>::WGSL, std::mem::offset_of!($name, $field)),)*
            ];
        }
    };
}

/// The layout of a [`GpuStruct`], for the shader tests.
#[derive(Clone, Copy, Debug)]
pub struct StructLayout {
    /// The struct's name.
    pub name: &'static str,
    /// Its fields.
    pub fields: &'static [GpuField],
    /// Its size in bytes.
    pub size: usize,
}

impl StructLayout {
    /// The layout of `T`.
    pub fn of<T: GpuStruct>() -> StructLayout {
        StructLayout {
            name: T::NAME,
            fields: T::FIELDS,
            size: std::mem::size_of::<T>(),
        }
    }
}

/// Declares the codes of an enum the shaders branch on, once: `fn $code(value) -> u32` (the
/// uniform's value; the match is exhaustive, so a new variant needs its code) and `$constants`,
/// the `(WGSL constant name, code)` pairs that [`u32_constants`] declares for the shaders.
#[macro_export]
#[doc(hidden)]
macro_rules! gpu_enum {
    (
        $(#[$meta:meta])*
        $code:ident, $constants:ident: $enum:ty { $($variant:pat => $name:ident = $value:literal,)* }
    ) => {
        $(#[$meta])*
        pub fn $code(value: $enum) -> u32 {
            match value {
                $($variant => $value,)*
            }
        }

        /// The WGSL constants of these codes, by name.
        pub const $constants: &[(&str, u32)] = &[$((stringify!($name), $value),)*];
    };
}

/// WGSL declarations of `u32` constants.
pub fn u32_constants(constants: &[(&str, u32)]) -> String {
    constants.iter().fold(String::new(), |mut text, (name, value)| {
        let _ = writeln!(text, "const {name}: u32 = {value}u;");
        text
    })
}

/// WGSL declarations of `f32` constants, printed so that WGSL reads back the same `f32`.
pub fn f32_constants(constants: &[(&str, f32)]) -> String {
    constants.iter().fold(String::new(), |mut text, (name, value)| {
        // `{:?}` is the shortest text that parses back to the same f32.
        let _ = writeln!(text, "const {name}: f32 = {value:?};");
        text
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    gpu_struct! {
        /// Scalars, padding and a vector.
        struct Probe {
            a: u32,
            b: f32,
            _pad0: u32,
            _pad1: u32,
            c: [f32; 4],
        }
    }

    #[test]
    fn the_wgsl_declaration_lists_the_rust_fields_in_order() {
        assert_eq!(
            Probe::wgsl(),
            "struct Probe {\n    a: u32,\n    b: f32,\n    _pad0: u32,\n    _pad1: u32,\n    c: vec4<f32>,\n}\n"
        );
        assert_eq!(Probe::FIELDS.iter().map(|f| f.2).collect::<Vec<_>>(), [0, 4, 8, 12, 16]);

        assert_eq!(f32_constants(&[("E", 0.01)]), "const E: f32 = 0.01;\n");
        assert_eq!(u32_constants(&[("A", 3)]), "const A: u32 = 3u;\n");
    }
}
