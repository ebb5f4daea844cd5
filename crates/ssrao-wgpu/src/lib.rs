//! The ssrao pipeline on wgpu — the note's two passes as a real-time GPU technique — and a
//! drop-in AO pass for other wgpu applications.
//!
//! - Pass 1, [`GBufferPass`]: multiple render targets (linear depth, view-space position,
//!   view-space normal, albedo) for triangle meshes, ray-cast sphere impostors (atoms), cylinder
//!   impostors (bonds) and volumes ray-marched to an isosurface.
//! - Pass 2, [`AoPass`]: the AO kernel in a compute shader, the WGSL twin of
//!   [`ssrao_core::compute_ao`] with every option of [`ssrao_core::AoParams`].
//! - Pass 3, [`BlurPass`]: the edge-aware separable blur ([`ssrao_core::blur_ao`]).
//! - Pass 4, [`CompositePass`]: shading x AO ([`ssrao_core::composite`]).
//! - [`VertexAoPass`]: the author's per-vertex variant (AO at mesh vertices, interpolated).
//!
//! [`Renderer`] chains them for `ssrao render --backend gpu`, reading results back into the
//! core's CPU types so the same files come out of both backends. Every shader names the CPU
//! function it mirrors; the tests compare the two on real scenes.
//!
//! Another application uses [`AoPass`] alone: hand it a depth texture (standard or reverse-Z,
//! perspective or orthographic, optional normals) and the projection, get an AO texture back.
//! See `examples/aopass.rs`. The G-buffer passes, [`Renderer`] and the per-vertex variant need
//! ssrao's scenes and sit behind the default feature `scene`; with `default-features = false`
//! the crate depends on `ssrao-core` and wgpu alone (no file parsers).

mod ao_pass;
mod context;
#[cfg(feature = "scene")]
mod gbuffer_pass;
mod half_pass;
#[doc(hidden)]
pub mod layout;
mod post;
mod readback;
#[cfg(feature = "scene")]
mod renderer;
#[doc(hidden)]
pub mod shaders;
mod uniforms;
#[cfg(feature = "scene")]
mod vertex_ao;

pub use ao_pass::{AoInputs, AoPass, DepthConvention, DepthInput, AO_FORMAT};
pub use context::{GpuContext, NO_GPU_ENV};
#[cfg(feature = "scene")]
pub use gbuffer_pass::{GBufferPass, GBufferTargets, SceneGpu, ALBEDO_FORMAT, NORMAL_FORMAT};
pub use post::{BlurPass, CompositePass, COLOR_FORMAT};
pub use readback::{read_region, read_texture};
#[cfg(feature = "scene")]
pub use renderer::{FrameOutput, FrameSource, PassTimings, RenderOptions, Renderer};
#[doc(hidden)]
pub use uniforms::uniform_layouts;
pub use uniforms::ViewInfo;
#[cfg(feature = "scene")]
pub use vertex_ao::VertexAoPass;

/// Why the GPU path could not run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter was found (or the GPU was disabled with [`NO_GPU_ENV`]).
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The adapter refused to create a device.
    #[error("could not create a GPU device: {0}")]
    Device(String),
    /// AO parameters or inputs the kernel rejects.
    #[error(transparent)]
    Ao(#[from] ssrao_core::AoError),
    /// A frame larger than the device allows, or a scene the GPU path cannot hold.
    #[error("{0}")]
    Limits(String),
    /// Reading results back from the GPU failed.
    #[error("GPU readback failed: {0}")]
    Readback(String),
    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error: {0}")]
    Wgpu(String),
}
