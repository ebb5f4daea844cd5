//! The shaders' uniform structs (declared once, their WGSL generated: [`crate::layout`]) and the
//! codes of the enum knobs, filled from the core's types.

use crate::layout::StructLayout;
use crate::{gpu_enum, gpu_struct};
use glam::Mat4;
use ssrao_core::directions::direction_sets;
use ssrao_core::directions::step_jitter;
use ssrao_core::kernel::RADIUS_QUANTUM;
use ssrao_core::params::{
    ComputeSpace, DirectionLayout, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping, RadiusMode,
};
use ssrao_core::{tap_distances_jittered, AoParams, Camera, ShadingMode};

/// What the screen-space passes need to know about the camera: the viewport and the
/// projection's half extents (the tangents of the half field of view, or the half sizes of an
/// orthographic view). Built from a [`Camera`] or from any wgpu application's projection matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewInfo {
    /// Viewport width in pixels.
    pub width: u32,
    /// Viewport height in pixels.
    pub height: u32,
    /// Perspective (true) or orthographic.
    pub perspective: bool,
    /// `tan(fov_y / 2) * aspect` (perspective) or the half width of the view (orthographic).
    pub half_x: f32,
    /// `tan(fov_y / 2)` (perspective) or the half height of the view (orthographic).
    pub half_y: f32,
}

impl ViewInfo {
    /// The view of a core [`Camera`], computed exactly as the CPU kernel does.
    pub fn from_camera(camera: &Camera) -> ViewInfo {
        let (half_x, half_y) = match camera.projection {
            ssrao_core::Projection::Perspective { fov_y_deg } => {
                let half_y = (fov_y_deg.to_radians() * 0.5).tan();
                (half_y * camera.aspect(), half_y)
            }
            ssrao_core::Projection::Orthographic { half_height } => (half_height * camera.aspect(), half_height),
        };
        ViewInfo {
            width: camera.width,
            height: camera.height,
            perspective: camera.is_perspective(),
            half_x,
            half_y,
        }
    }

    /// The view of a symmetric projection matrix (column-major, view space looking down -Z, as
    /// glam and wgpu build them), whatever its depth mapping (standard or reverse Z).
    pub fn from_projection(projection: &Mat4, width: u32, height: u32) -> ViewInfo {
        // A perspective matrix copies -z into w; an orthographic one keeps w = 1.
        let perspective = projection.z_axis.w.abs() > 0.5;
        ViewInfo {
            width,
            height,
            perspective,
            half_x: 1.0 / projection.x_axis.x,
            half_y: 1.0 / projection.y_axis.y,
        }
    }

    /// Pixels per world unit at depth 1 (perspective) or everywhere (orthographic), as
    /// [`Camera::pixels_per_unit`].
    pub fn pixel_scale(&self) -> f32 {
        self.height as f32 * 0.5 / self.half_y
    }

    /// Viewport diagonal in pixels, as [`Camera::viewport_diagonal`].
    pub fn diagonal(&self) -> f32 {
        ((self.width as f32).powi(2) + (self.height as f32).powi(2)).sqrt()
    }
}

gpu_struct! {
    /// What the AO pass reads of the parameters and the view (WGSL `u` in the AO shaders).
    pub(crate) struct AoUniforms {
        width: u32,
        height: u32,
        /// 1 = perspective, 0 = orthographic.
        perspective: u32,
        /// [`estimator_code`]: which estimator's pipeline runs (it is also a pipeline constant).
        estimator: u32,
        directions: u32,
        /// 1, or 16 with the per-pixel rotation.
        set_count: u32,
        steps: u32,
        /// 1 = MRT positions, 0 = unproject depth.
        stored_positions: u32,
        /// `tan(fov/2) * aspect` (perspective) or the half width (orthographic).
        half_x: f32,
        half_y: f32,
        /// Pixels per world unit at depth 1 (perspective) or everywhere (orthographic).
        pixel_scale: f32,
        diagonal: f32,
        /// [`radius_mode_code`].
        radius_mode: u32,
        radius_value: f32,
        max_radius_px: f32,
        falloff_target: f32,
        /// [`term_code`].
        term: u32,
        min_cos_angle: f32,
        /// [`normalization_code`].
        normalization: u32,
        occlusion_factor: f32,
        /// [`mapping_code`].
        mapping: u32,
        /// [`space_code`].
        space: u32,
        /// [`normal_source_code`].
        normal_source: u32,
        bounding_radius: f32,
        radius_slots: u32,
        /// Horizon integral: occluder thickness behind its surface, x R.
        thickness: f32,
        /// Visibility bitmask: occluder depth / its extent along the march.
        depth_ratio: f32,
        _pad0: u32,
    }
}

