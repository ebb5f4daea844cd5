//! Reference ambient occlusion by Monte Carlo ray tracing of the real geometry: the truth the
//! screen-space estimator is measured against.
//!
//! For each covered pixel: cosine-weighted directions about the G-buffer normal, stratified on a
//! `k x k` grid of the unit square (jittered within each cell), each tested for any hit within
//! the world radius R (hard cutoff). Accessibility = fraction of unoccluded rays, so 1 = open, as
//! in the AO kernel. Cosine weighting makes this estimate the cosine-weighted visibility
//! `(1/pi) ∫ V(w) cos(theta) dw` directly.

use crate::intersect::{Ray, Tracer};
use glam::Vec3;
use indicatif::ProgressBar;
use rayon::prelude::*;
use ssrao_core::{AoImage, Camera, GBuffer};

/// Settings of the reference AO.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceParams {
    /// World radius R: occluders farther than this do not count.
    pub radius: f32,
    /// Rays per pixel, rounded up to a square number for stratification.
    pub samples: u32,
    /// Seed of the per-pixel random sequence (images are deterministic for a seed).
    pub seed: u64,
}

/// Why the reference could not run.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ReferenceError {
    /// Non-positive or non-finite radius.
    #[error("reference radius must be a finite number > 0, got {0}")]
    Radius(f32),
    /// Too few or too many rays per pixel.
    #[error("reference samples must be 1 to {MAX_SAMPLES}, got {0}")]
    Samples(u32),
}

/// The most rays per pixel: 256 x 256 strata (far past where the estimate stops changing; a
/// 1920x1080 frame of them is 1.4e11 rays).
pub const MAX_SAMPLES: u32 = 65536;

/// A small, fast, well-mixed hash (SplitMix64 finaliser) for per-pixel random numbers.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[inline]
fn unit(bits: u64) -> f32 {
    (bits >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// An orthonormal basis around unit `n` (Duff et al. 2017).
#[inline]
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Cosine-weighted direction about `n` from a point `(u1, u2)` of the unit square.
#[inline]
pub fn cosine_direction(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let (t, b) = basis(n);
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (s, c) = phi.sin_cos();
    (t * (r * c) + b * (r * s) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}

/// What every point's rays share: strata per side of the unit square and the scene's diameter.
#[derive(Clone, Copy)]
struct Sampling {
    strata: u32,
    reach: f32,
}

/// Checks the settings and sets up the sampling.
fn sampling(tracer: &Tracer<'_>, params: &ReferenceParams) -> Result<Sampling, ReferenceError> {
    if !(params.radius.is_finite() && params.radius > 0.0) {
        return Err(ReferenceError::Radius(params.radius));
    }
    if !(1..=MAX_SAMPLES).contains(&params.samples) {
        return Err(ReferenceError::Samples(params.samples));
    }
    let reach = 2.0
        * tracer
            .scene()
            .bounding_sphere()
            .map_or(f32::INFINITY, |(_, radius)| radius);
    Ok(Sampling {
        strata: (params.samples as f64).sqrt().ceil() as u32,
        reach,
    })
}

/// The cosine-weighted fraction of the stratified rays from world point `p` about its unit normal
/// `n` that reach the world radius unoccluded; `index` picks the point's random sequence.
fn accessibility(
    tracer: &Tracer<'_>,
    p: Vec3,
    n: Vec3,
    index: u64,
    params: &ReferenceParams,
    sampling: Sampling,
) -> f32 {
    let Sampling { strata, reach } = sampling;
    // Leave the surface by a distance that scales with the point's magnitude (so the start is
    // off the surface in f32) or, near the origin, with the radius, at most the scene's diameter
    // (a radius past the scene would lift the ray out of it): relative both ways, so a scene
    // micrometres across is traced as one metres across.
    let epsilon = 1e-4 * p.abs().max_element().max(params.radius.min(reach));
    let origin = p + n * epsilon;
    let count = strata * strata;
    let mut open = 0u32;
    let point_seed = mix(params.seed ^ mix(index + 1));
    for s in 0..count {
        let bits = mix(point_seed.wrapping_add(s as u64 + 1));
        let u1 = ((s / strata) as f32 + unit(bits)) / strata as f32;
        let u2 = ((s % strata) as f32 + unit(mix(bits))) / strata as f32;
        let dir = cosine_direction(n, u1.min(0.999_999), u2);
        if !tracer.occluded(&Ray { origin, dir }, 0.0, params.radius) {
            open += 1;
        }
    }
    open as f32 / count as f32
}

/// Reference AO for every covered pixel of `gbuffer` (view space, as rendered by `camera`).
/// `progress`, when given, is advanced by one per image row.
pub fn reference_ao(
    tracer: &Tracer<'_>,
    camera: &Camera,
    gbuffer: &GBuffer,
    params: &ReferenceParams,
    progress: Option<&ProgressBar>,
) -> Result<AoImage, ReferenceError> {
    let sampling = sampling(tracer, params)?;
    let view_to_world = camera.view_matrix().inverse();
    let width = gbuffer.width as usize;
    let mut data = vec![1.0f32; gbuffer.len()];
    data.par_chunks_mut(width.max(1)).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * width + x;
            if !gbuffer.is_covered(i) {
                continue;
            }
            let p = view_to_world.transform_point3(gbuffer.position_at(camera, x as u32, y as u32));
            let n = view_to_world.transform_vector3(gbuffer.normal[i]).normalize();
            *out = accessibility(tracer, p, n, i as u64, params, sampling);
        }
        if let Some(bar) = progress {
            bar.inc(1);
        }
    });
    Ok(AoImage {
        width: gbuffer.width,
        height: gbuffer.height,
        data,
    })
}

/// Reference AO at world-space points with their normals (mesh vertices, samples of atoms'
/// surfaces): the per-vertex truth of [`crate::bake`]. A point inside geometry sees none of its
/// rays leave and gets 0; a zero normal gets 0. `progress`, when given, is advanced by one per
/// 4096 points.
pub fn reference_points(
    tracer: &Tracer<'_>,
    points: &[(Vec3, Vec3)],
    params: &ReferenceParams,
    progress: Option<&ProgressBar>,
) -> Result<Vec<f32>, ReferenceError> {
    let sampling = sampling(tracer, params)?;
    let mut data = vec![0.0f32; points.len()];
    data.par_chunks_mut(POINT_CHUNK)
        .zip(points.par_chunks(POINT_CHUNK))
        .enumerate()
        .for_each(|(chunk, (out, points))| {
            for (k, (value, &(p, n))) in out.iter_mut().zip(points).enumerate() {
                if let Some(n) = n.try_normalize() {
                    let index = (chunk * POINT_CHUNK + k) as u64;
                    *value = accessibility(tracer, p, n, index, params, sampling);
                }
            }
            if let Some(bar) = progress {
                bar.inc(1);
            }
        });
    Ok(data)
}

/// Points per progress step of [`reference_points`].
pub const POINT_CHUNK: usize = 4096;
