//! # ssrao-core
//!
//! The CPU reference of screen-space ray-cast ambient occlusion (Varetto, *Notes on Real-time
//! Ambient Occlusion with screen space ray-casting*, 2009): camera conventions, the G-buffer, every
//! parameter of the note and of its author's implementation, the AO kernel, the edge-aware blur,
//! the shading modes, silhouette outlines and error metrics. No GPU dependency.
//!
//! Output convention: AO images hold **ambient accessibility**, 1 = open, 0 = fully occluded.

pub mod blur;
pub mod camera;
pub mod depth_input;
pub mod directions;
pub mod gbuffer;
pub mod kernel;
pub mod metrics;
pub mod outline;
pub mod params;
pub mod shading;
pub mod supersample;

pub use blur::{blur_ao, BlurParams};
pub use camera::{Camera, Projection};
pub use gbuffer::{bend_to_eye, crop_window, denoise_depth, face_eye, GBuffer, MIN_EYE_COS};
pub use kernel::{
    compute_ao, compute_ao_into, compute_ao_with_stats, integration_radius, tap_distances, tap_distances_jittered,
    vertex_ao, AoError, AoImage, AoKernel, AoStats, Radius,
};
pub use metrics::{compare, ErrorMetrics};
pub use outline::Outline;
pub use params::{
    AoParams, ComputeSpace, DirectionLayout, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping,
    ParamError, Preset, RadiusMode, Resolution,
};
pub use shading::{composite, LightProbe, ShadingMode, PROBES};
pub use supersample::box_downsample;