gpu_enum! {
    /// The code of an estimator.
    estimator_code, ESTIMATOR_CONSTANTS: Estimator {
        Estimator::Seed => ESTIMATOR_SEED = 0,
        Estimator::HorizonIntegral => ESTIMATOR_HORIZON = 1,
        Estimator::VisibilityBitmask => ESTIMATOR_BITMASK = 2,
    }
}

gpu_enum! {
    /// The code of a radius mode.
    radius_mode_code, RADIUS_MODE_CONSTANTS: RadiusMode {
        RadiusMode::ObjectFraction(_) => RADIUS_OBJECT_FRACTION = 0,
        RadiusMode::ViewFraction(_) => RADIUS_VIEW_FRACTION = 1,
        RadiusMode::World(_) => RADIUS_WORLD = 2,
    }
}

gpu_enum! {
    /// The code of an occlusion term.
    term_code, TERM_CONSTANTS: OcclusionTerm {
        OcclusionTerm::Direction => TERM_DIRECTION = 0,
        OcclusionTerm::OccluderNormal => TERM_OCCLUDER_NORMAL = 1,
    }
}

gpu_enum! {
    /// The code of a per-ray normalisation.
    normalization_code, NORMALIZATION_CONSTANTS: Normalization {
        Normalization::Hits => NORMALIZATION_HITS = 0,
        Normalization::Steps => NORMALIZATION_STEPS = 1,
    }
}

gpu_enum! {
    /// The code of an output mapping.
    mapping_code, MAPPING_CONSTANTS: OutputMapping {
        OutputMapping::Smoothstep => MAPPING_SMOOTHSTEP = 0,
        OutputMapping::Linear => MAPPING_LINEAR = 1,
    }
}

gpu_enum! {
    /// The code of a computation space.
    space_code, SPACE_CONSTANTS: ComputeSpace {
        ComputeSpace::World => SPACE_WORLD = 0,
        ComputeSpace::Screen => SPACE_SCREEN = 1,
    }
}

gpu_enum! {
    /// The code of a normal source.
    normal_source_code, NORMAL_SOURCE_CONSTANTS: NormalSource {
        NormalSource::GBuffer => NORMALS_GBUFFER = 0,
        NormalSource::Depth => NORMALS_DEPTH = 1,
    }
}

gpu_enum! {
    /// The code of a shading mode.
    shading_code, SHADING_CONSTANTS: ShadingMode {
        ShadingMode::AoOnly => SHADING_AO_ONLY = 0,
        ShadingMode::Flat => SHADING_FLAT = 1,
        ShadingMode::Lambert => SHADING_LAMBERT = 2,
        ShadingMode::SphericalHarmonics(_) => SHADING_SPHERICAL_HARMONICS = 3,
    }
}

/// Every enum code the shaders name, by WGSL constant.
pub(crate) fn enum_constants() -> Vec<(&'static str, u32)> {
    [
        ESTIMATOR_CONSTANTS,
        RADIUS_MODE_CONSTANTS,
        TERM_CONSTANTS,
        NORMALIZATION_CONSTANTS,
        MAPPING_CONSTANTS,
        SPACE_CONSTANTS,
        NORMAL_SOURCE_CONSTANTS,
        SHADING_CONSTANTS,
    ]
    .concat()
}

/// Number of quarter-pixel radius slots the kernel can reach, as on the CPU.
pub(crate) fn radius_slots(params: &AoParams) -> u32 {
    (params.max_radius_px / RADIUS_QUANTUM).ceil() as u32 + 1
}

