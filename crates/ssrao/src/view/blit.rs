//! The viewer's display pass: its uniform struct and the codes of the buffer shown, each defined
//! once here (their WGSL generated, as ssrao-wgpu's are), and the module composed from them and
//! `blit.wgsl`.

use super::Shown;
use ssrao_wgpu::layout::{f32_constants, u32_constants, GpuStruct};

ssrao_wgpu::gpu_struct! {
    /// What the display pass reads (WGSL `u` in `blit.wgsl`).
    pub(crate) struct BlitUniforms {
        /// [`shown_code`]: the buffer shown.
        mode: u32,
        depth_min: f32,
        depth_max: f32,
        /// Guard band: the frame is the window of the targets offset by this.
        guard: u32,
        /// The 3D view's first column in the window (right of the panel).
        view_left: u32,
        /// Frame pixels per window pixel (the render scale; 1 at full size).
        frame_per_view_x: f32,
        frame_per_view_y: f32,
        _pad0: u32,
    }
}

ssrao_wgpu::gpu_enum! {
    /// The code of the buffer shown.
    shown_code, SHOWN_CONSTANTS: Shown {
        Shown::Final => SHOWN_FINAL = 0,
        Shown::Ao => SHOWN_AO = 1,
        Shown::Depth => SHOWN_DEPTH = 2,
        Shown::Normal => SHOWN_NORMAL = 3,
    }
}

/// The value (display-encoded) of the background in the AO view: mid-grey, against which both
/// the open (white) and the occluded (dark) parts of the object stand out.
pub(crate) const AO_VIEW_BACKGROUND: f32 = 0.5;

/// The display pass's WGSL module.
pub(crate) fn source() -> String {
    u32_constants(SHOWN_CONSTANTS)
        + &f32_constants(&[("AO_VIEW_BACKGROUND", AO_VIEW_BACKGROUND)])
        + &BlitUniforms::wgsl()
        + include_str!("blit.wgsl")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The module validates with naga (no GPU needed), its uniform struct has the Rust layout,
    /// and the buffer shown is compared by name.
    #[test]
    fn the_display_module_validates_with_the_rust_layout() {
        let source = source();
        let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}", e.emit_to_string(&source)));
        let (members, span) = module
            .types
            .iter()
            .find_map(|(_, ty)| match (&ty.name, &ty.inner) {
                (Some(name), naga::TypeInner::Struct { members, span }) if name == "BlitUniforms" => {
                    Some((members.clone(), *span))
                }
                _ => None,
            })
            .expect("BlitUniforms is declared");
        assert_eq!(span as usize, std::mem::size_of::<BlitUniforms>());
        assert_eq!(members.len(), BlitUniforms::FIELDS.len());
        for (member, (name, _, offset)) in members.iter().zip(BlitUniforms::FIELDS) {
            assert_eq!(member.name.as_deref(), Some(*name));
            assert_eq!(member.offset as usize, *offset, "{name}");
        }
        assert!(!include_str!("blit.wgsl").contains("case 1u"));
    }
}
