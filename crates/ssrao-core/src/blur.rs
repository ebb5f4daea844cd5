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
    /// (radius 2, depth tolerance 2%); the visibility estimators (horizon integral and bitmask)
    /// are smooth enough for radius 1, and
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
            Estimator::HorizonIntegral | Estimator::VisibilityBitmask => BlurParams {
                radius: 1,
                depth_sigma: 0.01,
                normal_power: 8.0,
            },
        }
    }
}

impl BlurParams {
    /// This blur for a frame whose pixel lengths are `scale` times those of the frame it was
    /// chosen for ([`crate::AoParams::clamp_scale_for`], times a supersampling factor): the
    /// radius scaled and rounded, at least 1 unless the blur is off. The per-pixel rotation and
    /// step offsets repeat every 4 pixels whatever the frame size while the AO's features grow
    /// with it, so a wider kernel at 4K averages the 4x4 pattern (radius 1 leaves it as a grain)
    /// and keeps the preview's look.
    pub fn scaled(self, scale: f32) -> BlurParams {
        // `is_nan` too: a NaN scale keeps the blur as chosen.
        if self.radius == 0 || scale.is_nan() || scale <= 1.0 {
            return self;
        }
        BlurParams {
            radius: ((self.radius as f32 * scale).round() as u32).max(1),
            ..self
        }
    }
}

impl BlurParams {
    /// The blur of `estimator` ([`BlurParams::for_estimator`]) with the radius and the depth
    /// tolerance a user gave, checked; the error names `blur-depth-sigma`.
    pub fn with_overrides(
        estimator: Estimator,
        radius: Option<u32>,
        depth_sigma: Option<f32>,
    ) -> Result<BlurParams, String> {
        let base = BlurParams::for_estimator(estimator);
        let depth_sigma = depth_sigma.unwrap_or(base.depth_sigma);
        if !(depth_sigma.is_finite() && depth_sigma > 0.0) {
            return Err(format!(
                "blur-depth-sigma must be a finite number > 0, got {depth_sigma}"
            ));
        }
        Ok(BlurParams {
            radius: radius.unwrap_or(base.radius),
            depth_sigma,
            ..base
        })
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
    let relative = (depth_q - depth_p) / (params.depth_sigma * depth_p).max(1e-30);
    let depth_w = (-0.5 * relative * relative).exp();
    let normal_w = normal_dot.max(0.0).powf(params.normal_power);
    spatial * depth_w * normal_w
}

/// `max(0, x)^power` for many `x`: by repeated squaring when the power is a small whole number
/// (the defaults; straight-line loops the compiler vectorises), else by `powf`.
#[derive(Clone, Copy)]
enum NormalPower {
    Whole(u32),
    Real(f32),
}

impl NormalPower {
    fn new(power: f32) -> NormalPower {
        if (0.0..=64.0).contains(&power) && power.fract() == 0.0 {
            NormalPower::Whole(power as u32)
        } else {
            NormalPower::Real(power)
        }
    }