/// The AO uniforms for one frame. `normals_from_depth` forces depth-derived normals (an
/// [`crate::AoPass`] caller without a normal texture).
pub(crate) fn ao_uniforms(
    params: &AoParams,
    view: &ViewInfo,
    bounding_radius: f32,
    stored_positions: bool,
    normals_from_depth: bool,
) -> AoUniforms {
    let radius_value = match params.radius {
        RadiusMode::ObjectFraction(value) | RadiusMode::ViewFraction(value) | RadiusMode::World(value) => value,
    };
    let set_count = match params.layout {
        DirectionLayout::Even if params.rotate_per_pixel => ssrao_core::directions::ROTATION_COUNT as u32,
        _ => 1,
    };
    let directions = match params.layout {
        DirectionLayout::SquarePerimeter => ssrao_core::directions::square_perimeter(params.directions).len() as u32,
        DirectionLayout::Even => params.directions,
    };
    AoUniforms {
        width: view.width,
        height: view.height,
        perspective: view.perspective as u32,
        estimator: estimator_code(params.estimator),
        directions,
        set_count,
        steps: params.steps,
        stored_positions: stored_positions as u32,
        half_x: view.half_x,
        half_y: view.half_y,
        pixel_scale: view.pixel_scale(),
        diagonal: view.diagonal(),
        radius_mode: radius_mode_code(params.radius),
        radius_value,
        max_radius_px: params.max_radius_px,
        falloff_target: params.falloff_target,
        term: term_code(params.term),
        min_cos_angle: params.min_cos_angle,
        normalization: normalization_code(params.normalization),
        occlusion_factor: params.occlusion_factor,
        mapping: mapping_code(params.mapping),
        space: space_code(params.space),
        normal_source: normal_source_code(if normals_from_depth {
            NormalSource::Depth
        } else {
            params.normals
        }),
        bounding_radius,
        radius_slots: radius_slots(params),
        thickness: params.thickness,
        depth_ratio: params.depth_ratio,
        _pad0: 0,
    }
}

/// The direction sets of Eq. 1, flattened set by set (`ssrao_core::direction_sets`).
pub(crate) fn direction_table(params: &AoParams) -> Vec<[f32; 2]> {
    direction_sets(params)
        .iter()
        .flat_map(|set| set.iter().map(|d| d.to_array()))
        .collect()
}

/// Size in bytes of [`distance_table`] for `params`, without building it.
pub(crate) fn distance_table_bytes(params: &AoParams) -> u64 {
    distance_table_len(params, direction_sets(params).len()) * 4
}

/// Entries of [`distance_table`]: one row of `steps + 1` per direction set and radius slot.
fn distance_table_len(params: &AoParams, sets: usize) -> u64 {
    sets as u64 * u64::from(radius_slots(params)) * (u64::from(params.steps) + 1)
}

/// Sample distances per direction set and quarter-pixel radius slot: `[count, t_1, ...,
/// t_steps]` per slot, the slots of set 0 first, from the CPU's [`tap_distances_jittered`] with
/// each set's [`step_jitter`] so both sides place every sample at the same pixel.
pub(crate) fn distance_table(params: &AoParams) -> Vec<f32> {
    let stride = params.steps as usize + 1;
    let slots = radius_slots(params) as usize;
    let sets = direction_sets(params).len();
    let mut table = vec![0.0f32; distance_table_len(params, sets) as usize];
    let mut distances = Vec::new();
    for set in 0..sets {
        for slot in 0..slots {
            let jitter = step_jitter(sets, set);
            tap_distances_jittered(params, slot as f32 * RADIUS_QUANTUM, jitter, &mut distances);
            let entry = (set * slots + slot) * stride;
            table[entry] = distances.len() as f32;
            table[entry + 1..entry + 1 + distances.len()].copy_from_slice(&distances);
        }
    }
    table
}

gpu_struct! {
    /// The camera of the G-buffer passes (WGSL `frame`).
    pub(crate) struct FrameUniforms {
        view: [[f32; 4]; 4],
        proj: [[f32; 4]; 4],
        view_inverse: [[f32; 4]; 4],
        width: f32,
        height: f32,
        half_x: f32,
        half_y: f32,
        /// 1 = perspective, 0 = orthographic.
        perspective: u32,
        near: f32,
        far: f32,
        _pad0: u32,
    }
}

#[cfg(feature = "scene")]
impl FrameUniforms {
    /// The uniforms of `camera`.
    pub fn new(camera: &Camera) -> FrameUniforms {
        let view = camera.view_matrix();
        let info = ViewInfo::from_camera(camera);
        FrameUniforms {
            view: view.to_cols_array_2d(),
            proj: camera.projection_matrix().to_cols_array_2d(),
            view_inverse: view.inverse().to_cols_array_2d(),
            width: camera.width as f32,
            height: camera.height as f32,
            half_x: info.half_x,
            half_y: info.half_y,
            perspective: camera.is_perspective() as u32,
            near: camera.near,
            far: camera.far,
            _pad0: 0,
        }
    }
}

