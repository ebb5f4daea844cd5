//! Edge-aware separable blur of an AO image (pass 3 of the pipeline).
//!
//! Each tap is weighted by a Gaussian in pixel distance, by how close its linear depth is to the
//! centre's (relative to the centre depth, so the test is scale-free), and by the agreement of the
//! normals. Background pixels are neither blurred nor sampled.

use crate::gbuffer::GBuffer;
use crate::kernel::AoImage;
use crate::params::Estimator;
use rayon::prelude::*;

/// Blur settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlurParams {
    /// Half-width of the kernel in pixels (0 disables the blur).
    pub radius: u32,
    /// Depth tolerance as a fraction of the centre depth (Gaussian sigma).
    pub depth_sigma: f32,
    /// Exponent on `max(0, n_p . n_q)`.
    pub normal_power: f32,
}

impl BlurParams {
    /// The blur measured best against ray-traced AO for an estimator (BENCHMARKS.md, "Blur"):
    /// the note's estimator, whose per-pixel rotation leaves more noise, wants the wider kernel
    /// (radius 2, depth tolerance 2%); the horizon integral is smooth enough for radius 1, and
    /// its tighter depth tolerance (1%) keeps fine structure (fins, atoms) from being smeared.
    /// (Tighter still helps fine structure more but leaves noise on surfaces seen at grazing
    /// angles, whose depth changes fast from pixel to pixel.)
    pub fn for_estimator(estimator: Estimator) -> BlurParams {
        match estimator {
            Estimator::Seed => BlurParams {
                radius: 2,
                depth_sigma: 0.02,
                normal_power: 8.0,
            },
            Estimator::HorizonIntegral => BlurParams {
                radius: 1,
                depth_sigma: 0.01,
                normal_power: 8.0,
            },
        }
    }
}

impl Default for BlurParams {
    /// The blur of the default preset's estimator.
    fn default() -> Self {
        BlurParams::for_estimator(crate::AoParams::default().estimator)
    }
}

/// Weight of neighbour `q` for centre `p` (shared by both passes and mirrored by the WGSL blur).
#[inline]
pub fn blur_weight(params: &BlurParams, offset: i32, depth_p: f32, depth_q: f32, normal_dot: f32) -> f32 {
    let sigma = params.radius as f32 * 0.5 + 0.5;
    let spatial = (-(offset * offset) as f32 / (2.0 * sigma * sigma)).exp();
    let relative = (depth_q - depth_p) / (params.depth_sigma * depth_p).max(1e-12);
    let depth_w = (-0.5 * relative * relative).exp();
    let normal_w = normal_dot.max(0.0).powf(params.normal_power);
    spatial * depth_w * normal_w
}

fn pass(image: &AoImage, gbuffer: &GBuffer, params: &BlurParams, horizontal: bool) -> AoImage {
    let (w, h) = (image.width as i32, image.height as i32);
    let r = params.radius as i32;
    let mut out = image.clone();
    out.data
        .par_chunks_mut(w.max(1) as usize)
        .enumerate()
        .for_each(|(y, row)| {
            let y = y as i32;
            for x in 0..w {
                let i = (y * w + x) as usize;
                if !gbuffer.is_covered(i) {
                    continue;
                }
                let (dp, np) = (gbuffer.depth[i], gbuffer.normal[i]);
                let (mut sum, mut weight) = (0.0f32, 0.0f32);
                for o in -r..=r {
                    let (qx, qy) = if horizontal { (x + o, y) } else { (x, y + o) };
                    if qx < 0 || qy < 0 || qx >= w || qy >= h {
                        continue;
                    }
                    let q = (qy * w + qx) as usize;
                    if !gbuffer.is_covered(q) {
                        continue;
                    }
                    let wq = blur_weight(params, o, dp, gbuffer.depth[q], np.dot(gbuffer.normal[q]));
                    sum += wq * image.data[q];
                    weight += wq;
                }
                row[x as usize] = if weight > 0.0 { sum / weight } else { image.data[i] };
            }
        });
    out
}

/// Blurs `image` guided by the G-buffer's depth and normals.
pub fn blur_ao(image: &AoImage, gbuffer: &GBuffer, params: &BlurParams) -> AoImage {
    if params.radius == 0 {
        return image.clone();
    }
    let horizontal = pass(image, gbuffer, params, true);
    pass(&horizontal, gbuffer, params, false)
}
