//! Half-resolution AO ([`crate::Resolution::Half`]): the kernel runs on a G-buffer of half the
//! width and height, and a depth-aware upsample gives every pixel of the frame a value.
//!
//! **The reduced frame.** Its camera has the same eye and axes and pixels twice as large; a
//! frame of odd width or height is reduced to `ceil(n / 2)` pixels spanning one more pixel than
//! the frame, half a pixel past each side ([`half_camera`]). Reduced pixel `(x, y)` keeps the
//! depth and normal of frame pixel `(2x, 2y)`, background where that one is ([`downsample`]),
//! and takes that depth at its own centre, as GPU half-resolution passes do. Keeping the same
//! corner everywhere matters: every kept point then moves by the same half-pixel shift of the
//! image plane, a linear map under which planes stay planes, so open surfaces stay open.
//! Choosing per pixel (the nearest of the four, or a checkerboard of nearest and farthest; or
//! another corner where this one is background) puts neighbouring points on either side of the
//! surface and darkens it: by 0.13 on average on the default scene with the note's estimator,
//! and in a line along every silhouette.
//!
//! **The upsample** ([`upsample`]). A covered frame pixel takes the mean of the reduced values
//! whose kept corners lie nearest it (one, two or four: [`upsample_cells`]), each weighted by a
//! tent of its distance and by how well it continues the pixel's own surface
//! ([`continuation_weight`]): how far its horizon key (`1/z`, or `-z` orthographic) lies from the
//! pixel's, relative to [`UPSAMPLE_TOLERANCE`] of it, and the cosine between the two normals. The
//! kept pixels are at most one pixel away on each axis, where a surface changes depth by little;
//! across a depth edge or a crease the far side's values get no weight. Where the weights total
//! less than [`UPSAMPLE_MIN_WEIGHT`], the value of the 3x3 reduced pixels round it that misses
//! least is taken instead. (Extending the pixel's key by its gradient to each kept pixel before
//! comparing moved the quality table's mean MAE by 0.0001, for four more depth reads a pixel.)
//!
//! The WGSL twins are `ssrao-wgpu/src/shaders/ao/half.wgsl` `downsample_main` and
//! `upsample_main`.

use crate::camera::Camera;
use crate::gbuffer::GBuffer;
use crate::kernel::AoImage;
use glam::Vec3;
use rayon::prelude::*;

/// The relative difference of horizon keys (`1/z`: of depths) at which an upsample weight
/// reaches 0: 5%. The values it weighs were kept from pixels at most one pixel away on each
/// axis, where a surface changes depth by `tan(angle to the view) / (pixels per radian)`: less
/// than 5% at 720 rows up to 88 degrees from the view; a depth edge changes it by more.
pub const UPSAMPLE_TOLERANCE: f32 = 0.05;

/// Total weight below which a pixel takes its best-matching reduced value instead of the mean.
pub const UPSAMPLE_MIN_WEIGHT: f32 = 1e-3;

/// The side of the reduced frame of a side of `n` pixels.
pub fn half_side(n: u32) -> u32 {
    n.div_ceil(2)
}

/// The camera of the reduced frame of `camera`: `ceil(w / 2)` x `ceil(h / 2)` pixels, each twice
/// as wide as the frame's, centred on the same axis.
pub fn half_camera(camera: &Camera) -> Camera {
    let (width, height) = (half_side(camera.width), half_side(camera.height));
    // The reduced frame spans 2 * height frame rows: one more than the frame when it is odd.
    let grow = (2 * height) as f32 / camera.height.max(1) as f32;
    Camera {
        projection: camera.projection.grown(grow),
        width,
        height,
        ..*camera
    }
}