gpu_struct! {
    /// One direction of the blur (WGSL `u` in `blur.wgsl`).
    pub(crate) struct BlurUniforms {
        width: u32,
        height: u32,
        radius: u32,
        /// 1 = along rows, 0 = along columns.
        horizontal: u32,
        depth_sigma: f32,
        normal_power: f32,
        _pad0: u32,
        _pad1: u32,
    }
}

gpu_struct! {
    /// The composite's shading (WGSL `u` in `composite.wgsl`).
    pub(crate) struct CompositeUniforms {
        width: u32,
        height: u32,
        /// 1 = perspective, 0 = orthographic.
        perspective: u32,
        /// [`shading_code`].
        mode: u32,
        stored_positions: u32,
        half_x: f32,
        half_y: f32,
        probe_scale: f32,
        /// 0: white surfaces (the viewer's colour toggle).
        albedo_on: u32,
        /// [`ssrao_core::Outline::width_px`] (0: no outlines).
        outline_width: u32,
        /// [`ssrao_core::Outline::depth_jump`].
        outline_jump: f32,
        _pad0: u32,
        /// Linear RGB, alpha 1.
        background: [f32; 4],
        /// The light probe's nine spherical-harmonic coefficients (RGB, 0).
        probe: [[f32; 4]; 9],
    }
}

gpu_struct! {
    /// One volume of the G-buffer's ray march (WGSL `volume` in `volume.wgsl`).
    pub(crate) struct VolumeUniforms {
        origin: [f32; 3],
        iso: f32,
        spacing: [f32; 3],
        _pad0: f32,
        dims: [u32; 3],
        _pad1: u32,
        color: [f32; 3],
        _pad2: f32,
    }
}

gpu_struct! {
    /// Half-resolution AO's reduced frame and upsample (WGSL `u` in `ao/half.wgsl`).
    pub(crate) struct HalfUniforms {
        full_width: u32,
        full_height: u32,
        half_width: u32,
        half_height: u32,
        /// 1 = perspective, 0 = orthographic.
        perspective: u32,
        /// 1 where the frame has normals to keep.
        has_normals: u32,
        _pad0: u32,
        _pad1: u32,
    }
}

gpu_struct! {
    /// Hardware depth to linear depth (WGSL `u` in `linearize.wgsl`).
    pub(crate) struct LinearizeUniforms {
        inverse_projection: [[f32; 4]; 4],
        width: u32,
        height: u32,
        /// The far plane's hardware depth: 1 (standard) or 0 (reverse Z).
        background_depth: f32,
        _pad0: u32,
    }
}

gpu_struct! {
    /// The per-vertex variant's evaluation (WGSL `vertex_frame` in the AO shaders).
    pub(crate) struct VertexFrame {
        view: [[f32; 4]; 4],
        proj: [[f32; 4]; 4],
        vertex_count: u32,
        near: f32,
        far: f32,
        _pad0: u32,
    }
}

/// Every uniform struct's WGSL declaration with its Rust offsets, for the shader tests.
#[doc(hidden)]
pub fn uniform_layouts() -> Vec<StructLayout> {
    vec![
        StructLayout::of::<AoUniforms>(),
        StructLayout::of::<FrameUniforms>(),
        StructLayout::of::<BlurUniforms>(),
        StructLayout::of::<CompositeUniforms>(),
        StructLayout::of::<VolumeUniforms>(),
        StructLayout::of::<LinearizeUniforms>(),
        StructLayout::of::<HalfUniforms>(),
        StructLayout::of::<VertexFrame>(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use ssrao_core::Preset;

    #[test]
    fn the_distance_tables_size_is_known_before_it_is_built() {
        for preset in [Preset::Fast, Preset::Default, Preset::High, Preset::Author] {
            for height in [160, 720, 4320] {
                let params = preset.params().with_clamp_for(height);
                let bytes = distance_table_bytes(&params);
                assert_eq!(
                    bytes,
                    distance_table(&params).len() as u64 * 4,
                    "{preset:?} at {height}"
                );
            }
        }
        // A lifted clamp with the most steps: known without building gigabytes.
        let lifted = AoParams {
            max_radius_px: 1e30,
            steps: ssrao_core::params::MAX_STEPS,
            ..Preset::Default.params()
        }
        .with_clamp_for(720);
        assert!(distance_table_bytes(&lifted) > u64::from(u32::MAX));
    }
}
