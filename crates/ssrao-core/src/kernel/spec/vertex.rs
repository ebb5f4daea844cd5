//! The author's per-vertex variant: AO evaluated at mesh vertices and interpolated across
//! triangles. Each vertex is a shaded point of its own (its position and normal), evaluated by
//! the frame's estimator at the pixel it projects to, sampling the G-buffer around that pixel.
//! The GPU twin is `vertex_main` in `ao.wgsl`.

use crate::camera::Camera;
use crate::kernel::frame::horizon_key;
use glam::{Mat4, Vec3};

/// Where a vertex is shaded: the pixel its view-space `position` projects to, with its linear
/// depth and horizon key; `None` outside the view or the depth range (such a vertex gets 1).
/// `projection` is `camera.projection_matrix()`.
#[inline]
pub(crate) fn vertex_pixel(camera: &Camera, projection: &Mat4, position: Vec3) -> Option<(u32, u32, f32, f32)> {
    let (width, height) = (camera.width as f32, camera.height as f32);
    let depth = -position.z;
    if !(depth >= camera.near && depth <= camera.far) {
        return None;
    }
    let clip = *projection * position.extend(1.0);
    let (ndc_x, ndc_y) = (clip.x / clip.w, clip.y / clip.w);
    let px = ((ndc_x + 1.0) * 0.5 * width).floor();
    let py = ((1.0 - ndc_y) * 0.5 * height).floor();
    if !(px >= 0.0 && py >= 0.0 && px < width && py < height) {
        return None;
    }
    Some((px as u32, py as u32, depth, horizon_key(depth, camera.is_perspective())))
}
