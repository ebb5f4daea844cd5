//! The G-buffer by ray casting: one primary ray per pixel centre.

use crate::intersect::{Ray, Tracer};
use rayon::prelude::*;
use ssrao_core::{Camera, GBuffer};
use ssrao_scene::Scene;

/// Casts one ray per pixel and fills depth, view-space position, view-space normal and albedo.
/// Rays are built in view space (exactly as [`Camera::unproject`] inverts them) and transformed
/// to world space, so stored and reconstructed positions agree to rounding.
pub fn render_gbuffer(scene: &Scene, camera: &Camera) -> GBuffer {
    render_gbuffer_with(&Tracer::new(scene), camera)
}

/// [`render_gbuffer`] with a tracer (and its BVH) built once and reused.
pub fn render_gbuffer_with(tracer: &Tracer<'_>, camera: &Camera) -> GBuffer {
    let view = camera.view_matrix();
    let view_to_world = view.inverse();
    let rays = camera.primary_rays();
    let width = camera.width as usize;
    let mut gb = GBuffer::new(camera.width, camera.height);
    if width == 0 {
        return gb;
    }
    let positions = gb.position.as_mut().expect("new G-buffers store positions");
    // Rows in parallel, each written in place: no per-pixel intermediate to collect and copy.
    gb.depth
        .par_chunks_mut(width)
        .zip(positions.par_chunks_mut(width))
        .zip(gb.normal.par_chunks_mut(width))
        .zip(gb.albedo.par_chunks_mut(width))
        .enumerate()
        .for_each(|(y, (((depth_row, position_row), normal_row), albedo_row))| {
            for x in 0..width {
                let (origin, dir) = rays.ray(x as u32, y as u32);
                let ray = Ray {
                    origin: view_to_world.transform_point3(origin),
                    dir: view_to_world.transform_vector3(dir).normalize(),
                };
                let Some(hit) = tracer.intersect(&ray, 0.0, f32::INFINITY) else {
                    continue;
                };
                let position = origin + dir * hit.t;
                let depth = -position.z;
                if depth >= camera.near && depth <= camera.far {
                    depth_row[x] = depth;
                    position_row[x] = position;
                    normal_row[x] = view.transform_vector3(hit.normal).normalize();
                    albedo_row[x] = hit.color;
                }
            }
        });
    gb
}