/// The reduced frame of `full` (seen by `camera`) into `out` (resized): the depth and normal
/// of frame pixel `(2x, 2y)`, and positions unprojected at the reduced pixel centres where
/// `full` stores positions. Returns the reduced camera.
pub fn downsample(full: &GBuffer, camera: &Camera, out: &mut GBuffer) -> Camera {
    let reduced = half_camera(camera);
    let (width, height) = (reduced.width as usize, reduced.height as usize);
    let n = width * height;
    out.width = reduced.width;
    out.height = reduced.height;
    out.depth.resize(n, f32::INFINITY);
    out.normal.resize(n, Vec3::ZERO);
    // The kernel reads no albedo.
    out.albedo.clear();
    out.depth
        .par_chunks_mut(width)
        .zip(out.normal.par_chunks_mut(width))
        .enumerate()
        .for_each(|(y, (depth, normal))| {
            for x in 0..width {
                let kept = full.index(2 * x as u32, 2 * y as u32);
                depth[x] = full.depth[kept];
                normal[x] = if full.is_covered(kept) {
                    full.normal[kept]
                } else {
                    Vec3::ZERO
                };
            }
        });
    let kept = out.position.take();
    let depths = &out.depth;
    out.position = full.position.as_ref().map(|_| {
        let mut positions = kept.unwrap_or_default();
        positions.resize(n, Vec3::ZERO);
        positions.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            for (x, position) in row.iter_mut().enumerate() {
                let depth = depths[y * width + x];
                *position = if depth.is_finite() {
                    reduced.unproject(x as u32, y as u32, depth)
                } else {
                    Vec3::ZERO
                };
            }
        });
        positions
    });
    reduced
}

/// The weight of a reduced value whose horizon key differs from the pixel's by `miss` times
/// [`UPSAMPLE_TOLERANCE`] of it, and whose normal makes cosine `cos` with the pixel's: 1 on the
/// pixel's own surface, falling to 0 at a miss of 1 (the tolerance) or a right angle. The normal
/// term keeps the AO of a face off the face beside it across a crease (a slab's thin side, seen
/// at its edge, is dark from the face it meets).
#[inline]
pub fn continuation_weight(miss: f32, cos: f32) -> f32 {
    let depth = 1.0 - miss.min(1.0);
    let cos = cos.max(0.0);
    let cos_squared = cos * cos;
    depth * depth * cos_squared * cos_squared
}

/// The reduced cells a frame coordinate `c` draws on along one axis: the cell whose kept corner
/// it is (`c` even), or the two whose corners lie either side of it (`c` odd), clamped to the
/// `cells` of the reduced frame.
#[inline]
pub fn upsample_cells(c: u32, cells: u32) -> (u32, u32) {
    let low = c / 2;
    let high = if c % 2 == 1 { (low + 1).min(cells - 1) } else { low };
    (low, high)
}

/// The upsample of the reduced frame's AO (`half_ao` of `half`, made by [`downsample`] of
/// `full`) to every pixel of `full` into `out` (resized): see the module
/// documentation. Background pixels get 1. `keys` holds the horizon keys of both frames between
/// calls (resized).
#[allow(clippy::too_many_arguments)]
pub fn upsample(
    half_ao: &AoImage,
    half: &GBuffer,
    full: &GBuffer,
    perspective: bool,
    keys: &mut UpsampleKeys,
    out: &mut AoImage,
) {
    crate::kernel::frame::horizon_keys(&half.depth, perspective, &mut keys.half);
    crate::kernel::frame::horizon_keys(&full.depth, perspective, &mut keys.full);
    out.width = full.width;
    out.height = full.height;
    out.data.resize(full.len(), 1.0);
    let frames = Frames {
        ao: &half_ao.data,
        half_keys: &keys.half,
        full_keys: &keys.full,
        half,
        full,
    };
    out.data
        .par_chunks_mut(full.width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, value) in row.iter_mut().enumerate() {
                *value = frames.pixel(x as u32, y as u32);
            }
        });
}

/// The horizon keys of both frames, kept between calls of [`upsample`].
#[derive(Default)]
pub struct UpsampleKeys {
    half: Vec<f32>,
    full: Vec<f32>,
}

