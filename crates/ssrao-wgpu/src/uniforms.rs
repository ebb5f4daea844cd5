//! Host-side mirrors of the shaders' uniform structs, filled from the core's types.

use bytemuck::{Pod, Zeroable};
use glam::Mat4;
use ssrao_core::directions::direction_sets;
use ssrao_core::directions::step_jitter;
use ssrao_core::kernel::RADIUS_QUANTUM;
use ssrao_core::params::{
    ComputeSpace, DirectionLayout, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping, RadiusMode,
};
use ssrao_core::{tap_distances_jittered, AoParams, Camera};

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

/// Mirror of `AoUniforms` in `ao.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct AoUniforms {
    pub width: u32,
    pub height: u32,
    pub perspective: u32,
    pub estimator: u32,
    pub directions: u32,
    pub set_count: u32,
    pub steps: u32,
    pub stored_positions: u32,
    pub half_x: f32,
    pub half_y: f32,
    pub pixel_scale: f32,
    pub diagonal: f32,
    pub radius_mode: u32,
    pub radius_value: f32,
    pub max_radius_px: f32,
    pub falloff_target: f32,
    pub term: u32,
    pub min_cos_angle: f32,
    pub normalization: u32,
    pub occlusion_factor: f32,
    pub mapping: u32,
    pub space: u32,
    pub normal_source: u32,
    pub bounding_radius: f32,
    pub radius_slots: u32,
    pub thickness: f32,
    pub depth_ratio: f32,
    pub _pad: u32,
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
    let (radius_mode, radius_value) = match params.radius {
        RadiusMode::ObjectFraction(f) => (0, f),
        RadiusMode::ViewFraction(f) => (1, f),
        RadiusMode::World(r) => (2, r),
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
        estimator: match params.estimator {
            Estimator::Seed => 0,
            Estimator::HorizonIntegral => 1,
            Estimator::VisibilityBitmask => 2,
        },
        directions,
        set_count,
        steps: params.steps,
        stored_positions: stored_positions as u32,
        half_x: view.half_x,
        half_y: view.half_y,
        pixel_scale: view.pixel_scale(),
        diagonal: view.diagonal(),
        radius_mode,
        radius_value,
        max_radius_px: params.max_radius_px,
        falloff_target: params.falloff_target,
        term: (params.term == OcclusionTerm::OccluderNormal) as u32,
        min_cos_angle: params.min_cos_angle,
        normalization: (params.normalization == Normalization::Steps) as u32,
        occlusion_factor: params.occlusion_factor,
        mapping: (params.mapping == OutputMapping::Linear) as u32,
        space: (params.space == ComputeSpace::Screen) as u32,
        normal_source: (normals_from_depth || params.normals == NormalSource::Depth) as u32,
        bounding_radius,
        radius_slots: radius_slots(params),
        thickness: params.thickness,
        depth_ratio: params.depth_ratio,
        _pad: 0,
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

/// Mirror of `Frame` in `gbuffer_common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct FrameUniforms {
    pub view: [[f32; 4]; 4],
    pub proj: [[f32; 4]; 4],
    pub view_inverse: [[f32; 4]; 4],
    pub width: f32,
    pub height: f32,
    pub half_x: f32,
    pub half_y: f32,
    pub perspective: u32,
    pub near: f32,
    pub far: f32,
    pub _pad: u32,
}

impl FrameUniforms {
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
            _pad: 0,
        }
    }
}

/// Mirror of `BlurUniforms` in `blur.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct BlurUniforms {
    pub width: u32,
    pub height: u32,
    pub radius: u32,
    pub horizontal: u32,
    pub depth_sigma: f32,
    pub normal_power: f32,
    pub _pad: [u32; 2],
}

/// Mirror of `CompositeUniforms` in `composite.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct CompositeUniforms {
    pub width: u32,
    pub height: u32,
    pub perspective: u32,
    pub mode: u32,
    pub stored_positions: u32,
    pub half_x: f32,
    pub half_y: f32,
    pub probe_scale: f32,
    pub albedo_on: u32,
    pub _pad: [u32; 3],
    pub background: [f32; 4],
    pub probe: [[f32; 4]; 9],
}

/// Mirror of `VolumeUniforms` in `gbuffer_volume.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct VolumeUniforms {
    pub origin: [f32; 3],
    pub iso: f32,
    pub spacing: [f32; 3],
    pub _pad0: f32,
    pub dims: [u32; 3],
    pub _pad1: u32,
    pub color: [f32; 3],
    pub _pad2: f32,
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
