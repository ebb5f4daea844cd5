//! The G-buffer by ray casting: one primary ray per pixel centre.

use crate::intersect::{Ray, Tracer};
use glam::Vec3;
use rayon::prelude::*;
use ssrao_core::{Camera, GBuffer};
use ssrao_scene::Scene;

/// What one primary ray found, in view space.
struct Sample {
    depth: f32,
    position: Vec3,
    normal: Vec3,
    color: [f32; 3],
}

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
    let width = camera.width as usize;
    let samples: Vec<Option<Sample>> = (0..width * camera.height as usize)
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % width) as u32, (i / width) as u32);
            let (origin, dir) = camera.view_ray(x, y);
            let ray = Ray {
                origin: view_to_world.transform_point3(origin),
                dir: view_to_world.transform_vector3(dir).normalize(),
            };
            let hit = tracer.intersect(&ray, 0.0, f32::INFINITY)?;
            let position = origin + dir * hit.t;
            let depth = -position.z;
            (depth >= camera.near && depth <= camera.far).then(|| Sample {
                depth,
                position,
                normal: view.transform_vector3(hit.normal).normalize(),
                color: hit.color,
            })
        })
        .collect();
    let mut gb = GBuffer::new(camera.width, camera.height);
    let positions = gb.position.as_mut().expect("new G-buffers store positions");
    for (i, sample) in samples.into_iter().enumerate() {
        if let Some(s) = sample {
            gb.depth[i] = s.depth;
            positions[i] = s.position;
            gb.normal[i] = s.normal;
            gb.albedo[i] = s.color;
        }
    }
    gb
}