/// What the upsample reads.
struct Frames<'a> {
    ao: &'a [f32],
    half_keys: &'a [f32],
    full_keys: &'a [f32],
    half: &'a GBuffer,
    full: &'a GBuffer,
}

impl Frames<'_> {
    /// [`upsample`] at frame pixel `(x, y)`.
    #[inline]
    fn pixel(&self, x: u32, y: u32) -> f32 {
        let (full, half) = (self.full, self.half);
        let pixel = full.index(x, y);
        if !full.is_covered(pixel) {
            return 1.0;
        }
        // The kept corner of its cell takes the cell's value (the mean below would give it
        // weight 1 alone).
        let cell = half.index(x / 2, y / 2);
        if x.is_multiple_of(2) && y.is_multiple_of(2) {
            return self.ao[cell];
        }
        let key = self.full_keys[pixel];
        // The relative miss, over the tolerance, of covered reduced pixel `index` at `(hx, hy)`,
        // and the offset of the pixel it kept.
        let scale = 1.0 / (key.abs() * UPSAMPLE_TOLERANCE);
        let miss_of = |index: usize, hx: u32, hy: u32| {
            let (dx, dy) = ((2 * hx) as f32 - x as f32, (2 * hy) as f32 - y as f32);
            ((self.half_keys[index] - key).abs() * scale, dx, dy)
        };
        let normal = full.normal[pixel];
        let (column_low, column_high) = upsample_cells(x, half.width);
        let (row_low, row_high) = upsample_cells(y, half.height);
        let (mut total, mut weight_sum) = (0.0f32, 0.0f32);
        for hy in row_low..=row_high {
            for hx in column_low..=column_high {
                let index = half.index(hx, hy);
                if !half.is_covered(index) {
                    continue;
                }
                let (miss, dx, dy) = miss_of(index, hx, hy);
                let tent = (1.0 - dx.abs() * 0.5).max(0.0) * (1.0 - dy.abs() * 0.5).max(0.0);
                let kept_normal = half.normal[index];
                let cos = if normal == Vec3::ZERO || kept_normal == Vec3::ZERO {
                    1.0
                } else {
                    normal.dot(kept_normal)
                };
                let weight = tent * continuation_weight(miss, cos);
                total += weight * self.ao[index];
                weight_sum += weight;
            }
        }
        if weight_sum > UPSAMPLE_MIN_WEIGHT {
            return total / weight_sum;
        }
        // Nothing nearby continues the pixel's surface: of the 3x3 reduced pixels round it, the
        // value that comes closest.
        let (cx, cy) = (x / 2, y / 2);
        let (mut best_miss, mut best_value) = (f32::INFINITY, 1.0f32);
        for hy in cy.saturating_sub(1)..=(cy + 1).min(half.height - 1) {
            for hx in cx.saturating_sub(1)..=(cx + 1).min(half.width - 1) {
                let index = half.index(hx, hy);
                if half.is_covered(index) {
                    let (miss, _, _) = miss_of(index, hx, hy);
                    if miss < best_miss {
                        best_miss = miss;
                        best_value = self.ao[index];
                    }
                }
            }
        }
        best_value
    }
}

/// What the kernel keeps between half-resolution frames: the reduced G-buffer, its AO and
/// the keys of the upsample.
pub(crate) struct HalfFrame {
    pub(crate) gbuffer: GBuffer,
    pub(crate) ao: AoImage,
    pub(crate) keys: UpsampleKeys,
}

impl Default for HalfFrame {
    fn default() -> HalfFrame {
        HalfFrame {
            gbuffer: GBuffer {
                width: 0,
                height: 0,
                depth: Vec::new(),
                position: None,
                normal: Vec::new(),
                albedo: Vec::new(),
            },
            ao: AoImage::filled(0, 0, 1.0),
            keys: UpsampleKeys::default(),
        }
    }
}