    /// Replaces each `values[i]` (already `max(0, dot)`) by its power, using `scratch`.
    fn apply(self, values: &mut [f32], scratch: &mut [f32]) {
        match self {
            NormalPower::Real(power) => values.iter_mut().for_each(|v| *v = v.powf(power)),
            NormalPower::Whole(mut exponent) => {
                // values <- values^exponent: `scratch` holds the running square.
                scratch.copy_from_slice(values);
                values.fill(1.0);
                while exponent > 0 {
                    if exponent & 1 == 1 {
                        values.iter_mut().zip(scratch.iter()).for_each(|(v, s)| *v *= s);
                    }
                    exponent >>= 1;
                    if exponent > 0 {
                        scratch.iter_mut().for_each(|s| *s *= *s);
                    }
                }
            }
        }
    }
}

/// `exp(x)` for `x <= 0` (any `x` below -87, and NaN, give about 1e-38 rather than 0), in
/// branch-free f32 arithmetic the compiler vectorises (the library `expf` is a call per value):
/// `exp(x) = 2^n exp(r)` with `n` the whole number within 1/2 of `x / ln 2`, `|r| <= ln(2) / 2`,
/// and Cephes' `expf` polynomial for `exp(r)` (relative error about 1e-7).
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` would keep a NaN; `max` maps it to -87
fn exp_nonpositive(x: f32) -> f32 {
    let x = x.max(-87.0).min(0.0);
    // Truncation of a negative value rounds up: n = ceil(x log2(e) - 1/2).
    let n = (x * std::f32::consts::LOG2_E - 0.5) as i32;
    let whole = n as f32;
    let r = (x - whole * 0.693_359_4) - whole * -2.121_944_4e-4;
    let p =
        ((((1.987_569_1e-4 * r + 1.398_2e-3) * r + 8.333_452e-3) * r + 4.166_579_6e-2) * r + 1.666_666_5e-1) * r + 0.5;
    let exp_r = (p * r) * r + r + 1.0;
    exp_r * f32::from_bits(((n + 127) as u32) << 23)
}

/// Per-row working arrays of a pass.
struct RowScratch {
    sum: Vec<f32>,
    weight: Vec<f32>,
    depth_w: Vec<f32>,
    normal_w: Vec<f32>,
    square: Vec<f32>,
}

impl RowScratch {
    fn new(width: usize) -> RowScratch {
        RowScratch {
            sum: vec![0.0; width],
            weight: vec![0.0; width],
            depth_w: vec![0.0; width],
            normal_w: vec![0.0; width],
            square: vec![0.0; width],
        }
    }
}

/// One row of a pass: [`RowPass::run`] has the arithmetic; [`RowPass::run_avx2`] is the same code
/// compiled for AVX2 (wider vectors, the same IEEE operations, so the same bits).
struct RowPass<'a> {
    image: &'a AoImage,
    gbuffer: &'a GBuffer,
    params: &'a BlurParams,
    horizontal: bool,
    spatial: &'a [f32],
    power: NormalPower,
}

impl RowPass<'_> {
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    // The row pass compiled for AVX2 (the same code, vectorised wider): needs AVX2 at run time.
    #[allow(unsafe_code)]
    unsafe fn run_avx2(&self, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        self.run(y, row, scratch)
    }

    #[inline(always)]
    fn run(&self, y: usize, row: &mut [f32], scratch: &mut RowScratch) {
        let (image, gbuffer, params) = (self.image, self.gbuffer, self.params);
        let (w, h) = (image.width as usize, image.height as usize);
        let r = params.radius as i32;
        let start = y * w;
        let depth_p = &gbuffer.depth[start..start + w];
        let normal_p = &gbuffer.normal[start..start + w];
        let ao_p = &image.data[start..start + w];
        // Only the span from the row's first to its last covered pixel is blurred (sparse frames
        // are mostly background); the rest keeps its value.
        let Some(covered_first) = depth_p.iter().position(|d| d.is_finite()) else {
            row.copy_from_slice(ao_p);
            return;
        };
        let covered_end = w - depth_p.iter().rev().position(|d| d.is_finite()).unwrap_or(0);
        scratch.sum.fill(0.0);
        scratch.weight.fill(0.0);
        for (o, &spatial_w) in (-r..=r).zip(self.spatial) {
            // The pixels of the span whose neighbour at this offset is inside the image, and
            // where that neighbour's row starts.
            let (first, last, q_start) = if self.horizontal {
                let first = (-o).max(0) as usize;
                let last = (w as i32 - o).clamp(0, w as i32) as usize;
                (first, last, start as isize + o as isize)
            } else {
                let qy = y as i32 + o;
                if qy < 0 || qy >= h as i32 {
                    continue;
                }
                (0, w, (qy as usize * w) as isize)
            };
            let (first, last) = (first.max(covered_first), last.min(covered_end));
            if first >= last {
                continue;
            }
            let q_range = (q_start + first as isize) as usize..(q_start + last as isize) as usize;
            let (depth_q, normal_q, ao_q) = (
                &gbuffer.depth[q_range.clone()],
                &gbuffer.normal[q_range.clone()],
                &image.data[q_range],
            );
            let span = first..last;
            let tap_w = &mut scratch.depth_w[span.clone()];
            let normal_w = &mut scratch.normal_w[span.clone()];
            for (nw, (nq, np)) in normal_w.iter_mut().zip(normal_q.iter().zip(&normal_p[span.clone()])) {
                *nw = np.dot(*nq).max(0.0);
            }
            self.power.apply(normal_w, &mut scratch.square[span.clone()]);
            for ((tw, &nw), (&dq, &dp)) in tap_w
                .iter_mut()
                .zip(normal_w.iter())
                .zip(depth_q.iter().zip(&depth_p[span.clone()]))
            {
                let relative = (dq - dp) / (params.depth_sigma * dp).max(1e-30);
                let tap = spatial_w * exp_nonpositive(-0.5 * relative * relative) * nw;
                // Background neighbours are not sampled.
                *tw = if dq.is_finite() { tap } else { 0.0 };
            }
            for (sum, (&tw, &ao)) in scratch.sum[span.clone()].iter_mut().zip(tap_w.iter().zip(ao_q)) {
                *sum += tw * ao;
            }
            for (weight, &tw) in scratch.weight[span].iter_mut().zip(tap_w.iter()) {
                *weight += tw;
            }
        }
        for ((out, (&sum, &weight)), (&ao, &dp)) in row
            .iter_mut()
            .zip(scratch.sum.iter().zip(&scratch.weight))
            .zip(ao_p.iter().zip(depth_p))
        {
            // Background pixels are not blurred.
            *out = if dp.is_finite() && weight > 0.0 {
                sum / weight
            } else {
                ao
            };
        }
    }
}

/// One direction of the blur. Each row is done tap by tap over the whole row (the same offset
/// for every pixel), so every step is a straight loop over the row that the compiler vectorises.
fn pass(image: &AoImage, gbuffer: &GBuffer, params: &BlurParams, horizontal: bool) -> AoImage {
    let w = image.width as usize;
    let r = params.radius as i32;
    let sigma = params.radius as f32 * 0.5 + 0.5;
    // `blur_weight`'s three factors: the spatial one per offset, the other two per tap.
    let spatial: Vec<f32> = (-r..=r)
        .map(|o| (-(o * o) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let power = NormalPower::new(params.normal_power);
    let mut out = AoImage {
        width: image.width,
        height: image.height,
        data: vec![0.0; image.data.len()],
    };
    let row_pass = RowPass {
        image,
        gbuffer,
        params,
        horizontal,
        spatial: &spatial,
        power,
    };
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::is_x86_feature_detected!("avx2") && std::env::var_os("SSRAO_NO_SIMD").is_none();
    #[allow(unsafe_code)]
    out.data.par_chunks_mut(w.max(1)).enumerate().for_each_init(
        || RowScratch::new(w),
        |scratch, (y, row)| {
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU has AVX2 (detected above).
                return unsafe { row_pass.run_avx2(y, row, scratch) };
            }
            row_pass.run(y, row, scratch)
        },
    );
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scaled_blur_keeps_its_radius_in_reference_pixels() {
        let base = BlurParams::for_estimator(Estimator::VisibilityBitmask);
        assert_eq!(base.radius, 1);
        assert_eq!(base.scaled(1.0), base);
        assert_eq!(base.scaled(0.5), base, "a shorter frame keeps the radius");
        assert_eq!(base.scaled(1.5).radius, 2);
        assert_eq!(base.scaled(3.0).radius, 3);
        assert_eq!(BlurParams::for_estimator(Estimator::Seed).scaled(3.0).radius, 6);
        let off = BlurParams { radius: 0, ..base };
        assert_eq!(off.scaled(6.0), off, "a blur switched off stays off");
        let scaled = base.scaled(3.0);
        assert_eq!(
            (scaled.depth_sigma, scaled.normal_power),
            (base.depth_sigma, base.normal_power)
        );
    }

    #[test]
    fn polynomial_exp_matches_the_library_exp() {
        assert_eq!(exp_nonpositive(0.0), 1.0);
        let mut worst = 0.0f32;
        for i in 0..=87_000 {
            let x = -(i as f32) / 1000.0;
            let exact = x.exp();
            worst = worst.max((exp_nonpositive(x) - exact).abs() / exact);
        }
        assert!(worst < 3e-7, "largest relative error {worst}");
        assert!(exp_nonpositive(f32::NEG_INFINITY) < 1e-37);
        assert!(exp_nonpositive(f32::NAN) < 1e-37);
    }

    #[test]
    fn whole_and_real_normal_powers_match_powf() {
        let base: Vec<f32> = (0..=100).map(|i| i as f32 / 100.0).collect();
        for power in [0.0, 1.0, 2.0, 3.0, 4.0, 7.0, 8.0, 16.0, 2.5] {
            let mut values = base.clone();
            let mut scratch = vec![0.0; values.len()];
            NormalPower::new(power).apply(&mut values, &mut scratch);
            for (v, b) in values.iter().zip(&base) {
                assert!((v - b.powf(power)).abs() <= 1e-6, "{b}^{power}: {v}");
            }
        }
    }
}
