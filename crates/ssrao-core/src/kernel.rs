//! The AO kernel: the note's Section 3 algorithm, per pixel, on the CPU. This is the reference
//! every other implementation (the WGSL shader included) is tested against.
//!
//! For each covered pixel `p` (view-space position `P`, normal `N`):
//! 1. the integration radius is found (`MAX_LENGTH`, [`integration_radius`]) and B from Eq. 4;
//! 2. for each direction of Eq. 1, samples `o` are taken along the 2D ray at distances
//!    `t_1 < t_2 < ...` ([`tap_distances`]), snapped to the nearest pixel;
//! 3. the angular coefficient `c = (z_p - z_o) / |o - p|` is compared with the running maximum
//!    (starting at 0); only a sample that raises it is visible from `p` and contributes
//!    `max(0, N . (O - P) / |O - P|) / (B |O - P|^2 + 1)` (Eq. 3, 4), if its cosine exceeds
//!    `min_cos_angle`;
//! 4. each ray's sum is normalised (Eq. 2 or the author's hit count), rays are averaged (Eq. 1),
//!    and the result is mapped to accessibility.
//!
//! The truth-matched estimator ([`Estimator::HorizonIntegral`]) marches the same tap tables but
//! keeps, per direction, the highest sample within the radius (positions from depth, with the
//! occluder thickness of [`AoParams::thickness`]) and integrates the visible arcs in closed form
//! ([`acos_poly`] and the slice integral); ARCHITECTURE.md explains both.
//!
//! **Depth used by the horizon test.** The author compares window-space depth. Window depth is
//! affine in `1/z` for a perspective projection, and so is the depth of a 3D segment along its
//! projected 2D line; therefore `c_o >= max c_q` over the samples before `o` is *exactly* the
//! condition that the segment `P-O` passes in front of every sample in between. Any positive
//! affine map of window depth orders the coefficients identically, so ssrao uses the better
//! conditioned `key = 1/z` (perspective) or `key = -z` (orthographic), with `c = key_o - key_p`
//! over the pixel distance; background has `key = 0` (perspective) or `-inf`, which never counts.

use crate::camera::Camera;
use crate::directions::{direction_sets, set_index, step_jitter};
use crate::gbuffer::GBuffer;
use crate::params::{
    AoParams, ComputeSpace, Estimator, NormalSource, Normalization, OcclusionTerm, OutputMapping, ParamError,
    RadiusMode,
};
use glam::{IVec2, Vec2, Vec3};
use rayon::prelude::*;
use std::borrow::Cow;
use std::sync::{Arc, Mutex, OnceLock};

/// A single-channel float image (row-major, row 0 at the top).
#[derive(Clone, Debug, PartialEq)]
pub struct AoImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One value per pixel. For AO: ambient accessibility, 1 = open, 0 = fully occluded;
    /// background pixels are 1.
    pub data: Vec<f32>,
}

impl AoImage {
    /// An image filled with `value`.
    pub fn filled(width: u32, height: u32, value: f32) -> AoImage {
        AoImage {
            width,
            height,
            data: vec![value; width as usize * height as usize],
        }
    }

    /// Value at pixel `(x, y)`.
    pub fn get(&self, x: u32, y: u32) -> f32 {
        self.data[y as usize * self.width as usize + x as usize]
    }

    /// The `width` x `height` window whose top-left pixel is `(left, top)` (clamped to the
    /// image): what a guard band ([`Camera::with_guard_band`]) is cut back to.
    pub fn crop(&self, left: u32, top: u32, width: u32, height: u32) -> AoImage {
        let (left, top, width, height) =
            crate::gbuffer::clamp_window(self.width, self.height, left, top, width, height);
        let data = crate::gbuffer::crop_window(&self.data, self.width, left, top, width, height);
        AoImage { width, height, data }
    }
}

/// Why the kernel could not run.
#[derive(Debug, thiserror::Error)]
pub enum AoError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The G-buffer and the camera disagree on the image size.
    #[error("G-buffer is {gbuffer_width}x{gbuffer_height} but the camera viewport is {camera_width}x{camera_height}")]
    SizeMismatch {
        /// G-buffer width.
        gbuffer_width: u32,
        /// G-buffer height.
        gbuffer_height: u32,
        /// Camera width.
        camera_width: u32,
        /// Camera height.
        camera_height: u32,
    },
    /// The scene bounding radius is not a positive finite number.
    #[error("scene bounding radius must be a finite number > 0, got {0}")]
    BoundingRadius(f32),
}

/// Work counters of one kernel run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AoStats {
    /// Depth fetches along rays (the benchmark's "taps").
    pub taps: u64,
    /// Samples that passed the horizon test and were evaluated with Eq. 3.
    pub visible_samples: u64,
}

impl AoStats {
    /// The counters of two runs together.
    fn sum(self, other: AoStats) -> AoStats {
        AoStats {
            taps: self.taps + other.taps,
            visible_samples: self.visible_samples + other.visible_samples,
        }
    }
}

/// The integration radius at one shaded point, after the pixel clamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Radius {
    /// Ray length in pixels, clamped to `[1, max_radius_px]`.
    pub pixels: f32,
    /// World radius scaled by the same clamp factor (`d_max` of Eq. 4).
    pub world: f32,
}

/// `MAX_LENGTH` at a point of linear depth `depth`, by the parameters' radius mode, with the
/// author's clamp: the pixel radius is clamped to `[1, max_radius_px]` (of the camera's frame
/// height, [`AoParams::max_radius_px_for`]) and the world radius is scaled by the same factor.
pub fn integration_radius(params: &AoParams, camera: &Camera, bounding_radius: f32, depth: f32) -> Radius {
    integration_radius_at(
        &params.with_clamp_for(camera.height),
        camera.pixels_per_unit(depth),
        camera.viewport_diagonal(),
        bounding_radius,
    )
}

/// [`integration_radius`] from the pixels-per-unit at the shaded point and the viewport diagonal.
#[inline]
fn integration_radius_at(params: &AoParams, pixels_per_unit: f32, diagonal: f32, bounding_radius: f32) -> Radius {
    let (world, pixels) = match params.radius {
        RadiusMode::ObjectFraction(f) => {
            let world = f * bounding_radius;
            (world, world * pixels_per_unit)
        }
        RadiusMode::ViewFraction(f) => {
            let pixels = f * diagonal;
            (pixels / pixels_per_unit, pixels)
        }
        RadiusMode::World(r) => (r, r * pixels_per_unit),
    };
    let clamped = pixels.clamp(1.0, params.max_radius_px);
    Radius {
        pixels: clamped,
        world: world * clamped / pixels.max(1e-30),
    }
}

/// Distances along a ray (pixels) of its samples: `t_1 = s`, `t_{j+1} = t_j + s + k t_j^2`
/// (the note's `step(d) = k d^2` on top of the base step `s`), while `t <= radius` and at most
/// `steps` samples. `s = step_px`, or `radius / steps` when `step_px` is 0.
pub fn tap_distances(params: &AoParams, radius_px: f32, out: &mut Vec<f32>) {
    out.clear();
    let base = if params.step_px > 0.0 {
        params.step_px
    } else {
        radius_px / params.steps as f32
    };
    // A relative slack keeps the last of `steps` equal steps despite rounding.
    let limit = radius_px * (1.0 + 1e-5);
    let mut t = base;
    while t <= limit && out.len() < params.steps as usize {
        out.push(t);
        t += base + params.step_growth * t * t;
    }
}

/// [`tap_distances`] with each sample moved by `(0.5 - jitter)` of its step
/// (`t'_j = t_j + (0.5 - jitter)(t_j - t_{j-1})`, `t_0 = 0`; `jitter` in `(0, 1)` from
/// [`crate::directions::step_jitter`] per direction set), so that 16 neighbouring pixels sample
/// each step at 16 distances around its end (their mean). The outermost sample may lie up to half a
/// step beyond the radius; the visibility estimators clip what it hides to the radius, and the
/// reach averages to the radius. `jitter = 0` gives [`tap_distances`] exactly.
pub fn tap_distances_jittered(params: &AoParams, radius_px: f32, jitter: f32, out: &mut Vec<f32>) {
    tap_distances(params, radius_px, out);
    if jitter != 0.0 {
        let mut previous = 0.0;
        for t in out.iter_mut() {
            let end = *t;
            *t = end + (0.5 - jitter) * (end - previous);
            previous = end;
        }
    }
}

/// Horizon key of a linear depth (see the module docs): larger is closer to the viewer.
#[inline]
fn horizon_key(depth: f32, perspective: bool) -> f32 {
    match (depth.is_finite(), perspective) {
        (true, true) => 1.0 / depth,
        (true, false) => -depth,
        (false, true) => 0.0,
        (false, false) => f32::NEG_INFINITY,
    }
}

/// Key buffers of finished frames, reused by the next (a fresh multi-megabyte buffer per frame
/// costs its page faults every frame).
static KEY_BUFFERS: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());

/// A key buffer from the pool (or a new one).
fn pooled_key_buffer() -> Vec<f32> {
    KEY_BUFFERS
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
        .pop()
        .unwrap_or_default()
}

/// [`horizon_key`] of every pixel, in parallel (written branch-free so that it vectorises).
fn horizon_keys(depth: &[f32], perspective: bool) -> Vec<f32> {
    let mut keys = pooled_key_buffer();
    keys.resize(depth.len(), 0.0);
    keys.par_chunks_mut(1 << 14)
        .zip(depth.par_chunks(1 << 14))
        .for_each(|(keys, depth)| {
            for (key, &d) in keys.iter_mut().zip(depth) {
                let finite = d.is_finite();
                *key = match perspective {
                    true => {
                        if finite {
                            1.0 / d
                        } else {
                            0.0
                        }
                    }
                    false => {
                        if finite {
                            -d
                        } else {
                            f32::NEG_INFINITY
                        }
                    }
                };
            }
        });
    keys
}

/// A per-pixel value (horizon keys, or depths) in the *split* layout: each image row as four sub-rows of
/// `quarter = ceil(width / 4)` entries, sub-row `r` holding the columns `x = r (mod 4)` in order,
/// i.e. pixel `(x, y)` at `(4 y + x % 4) * quarter + x / 4`. Pixels four columns apart share a
/// direction set (the rotation pattern repeats every four columns), so sixteen of them with the
/// same tap table find the samples of each tap side by side here: one contiguous load where the
/// row-major layout needs a gather.
struct SplitLayout {
    /// The entries, after [`SPLIT_PAD`] padding entries (and followed by as many).
    values: Vec<f32>,
    quarter: usize,
    /// Which lanes of each group of 16 entries of each sub-row are covered pixels:
    /// `coverage[sub_row * groups + g]`, `groups = quarter.div_ceil(16)` (read instead of the
    /// values themselves to skip the background, most of a sparse frame).
    coverage: Vec<u16>,
}

impl SplitLayout {
    /// The horizon keys of `depth` (`width` per row) in both layouts, in one pass: row-major into
    /// `keys` (resized) and split (returned; padding entries are background).
    ///
    /// Built with AVX-512 when `simd` is that level.
    ///
    /// # Safety
    /// `simd` must not exceed what the CPU supports.
    unsafe fn keys(
        depth: &[f32],
        width: usize,
        perspective: bool,
        keys: &mut Vec<f32>,
        simd: SimdLevel,
    ) -> SplitLayout {
        let width = width.max(1);
        keys.resize(depth.len(), 0.0);
        // SAFETY: forwarded from the caller.
        unsafe { SplitLayout::build(depth, width, Some(keys.par_chunks_mut(width)), Some(perspective), simd) }
    }

    /// The depths themselves in the split layout (padding entries infinite): what the row paths
    /// of the truth-matched estimators sample; built with AVX-512 when `simd` is that level.
    ///
    /// # Safety
    /// `simd` must not exceed what the CPU supports.
    unsafe fn depth(depth: &[f32], width: usize, simd: SimdLevel) -> SplitLayout {
        // SAFETY: forwarded from the caller.
        unsafe {
            SplitLayout::build(
                depth,
                width.max(1),
                None::<rayon::slice::ChunksMut<'_, f32>>,
                None,
                simd,
            )
        }
    }

    /// Built with the widest of AVX-512 and AVX2 that `simd` allows.
    ///
    /// # Safety
    /// `simd` must not exceed what the CPU supports; `keys` (when given) yields one row of
    /// `width` per row of `depth`.
    unsafe fn build<'k>(
        depth: &[f32],
        width: usize,
        keys: Option<impl IndexedParallelIterator<Item = &'k mut [f32]>>,
        key_projection: Option<bool>,
        simd: SimdLevel,
    ) -> SplitLayout {
        let quarter = width.div_ceil(4);
        let groups = quarter.div_ceil(split::GROUP);
        let mut split = pooled_key_buffer();
        let height = depth.len() / width;
        let entries = height * 4 * quarter;
        // The padding's value is never used: only masked-off lanes of a load can read it.
        split.resize(entries + 2 * SPLIT_PAD, 0.0);
        let mut coverage = vec![0u16; height * 4 * groups];
        let rows = split[SPLIT_PAD..SPLIT_PAD + entries]
            .par_chunks_mut(4 * quarter)
            .zip(coverage.par_chunks_mut(4 * groups))
            .zip(depth.par_chunks(width));
        let one_row = |depth_row: &[f32], keys: Option<&mut [f32]>, split: &mut [f32], coverage: &mut [u16]| {
            // SAFETY (both): the level is available (the caller's contract); the rows have
            // the sizes `split_row` requires.
            match simd {
                SimdLevel::Avx512 => unsafe {
                    split::split_row(depth_row, keys, split, coverage, quarter, key_projection)
                },
                SimdLevel::Avx2 => unsafe {
                    split::split_row_avx2(depth_row, keys, split, coverage, quarter, key_projection)
                },
                SimdLevel::Scalar => {
                    split::split_row_portable(depth_row, keys, split, coverage, quarter, key_projection)
                }
            }
        };
        match keys {
            Some(keys) => rows
                .zip(keys)
                .for_each(|(((split_row, coverage_row), depth_row), keys_row)| {
                    one_row(depth_row, Some(keys_row), split_row, coverage_row)
                }),
            None => rows
                .for_each(|((split_row, coverage_row), depth_row)| one_row(depth_row, None, split_row, coverage_row)),
        }
        SplitLayout {
            values: split,
            quarter,
            coverage,
        }
    }

    /// The covered lanes of the group of 16 entries from entry `first` (a multiple of 16) of
    /// sub-row `sub_row` (`4 y + residue`).
    #[inline]
    fn covered(&self, sub_row: usize, first: usize) -> u16 {
        self.coverage[sub_row * self.quarter.div_ceil(split::GROUP) + first / split::GROUP]
    }
}

/// Maps averaged occlusion to accessibility (1 = open).
#[inline]
pub fn map_occlusion(params: &AoParams, occlusion: f32) -> f32 {
    let x = (occlusion * params.occlusion_factor).clamp(0.0, 1.0);
    match params.mapping {
        OutputMapping::Smoothstep => 1.0 - x * x * (3.0 - 2.0 * x),
        OutputMapping::Linear => 1.0 - x,
    }
}

/// Everything a frame precomputes once for all pixels.
struct Frame<'a> {
    gbuffer: &'a GBuffer,
    camera: &'a Camera,
    params: &'a AoParams,
    bounding_radius: f32,
    /// The horizon keys, row-major (empty for the horizon integral, which reads depths).
    keys: Vec<f32>,
    /// The keys in the split layout, when the note's estimator takes the row-vectorised path
    /// ([`Frame::split_seed_rows`]).
    split_keys: Option<SplitLayout>,
    /// The depths in the split layout, when the horizon integral takes the row-vectorised path
    /// ([`Frame::split_horizon_rows`]).
    split_depth: Option<SplitLayout>,
    normals: Cow<'a, [Vec3]>,
    /// Direction sets and tap tables (shared with other frames of the same parameters and width).
    table_set: Arc<TableSet>,
    /// The widest SIMD path interior pixels may take (detected at run time, capped by the caller).
    simd: SimdLevel,
    /// Pixels per world unit at depth 1 (perspective) or everywhere (orthographic).
    pixel_scale: f32,
    /// Viewport diagonal in pixels.
    diagonal: f32,
    /// [`Camera::view_plane_pixel_step`]: how the horizon integral reconstructs its samples.
    plane_step: Vec2,
    /// [`Camera::view_plane_coords`] is the pixel's NDC times this (cached: it costs a tangent).
    plane_half: Vec2,
    /// How far the view plane's corner lies from the axis, `|(plane_half, 1)|` (perspective,
    /// at unit depth) or `|plane_half|` (orthographic): [`RiseFloor`]'s extent.
    plane_extent: f32,
    /// The shorter side of a pixel on the view plane, `min(|plane_step.x|, |plane_step.y|)`.
    min_plane_step: f32,
}

/// Pixel radii are quantised to this fraction of a pixel for placing samples, so that the
/// samples of every pixel with the same radius share one precomputed table of offsets.
pub const RADIUS_QUANTUM: f32 = 0.25;

/// The pixel radius used to place samples: `radius` rounded to [`RADIUS_QUANTUM`].
#[inline]
pub fn quantized_radius(radius_px: f32) -> f32 {
    radius_slot(radius_px) as f32 * RADIUS_QUANTUM
}

/// `radius_px / RADIUS_QUANTUM` rounded half away from zero (`f32::round`, which is a library
/// call on baseline x86-64), for the radii of the kernel (positive, far below 2^31 quanta):
/// `x - trunc(x)` is exact, so the comparison decides exactly as `round` does.
#[inline]
fn radius_slot(radius_px: f32) -> usize {
    let scaled = radius_px / RADIUS_QUANTUM;
    let whole = scaled as u32;
    (whole + (scaled - whole as f32 >= 0.5) as u32) as usize
}

/// One sample of a ray: its pixel offset, the matching row-major index offset and the inverse
/// of its 2D distance.
#[derive(Clone, Copy, Debug)]
struct Tap {
    dx: i32,
    dy: i32,
    delta: isize,
    inv_distance: f32,
    /// Pixel distance from the direction's previous tap (the first: from the shaded pixel).
    step_px: f32,
}

/// The samples of every direction of one direction set at one pixel radius, in two layouts:
/// per direction (scalar path) and direction-interleaved in lanes of [`LANES`] (SIMD path).
struct TapTable {
    taps: Vec<Tap>,
    /// `taps[ranges[d].0..ranges[d].1]` are direction d's samples, nearest first.
    ranges: Vec<(usize, usize)>,
    /// Planned samples per ray (`S` of Eq. 2), including those that round to the centre pixel.
    planned: f32,
    /// Largest `max(|dx|, |dy|)` of any sample: pixels at least this far from every image edge
    /// can take all samples without bounds checks.
    reach: i32,
    /// Samples with a non-zero offset (what the scalar path counts as taps on interior pixels).
    tap_count: u64,
    /// Lane layout: for direction chunk c and sample j, `lane_delta[(c * planned + j) * LANES + l]`
    /// is the index offset of direction `c * LANES + l` (0 where the sample rounds to the centre
    /// pixel or the lane is padding) and `lane_inv_distance` the inverse distance (0 likewise, so
    /// such lanes produce a coefficient of exactly 0, which never rises above the horizon).
    lane_delta: Vec<i32>,
    lane_inv_distance: Vec<f32>,
    /// The pixel offset of each lane (`dx`, `dy`) as floats, 0 likewise: the horizon integral
    /// reconstructs its samples' positions from these and the sampled depth.
    lane_dx: Vec<f32>,
    lane_dy: Vec<f32>,
    /// [`Tap::step_px`] of each lane (0 likewise): the bitmask's run link.
    lane_step_px: Vec<f32>,
    /// The samples for the row-vectorised path ([`split`]), direction-major and padded like the
    /// lane layout: `row_taps[d * planned + j]` (offset 0 and inverse distance 0 where the sample
    /// rounds to the centre pixel, which never rises above a horizon).
    row_taps: Vec<RowTap>,
    /// Per direction, how many of its row taps are not padding.
    row_live_taps: Vec<u32>,
}

/// One sample of the row-vectorised path.
#[derive(Clone, Copy, Debug, Default)]
struct RowTap {
    /// Index offset in the split layout ([`SplitLayout`]) for a pixel whose column is `residue
    /// (mod 4)`: `split_delta[residue]`.
    split_delta: [i32; 4],
    /// `delta * 256 + direction * 16`: added to a lane's `pixel * 256 + lane` it names the sample
    /// and the ray in the rise list.
    packed: i32,
    inv_distance: f32,
    /// The pixel offset (for the bounds of pixels near the edges).
    dx: i32,
    dy: i32,
    /// [`Tap::step_px`] (0 where the sample rounds to the centre pixel).
    step_px: f32,
    /// The pixel offset as floats (the bitmask's [`TangentPlane::rise`]).
    dx_f: f32,
    dy_f: f32,
    /// The pixel distance from the shaded pixel: [`RiseFloor`]'s `delta`, in pixels; +inf where
    /// the sample rounds to the centre pixel, so that its bound is +inf (or NaN): never passed.
    distance_px: f32,
    /// All lanes (`0xff`), or none where the sample rounds to the centre pixel (padding).
    live: u8,
}

/// Entries of padding before and after the split layout's values: a load of a group's eight
/// (AVX2) entries at a tap where one lane's sample is inside the image stays inside the buffer,
/// so interior groups load whole vectors (AVX2's masked load is slow on some CPUs: 1.45x on the
/// note's estimator on an AVX2-only EPYC, BENCHMARKS.md) and only mask what they use.
const SPLIT_PAD: usize = 16;

/// The integration radius of each pixel of one row ([`Frame::row_radii`]): pixel radius, world
/// radius and radius slot.
#[derive(Default)]
struct RowRadii {
    pixels: Vec<f32>,
    world: Vec<f32>,
    slots: Vec<u32>,
}

impl RowRadii {
    fn resize(&mut self, width: usize) {
        self.pixels.resize(width, 0.0);
        self.world.resize(width, 0.0);
        self.slots.resize(width, 0);
    }
}

/// Rows per task of the row-vectorised path.
const SPLIT_BAND: usize = 8;

/// Fewest pixels of one tap table that the row-vectorised path takes as a group (its cost per
/// group does not depend on how many lanes are active).
const MIN_GROUP_LANES: u32 = 4;

/// Directions processed together by the SIMD path.
const LANES: usize = 8;

impl TapTable {
    fn new(params: &AoParams, dirs: &[Vec2], radius_px: f32, jitter: f32, width: usize) -> TapTable {
        let mut distances = Vec::new();
        tap_distances_jittered(params, radius_px, jitter, &mut distances);
        // A step longer than the radius plans no sample: the SIMD paths still march one padding
        // sample per ray (offset 0, inverse distance 0: it never rises), as `planned` says.
        let planned = distances.len().max(1);
        let chunks = dirs.len().div_ceil(LANES);
        let mut taps = Vec::with_capacity(dirs.len() * planned);
        let mut ranges = Vec::with_capacity(dirs.len());
        let mut lane_delta = vec![0i32; chunks * planned * LANES];
        let mut lane_inv_distance = vec![0f32; chunks * planned * LANES];
        let mut lane_dx = vec![0f32; chunks * planned * LANES];
        let mut lane_dy = vec![0f32; chunks * planned * LANES];
        let mut lane_step_px = vec![0f32; chunks * planned * LANES];
        let mut reach = 0;
        for (d, dir) in dirs.iter().enumerate() {
            let start = taps.len();
            let mut previous = IVec2::ZERO;
            for (j, &t) in distances.iter().enumerate() {
                let offset = sample_offset(*dir, t);
                if offset == IVec2::ZERO {
                    continue;
                }
                let tap = Tap {
                    dx: offset.x,
                    dy: offset.y,
                    delta: offset.y as isize * width as isize + offset.x as isize,
                    inv_distance: 1.0 / offset.as_vec2().length(),
                    step_px: (offset - previous).as_vec2().length(),
                };
                previous = offset;
                reach = reach.max(offset.x.abs()).max(offset.y.abs());
                let slot = ((d / LANES) * planned + j) * LANES + d % LANES;
                lane_delta[slot] = tap.delta as i32;
                lane_inv_distance[slot] = tap.inv_distance;
                lane_dx[slot] = tap.dx as f32;
                lane_dy[slot] = tap.dy as f32;
                lane_step_px[slot] = tap.step_px;
                taps.push(tap);
            }
            ranges.push((start, taps.len()));
        }
        let quarter = width.div_ceil(4) as i32;
        let mut row_taps = vec![RowTap::default(); dirs.len() * planned];
        let mut row_live_taps = vec![0; dirs.len()];
        for (d, dir) in dirs.iter().enumerate() {
            let mut previous = IVec2::ZERO;
            for (j, &t) in distances.iter().enumerate() {
                let offset = sample_offset(*dir, t);
                let row_tap = &mut row_taps[d * planned + j];
                row_tap.packed = (d as i32) << 4;
                if offset != IVec2::ZERO {
                    row_tap.split_delta =
                        [0, 1, 2, 3].map(|residue| split_offset(residue, offset.x, offset.y, quarter));
                    row_tap.packed += (offset.y * width as i32 + offset.x) << 8;
                    row_tap.inv_distance = 1.0 / offset.as_vec2().length();
                    (row_tap.dx, row_tap.dy) = (offset.x, offset.y);
                    (row_tap.dx_f, row_tap.dy_f) = (offset.x as f32, offset.y as f32);
                    row_tap.distance_px = offset.as_vec2().length();
                    row_tap.live = 0xff;
                    row_tap.step_px = (offset - previous).as_vec2().length();
                    previous = offset;
                    row_live_taps[d] += 1;
                } else {
                    row_tap.distance_px = f32::INFINITY;
                }
            }
        }
        TapTable {
            row_taps,
            row_live_taps,
            tap_count: taps.len() as u64,
            taps,
            ranges,
            planned: planned as f32,
            reach,
            lane_delta,
            lane_inv_distance,
            lane_dx,
            lane_dy,
            lane_step_px,
        }
    }
}

/// Index offset in the split layout ([`SplitLayout`], sub-rows of `quarter` pixels) of the pixel
/// `(dx, dy)` away from a pixel whose column is `residue (mod 4)`.
fn split_offset(residue: i32, dx: i32, dy: i32, quarter: i32) -> i32 {
    let column = residue + dx;
    dy * 4 * quarter + (column.rem_euclid(4) - residue) * quarter + column.div_euclid(4)
}

/// Pixel offset of the sample at distance `t` along unit direction `dir`: the nearest pixel,
/// rounding halves away from zero so that mirrored directions give mirrored offsets.
#[inline]
pub fn sample_offset(dir: Vec2, t: f32) -> IVec2 {
    (dir * t).round().as_ivec2()
}

/// Computes the AO image of a G-buffer. `bounding_radius` is the scene's bounding-sphere radius
/// (used by [`RadiusMode::ObjectFraction`]).
pub fn compute_ao(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
) -> Result<AoImage, AoError> {
    compute_ao_with_stats(gbuffer, camera, bounding_radius, params).map(|(image, _)| image)
}

/// [`compute_ao`] that also returns work counters.
pub fn compute_ao_with_stats(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
) -> Result<(AoImage, AoStats), AoError> {
    run_kernel(gbuffer, camera, bounding_radius, params, SimdLevel::Avx512)
}

/// The author's per-vertex variant: accessibility of each shaded point `(position, normal)`
/// (view space; a mesh vertex), evaluated with the same kernel at the pixel it projects to,
/// sampling the G-buffer around it. Points outside the view or the depth range get 1. The GPU
/// twin is `vertex_main` in `ao.wgsl`; the renderer interpolates the values across triangles.
pub fn vertex_ao(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    points: &[(Vec3, Vec3)],
) -> Result<Vec<f32>, AoError> {
    validate_inputs(gbuffer, camera, bounding_radius, params)?;
    let params = &params.with_clamp_for(camera.height);
    let frame = Frame::new(gbuffer, camera, bounding_radius, params, SimdLevel::Avx512, false);
    let projection = camera.projection_matrix();
    let (width, height) = (gbuffer.width as f32, gbuffer.height as f32);
    Ok(points
        .par_iter()
        .map(|&(position, normal)| {
            let depth = -position.z;
            if !(depth >= camera.near && depth <= camera.far) {
                return 1.0;
            }
            let clip = projection * position.extend(1.0);
            let (ndc_x, ndc_y) = (clip.x / clip.w, clip.y / clip.w);
            let px = ((ndc_x + 1.0) * 0.5 * width).floor();
            let py = ((1.0 - ndc_y) * 0.5 * height).floor();
            if !(px >= 0.0 && py >= 0.0 && px < width && py < height) {
                return 1.0;
            }
            let (x, y) = (px as u32, py as u32);
            let normal = normal.normalize_or_zero();
            let key = horizon_key(depth, camera.is_perspective());
            let mut stats = AoStats::default();
            match &gbuffer.position {
                Some(stored) => {
                    frame.shade_point(&StoredPositions(stored), x, y, depth, key, position, normal, &mut stats)
                }
                None => frame.shade_point(
                    &DepthPositions(gbuffer, camera),
                    x,
                    y,
                    depth,
                    key,
                    position,
                    normal,
                    &mut stats,
                ),
            }
        })
        .collect())
}

fn validate_inputs(gbuffer: &GBuffer, camera: &Camera, bounding_radius: f32, params: &AoParams) -> Result<(), AoError> {
    params.validate()?;
    if gbuffer.width != camera.width || gbuffer.height != camera.height {
        return Err(AoError::SizeMismatch {
            gbuffer_width: gbuffer.width,
            gbuffer_height: gbuffer.height,
            camera_width: camera.width,
            camera_height: camera.height,
        });
    }
    if !(bounding_radius.is_finite() && bounding_radius > 0.0) {
        return Err(AoError::BoundingRadius(bounding_radius));
    }
    Ok(())
}

/// [`compute_ao_with_stats`] restricted to the portable scalar path (the SIMD paths must match it
/// bit for bit; tests compare them).
#[doc(hidden)]
pub fn compute_ao_scalar(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
) -> Result<(AoImage, AoStats), AoError> {
    run_kernel(gbuffer, camera, bounding_radius, params, SimdLevel::Scalar)
}

/// [`compute_ao_with_stats`] with the SIMD paths capped at `level` (what this CPU supports is
/// still detected at run time), for tests and benchmarks of each path.
#[doc(hidden)]
pub fn compute_ao_with_simd(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    level: SimdLevel,
) -> Result<(AoImage, AoStats), AoError> {
    run_kernel(gbuffer, camera, bounding_radius, params, level)
}

/// The kernel's instruction-set paths, narrowest first. Every path computes the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum SimdLevel {
    /// Portable scalar code.
    Scalar,
    /// AVX2: the directions of one pixel in 8 lanes, or, for every estimator, 16 pixels of a
    /// row (the split layout) as two halves of 8 lanes.
    Avx2,
    /// AVX-512: the note's estimator with 16 pixels of a row in 16 lanes (contiguous loads from
    /// the split layout) or two pixels' directions in 16 lanes, rises compacted and evaluated 16 at
    /// a time; the horizon integral and the visibility bitmask with 16 pixels of a row in 16
    /// lanes (the split-layout depths), or per pixel.
    Avx512,
}

impl SimdLevel {
    /// The widest path this CPU runs, checked once. `SSRAO_NO_SIMD=1` forces the scalar path and
    /// `SSRAO_NO_AVX512=1` caps it at AVX2 (to measure what each path gains).
    pub fn detected() -> SimdLevel {
        static LEVEL: OnceLock<SimdLevel> = OnceLock::new();
        *LEVEL.get_or_init(|| {
            if std::env::var_os("SSRAO_NO_SIMD").is_some() {
                return SimdLevel::Scalar;
            }
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("popcnt")
                    && std::env::var_os("SSRAO_NO_AVX512").is_none()
                {
                    return SimdLevel::Avx512;
                }
                if std::is_x86_feature_detected!("avx2") {
                    return SimdLevel::Avx2;
                }
            }
            SimdLevel::Scalar
        })
    }
}

fn run_kernel(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    simd: SimdLevel,
) -> Result<(AoImage, AoStats), AoError> {
    let mut image = AoImage {
        width: 0,
        height: 0,
        data: Vec::new(),
    };
    let stats = run_kernel_into(gbuffer, camera, bounding_radius, params, simd, &mut image)?;
    Ok((image, stats))
}

/// [`compute_ao_with_stats`] writing into `out` (resized to the G-buffer), so that a caller
/// rendering frame after frame reuses one image instead of allocating (and page-faulting in) a
/// new one per frame.
pub fn compute_ao_into(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    out: &mut AoImage,
) -> Result<AoStats, AoError> {
    run_kernel_into(gbuffer, camera, bounding_radius, params, SimdLevel::Avx512, out)
}

fn run_kernel_into(
    gbuffer: &GBuffer,
    camera: &Camera,
    bounding_radius: f32,
    params: &AoParams,
    simd: SimdLevel,
    out: &mut AoImage,
) -> Result<AoStats, AoError> {
    validate_inputs(gbuffer, camera, bounding_radius, params)?;
    let params = &params.with_clamp_for(camera.height);
    let frame = Frame::new(gbuffer, camera, bounding_radius, params, simd, true);
    let width = gbuffer.width as usize;
    out.width = gbuffer.width;
    out.height = gbuffer.height;
    out.data.resize(gbuffer.len(), 1.0);
    // The split keys are built only for stored positions.
    let seed_rows = gbuffer.position.as_deref().zip(frame.split_keys.as_ref());
    if seed_rows.is_some() || frame.split_depth.is_some() {
        return Ok(out
            .data
            .par_chunks_mut(width * SPLIT_BAND)
            .enumerate()
            .map(|(band, rows)| {
                let mut stats = AoStats::default();
                rows.fill(1.0);
                let y0 = (band * SPLIT_BAND) as u32;
                match (seed_rows, &frame.split_depth, &gbuffer.position) {
                    (Some((stored, split)), _, _) => frame.split_seed_rows(stored, split, y0, rows, &mut stats),
                    (None, Some(split), Some(stored)) => {
                        frame.split_horizon_rows(&StoredPositions(stored), split, y0, rows, &mut stats)
                    }
                    (None, Some(split), None) => {
                        frame.split_horizon_rows(&DepthPositions(gbuffer, camera), split, y0, rows, &mut stats)
                    }
                    (None, None, _) => unreachable!("checked above"),
                }
                stats
            })
            .reduce(AoStats::default, AoStats::sum));
    }
    let stats = out
        .data
        .par_chunks_mut(width.max(1))
        .enumerate()
        .map(|(y, row)| {
            let mut stats = AoStats::default();
            row.fill(1.0);
            if let Some(stored) = frame.wide_seed_positions() {
                frame.wide_seed_row(stored, y as u32, row, &mut stats);
                return stats;
            }
            // Pixels four apart share a direction set (see `wide_seed_row`): visiting them in
            // that order keeps consecutive pixels' taps on the same cache lines.
            let stride = if frame.table_set.direction_sets.len() > 1 { 4 } else { 1 };
            for x in (0..stride).flat_map(|phase| (phase..width).step_by(stride)) {
                let index = y * width + x;
                if gbuffer.is_covered(index) {
                    row[x] = match &gbuffer.position {
                        Some(positions) => frame.pixel(&StoredPositions(positions), x as u32, y as u32, &mut stats),
                        None => frame.pixel(&DepthPositions(gbuffer, camera), x as u32, y as u32, &mut stats),
                    };
                }
            }
            stats
        })
        .reduce(AoStats::default, AoStats::sum);
    Ok(stats)
}

/// The screen-space frame of one shaded point (the note's "all the computation can be carried
/// on in screen space"): coordinates `(u, v, W)` with `u, v` in pixels (v up) and
/// `W = key * K`, where `key` is the horizon key (`1/z` or `-z`) and `K = z_p f` (perspective) or
/// the pixel scale (orthographic) makes W locally match pixels. A projective map sends planes to
/// planes, so a view-space plane `n . X = n . P` is a plane here too, with normal
/// `(n_x, n_y, -(n . P) / z_p)` (perspective) or `n` (orthographic): an open plane stays exactly
/// unoccluded, and no sample needs unprojecting.
#[derive(Clone, Copy, Default)]
struct ScreenFrame {
    key_scale: f32,
    depth: f32,
    perspective: bool,
    normal: Vec3,
}

impl ScreenFrame {
    fn new(camera: &Camera, p: Vec3, n: Vec3, depth: f32, pixels_per_unit: f32) -> ScreenFrame {
        let perspective = camera.is_perspective();
        let key_scale = if perspective {
            depth * depth * pixels_per_unit
        } else {
            pixels_per_unit
        };
        let mut frame = ScreenFrame {
            key_scale,
            depth,
            perspective,
            normal: Vec3::ZERO,
        };
        frame.normal = frame.normal_of(n, p);
        frame
    }

    /// Screen-space normal of the plane through view-space point `x` with view normal `n`.
    #[inline]
    fn normal_of(&self, n: Vec3, x: Vec3) -> Vec3 {
        if self.perspective {
            Vec3::new(n.x, n.y, -n.dot(x) / self.depth).normalize_or_zero()
        } else {
            n
        }
    }

    /// `O - P` in screen space from the pixel offset (rows grow downwards) and the key difference.
    #[inline]
    fn offset(&self, offset: IVec2, key_difference: f32) -> Vec3 {
        Vec3::new(offset.x as f32, -(offset.y as f32), key_difference * self.key_scale)
    }
}

/// Where view-space positions come from: the MRT path or the depth-only path.
trait PositionSource {
    fn at(&self, x: u32, y: u32, index: usize) -> Vec3;
    /// The stored positions, when there are any (lets the SIMD path gather them).
    fn stored(&self) -> Option<&[Vec3]> {
        None
    }
}

struct StoredPositions<'a>(&'a [Vec3]);

impl PositionSource for StoredPositions<'_> {
    #[inline]
    fn at(&self, _x: u32, _y: u32, index: usize) -> Vec3 {
        self.0[index]
    }
    fn stored(&self) -> Option<&[Vec3]> {
        Some(self.0)
    }
}

struct DepthPositions<'a>(&'a GBuffer, &'a Camera);

impl PositionSource for DepthPositions<'_> {
    #[inline]
    fn at(&self, x: u32, y: u32, index: usize) -> Vec3 {
        self.1.unproject(x, y, self.0.depth[index])
    }
}

/// The truth-matched estimator ignores samples less than this (as a sine, about 0.57 degrees)
/// above the tangent plane of the shaded point.
pub const TANGENT_EPSILON: f32 = 0.01;
const TANGENT_EPSILON_SQ: f32 = TANGENT_EPSILON * TANGENT_EPSILON;

/// [`TANGENT_EPSILON`] less 2^-12 of it: the margin by which pass 0's bound of the SIMD row
/// marches ([`RiseFloor`]) stays below the exact test through every rounding of either.
const TANGENT_EPSILON_FLOOR: f32 = TANGENT_EPSILON * (1.0 - 1.0 / 4096.0);

/// Slack per unit of the view plane's extent in [`RiseFloor`] (64 units in the last place):
/// it covers the roundings of the sample positions, offsets and the bound itself.
const RISE_FLOOR_ROUNDING: f32 = 1.0 / 262_144.0;

/// The tangent plane of a shaded point as the bitmask's marches test it: a sample `(dx, dy)`
/// pixels from the shaded pixel at linear depth `depth` lies [`TangentPlane::rise`] above it.
/// That is `N . (S - P)` for the sample's view-space position `S`, regrouped so that the part
/// that changes per sample is two products and three sums: the row march tests every sample of
/// every direction (BENCHMARKS.md), and every path computes it in this order, so alike.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct TangentPlane {
    /// `N . (plane, -1)` (perspective) or `N.xy . plane - N . P` (orthographic).
    base: f32,
    /// `N.x step.x` and `N.y step.y`: the change of `base` per pixel of offset.
    per_dx: f32,
    per_dy: f32,
    /// `N . P` (perspective) or `N.z` (orthographic).
    other: f32,
}

impl TangentPlane {
    /// The plane of the point `position` with unit normal `normal` at the pixel with
    /// view-plane coordinates `plane`, samples stepped by `step` per pixel.
    fn new(position: Vec3, normal: Vec3, plane: Vec2, step: Vec2, perspective: bool) -> TangentPlane {
        let lateral = normal.x * plane.x + normal.y * plane.y;
        let (base, other) = if perspective {
            (lateral - normal.z, normal.dot(position))
        } else {
            (lateral - normal.dot(position), normal.z)
        };
        TangentPlane {
            base,
            per_dx: normal.x * step.x,
            per_dy: normal.y * step.y,
            other,
        }
    }

    /// `N . (S - P)` for the sample `(dx, dy)` pixels away at linear depth `depth`.
    #[inline(always)]
    fn rise(&self, dx: f32, dy: f32, depth: f32, perspective: bool) -> f32 {
        let along = (self.base + dx * self.per_dx) + dy * self.per_dy;
        if perspective {
            depth * along - self.other
        } else {
            along - self.other * depth
        }
    }
}

/// Pass 0's bound of the SIMD row marches of the bitmask: a sample at depth `depth` whose pixel
/// lies `delta` (view-plane units) from the shaded pixel, and that the exact test finds above the
/// tangent plane ([`TangentPlane::rise`] `> ε |S - P|`), rises more than
/// `depth scale max(delta - slack, 0)` (perspective) or `scale max(delta - slack - ρ |depth|, 0)`
/// (orthographic, `ρ` = [`RISE_FLOOR_ROUNDING`]). One multiply per sample instead of the
/// offset's length: pass 0 only has to know that no sample can rise, and the exact test, run
/// where one may, decides the rest (the masks are those of the scalar path, bit for bit).
///
/// Why: with `c_S = S / depth` and `c_P = P / depth_P` the points' rays scaled to unit depth,
/// `S - P = depth (c_S - c_P) + (depth - depth_P) c_P`; the lateral vector `c_S - c_P` makes an
/// angle with `c_P` (whose z is -1) of sine at least `1 / |c_P|`, so in exact arithmetic
/// `|S - P| >= |depth| |c_S - c_P| / |c_P|`. And `|c_S - c_P| >= delta - |e|`, `e` the offset
/// of the shaded point from its pixel's ray (0 for depth-reconstructed positions; a projected
/// vertex or a stored position may be off it). The row marches take `delta` as the tap's pixel
/// distance times the shorter side of a pixel, which is at most the true one. `slack` is `|e|` plus the roundings: those of the
/// sample's position and offset are at most a few units in the last place of the view plane's
/// extent, and [`RISE_FLOOR_ROUNDING`] is 64; [`TANGENT_EPSILON_FLOOR`] covers the relative ones.
/// Orthographic: `|S - P| >= |c_S - P.xy| >= delta - |e|`, the depth's rounding apart.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct RiseFloor {
    /// `ε' / |c_P|` (perspective) or `ε'` (orthographic), `ε'` = [`TANGENT_EPSILON_FLOOR`]; 0
    /// where the bound does not hold (a shaded point not in front of the eye): the bound is
    /// then 0, which the exact test implies anyway (it needs a positive rise).
    scale: f32,
    /// View-plane units taken off `delta`.
    slack: f32,
}

impl RiseFloor {
    /// The bound for the shaded point `position` at view-plane coordinates `plane`, in a view
    /// whose plane reaches `extent` (its corner's distance from the axis: [`Frame`]'s
    /// `plane_extent`).
    fn new(position: Vec3, plane: Vec2, extent: f32, perspective: bool) -> RiseFloor {
        let floor = if perspective {
            let depth = -position.z;
            let ray = Vec2::new(position.x / depth, position.y / depth);
            let ray_length = (ray.length_squared() + 1.0).sqrt();
            let reach = extent + ray_length;
            RiseFloor {
                scale: TANGENT_EPSILON_FLOOR / ray_length,
                slack: (plane - ray).length() * (1.0 + 1.0 / 1024.0) + RISE_FLOOR_ROUNDING * reach * reach,
            }
        } else {
            let shaded = Vec2::new(position.x, position.y);
            RiseFloor {
                scale: TANGENT_EPSILON_FLOOR,
                slack: (plane - shaded).length() * (1.0 + 1.0 / 1024.0)
                    + RISE_FLOOR_ROUNDING * (extent + shaded.length()),
            }
        };
        let holds = floor.scale.is_finite() && floor.slack.is_finite() && (!perspective || position.z < 0.0);
        if holds {
            floor
        } else {
            RiseFloor::default()
        }
    }
}

/// Everything about the shaded pixel that its samples need.
#[derive(Clone, Copy)]
struct Shaded {
    index: usize,
    key: f32,
    position: Vec3,
    normal: Vec3,
    falloff_b: f32,
    pixels_per_unit: f32,
    screen: ScreenFrame,
}

/// Per-ray running state of Eq. 2.
#[derive(Clone, Copy, Default)]
struct RayState {
    horizon: f32,
    sum: f32,
    hits: u32,
}

/// What the tap tables depend on: the direction sets, the sample distances, the pixel clamp and
/// the row pitch.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TableKey {
    layout: crate::params::DirectionLayout,
    directions: u32,
    rotate_per_pixel: bool,
    steps: u32,
    step_px: f32,
    step_growth: f32,
    max_radius_px: f32,
    width: u32,
}

/// The direction sets of a parameter set and its tap tables, kept across frames: a real-time
/// caller renders many frames with the same parameters, and building the tables costs about as
/// much as a tenth of a frame.
struct TableSet {
    key: TableKey,
    direction_sets: Vec<Vec<Vec2>>,
    /// One slot per quarter pixel of radius and direction set, most of them never used: boxed,
    /// so that an empty slot costs 16 bytes (a lifted clamp has a million of them).
    tables: Vec<OnceLock<Box<TapTable>>>,
}

/// Table sets with at most this many slots are cached (the rest, e.g. `eval`'s lifted pixel clamp,
/// are built per frame).
const CACHED_TABLE_SLOTS: usize = 1 << 14;

/// Recently used table sets, most recent first.
static TABLE_SETS: Mutex<Vec<Arc<TableSet>>> = Mutex::new(Vec::new());

impl TableSet {
    fn for_params(params: &AoParams, width: u32) -> Arc<TableSet> {
        let key = TableKey {
            layout: params.layout,
            directions: params.directions,
            rotate_per_pixel: params.rotate_per_pixel,
            steps: params.steps,
            step_px: params.step_px,
            step_growth: params.step_growth,
            max_radius_px: params.max_radius_px,
            width,
        };
        let direction_sets = direction_sets(params);
        let slots = ((params.max_radius_px / RADIUS_QUANTUM).ceil() as usize + 1) * direction_sets.len();
        let build = |direction_sets| {
            Arc::new(TableSet {
                key,
                tables: (0..slots).map(|_| OnceLock::new()).collect(),
                direction_sets,
            })
        };
        if slots > CACHED_TABLE_SLOTS {
            return build(direction_sets);
        }
        let mut cache = TABLE_SETS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some(found) = cache.iter().position(|set| set.key == key) {
            let set = cache.remove(found);
            cache.insert(0, set.clone());
            return set;
        }
        let set = build(direction_sets);
        cache.insert(0, set.clone());
        cache.truncate(4);
        set
    }
}

impl Drop for Frame<'_> {
    fn drop(&mut self) {
        let mut pool = KEY_BUFFERS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        for buffer in [
            Some(std::mem::take(&mut self.keys)),
            self.split_keys.take().map(|split| split.values),
            self.split_depth.take().map(|split| split.values),
        ]
        .into_iter()
        .flatten()
        {
            if pool.len() < 4 && buffer.capacity() > 0 {
                pool.push(buffer);
            }
        }
    }
}

impl<'a> Frame<'a> {
    /// A frame for `params` on `gbuffer`; with `row_paths`, it also prepares what the
    /// row-vectorised paths read (the caller walks the image by rows, not point by point).
    fn new(
        gbuffer: &'a GBuffer,
        camera: &'a Camera,
        bounding_radius: f32,
        params: &'a AoParams,
        simd: SimdLevel,
        row_paths: bool,
    ) -> Frame<'a> {
        let (plane_step, plane_half) = (camera.view_plane_pixel_step(), camera.view_plane_coords_scale());
        let perspective = camera.is_perspective();
        let simd = simd.min(SimdLevel::detected());
        let width = gbuffer.width as usize;
        let (mut split_keys, mut split_depth) = (None, None);
        let keys = if params.estimator.is_visibility() {
            if row_paths && split_horizon_applies(params, simd) {
                // SAFETY: `simd` is capped by what the CPU has.
                split_depth = Some(unsafe { SplitLayout::depth(&gbuffer.depth, width, simd) });
            }
            Vec::new()
        } else if row_paths
            && simd >= SimdLevel::Avx2
            && split_seed_applies(params, gbuffer)
            && gbuffer.position.is_some()
        {
            let mut keys = pooled_key_buffer();
            // SAFETY: `simd` is capped by what the CPU has.
            split_keys = Some(unsafe { SplitLayout::keys(&gbuffer.depth, width, perspective, &mut keys, simd) });
            keys
        } else {
            horizon_keys(&gbuffer.depth, perspective)
        };
        Frame {
            gbuffer,
            camera,
            params,
            bounding_radius,
            keys,
            split_keys,
            split_depth,
            normals: match params.normals {
                NormalSource::GBuffer => Cow::Borrowed(&gbuffer.normal),
                NormalSource::Depth => Cow::Owned(gbuffer.normals_from_depth(camera)),
            },
            table_set: TableSet::for_params(params, gbuffer.width),
            simd,
            pixel_scale: camera.pixels_per_unit(1.0),
            diagonal: camera.viewport_diagonal(),
            plane_step,
            plane_half,
            plane_extent: if camera.is_perspective() {
                plane_half.extend(1.0).length()
            } else {
                plane_half.length()
            },
            min_plane_step: plane_step.x.abs().min(plane_step.y.abs()),
        }
    }

    /// Accessibility of one covered pixel.
    fn pixel<P: PositionSource>(&self, positions: &P, x: u32, y: u32, stats: &mut AoStats) -> f32 {
        let index = self.gbuffer.index(x, y);
        let depth = self.gbuffer.depth[index];
        // The horizon integral reads no keys, and none are built for it.
        let key = self.keys.get(index).copied().unwrap_or(0.0);
        self.shade_point(
            positions,
            x,
            y,
            depth,
            key,
            positions.at(x, y, index),
            self.normals[index],
            stats,
        )
    }

    /// What every path needs about a shaded point (view-space `position` and `normal`, linear
    /// `depth`, horizon `key`) whose samples are taken around pixel `(x, y)`: the integration
    /// radius, B of Eq. 4 and the tap table of its radius and direction set.
    #[inline(always)]
    fn setup(&self, x: u32, y: u32, depth: f32, key: f32, position: Vec3, normal: Vec3) -> (Shaded, &TapTable, f32) {
        let gb = self.gbuffer;
        let params = self.params;
        let (pixels_per_unit, radius) = self.radius_at(depth);
        let shaded = Shaded {
            index: gb.index(x, y),
            key,
            position,
            normal,
            falloff_b: params.falloff_b(radius.world),
            pixels_per_unit,
            screen: if params.space == ComputeSpace::Screen {
                ScreenFrame::new(self.camera, position, normal, depth, pixels_per_unit)
            } else {
                ScreenFrame::default()
            },
        };
        let set = set_index(self.table_set.direction_sets.len(), x, y);
        let table = self.table(set, radius_slot(radius.pixels));
        (shaded, table, radius.world)
    }

    /// Pixels per world unit at a shaded point of linear `depth`, and its integration radius.
    #[inline(always)]
    fn radius_at(&self, depth: f32) -> (f32, Radius) {
        // Same value as `Camera::pixels_per_unit(depth)`, without its per-call tangent.
        let pixels_per_unit = if self.camera.is_perspective() {
            self.pixel_scale / depth
        } else {
            self.pixel_scale
        };
        (
            pixels_per_unit,
            integration_radius_at(self.params, pixels_per_unit, self.diagonal, self.bounding_radius),
        )
    }

    /// The tap table of direction set `set` at radius slot `radius_slot` (built on first use).
    #[inline]
    fn table(&self, set: usize, radius_slot: usize) -> &TapTable {
        self.table_set.tables[radius_slot * self.table_set.direction_sets.len() + set].get_or_init(|| {
            Box::new(TapTable::new(
                self.params,
                &self.table_set.direction_sets[set],
                radius_slot as f32 * RADIUS_QUANTUM,
                step_jitter(self.table_set.direction_sets.len(), set),
                self.gbuffer.width as usize,
            ))
        })
    }

    /// Whether every sample of `table` around pixel `(x, y)` lies inside the image.
    #[inline]
    fn is_interior(&self, table: &TapTable, x: u32, y: u32) -> bool {
        let (x, y, r) = (x as i32, y as i32, table.reach);
        x >= r && y >= r && x + r < self.gbuffer.width as i32 && y + r < self.gbuffer.height as i32
    }

    /// Accessibility of a shaded point (view-space `position` and `normal`, linear `depth`,
    /// horizon `key`) whose samples are taken around pixel `(x, y)`: the pixel's own surface
    /// point, or a mesh vertex projected there (the per-vertex variant).
    #[allow(clippy::too_many_arguments)]
    fn shade_point<P: PositionSource>(
        &self,
        positions: &P,
        x: u32,
        y: u32,
        depth: f32,
        key: f32,
        position: Vec3,
        normal: Vec3,
        stats: &mut AoStats,
    ) -> f32 {
        let (shaded, table, world_radius) = self.setup(x, y, depth, key, position, normal);
        self.evaluate(positions, &shaded, table, world_radius, x, y, stats)
    }

    /// Accessibility of a set-up shaded point by the scalar or the AVX2 path.
    #[allow(clippy::too_many_arguments)]
    fn evaluate<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        world_radius: f32,
        x: u32,
        y: u32,
        stats: &mut AoStats,
    ) -> f32 {
        let params = self.params;
        if params.estimator.is_visibility() {
            let march = self.visibility_march(shaded, table, x, y, world_radius);
            let visibility = if params.estimator == Estimator::HorizonIntegral {
                self.horizon_integral(&march, x as i32, y as i32, stats)
            } else {
                self.bitmask_visibility(&march, x as i32, y as i32, stats)
            };
            return map_occlusion(params, 1.0 - visibility);
        }
        let total = if self.is_interior(table, x, y) && self.simd >= SimdLevel::Avx2 {
            stats.taps += table.tap_count;
            // SAFETY: the pixel is at least `reach` pixels from every edge, so every sample index
            // `index + delta` of the table lies inside the image.
            unsafe { simd::interior_pixel(self, positions, shaded, table, stats) }
        } else {
            self.scalar_pixel(positions, shaded, table, x as i32, y as i32, stats)
        };
        map_occlusion(params, total / table.ranges.len() as f32)
    }

    /// The stored positions when the AVX-512 path of the note's estimator applies: the common
    /// configuration (world space, direction term, stored positions) with at most 16 directions.
    fn wide_seed_positions(&self) -> Option<&'a [Vec3]> {
        let common = wide_seed_applies(self.params, self.gbuffer);
        match &self.gbuffer.position {
            Some(stored) if common && self.simd == SimdLevel::Avx512 => Some(stored),
            _ => None,
        }
    }

    /// One row by the AVX-512 path: interior pixels are gathered into blocks of up to
    /// [`wide::BLOCK_PIECES`] pieces (a piece is 8 directions of one pixel) with the same number of
    /// planned samples and run through [`wide::seed_block`]; the other pixels, and an odd piece
    /// left over, go through [`Frame::evaluate`]'s paths. Every path gives the same bits.
    fn wide_seed_row(&self, stored: &[Vec3], y: u32, row: &mut [f32], stats: &mut AoStats) {
        // With per-pixel rotation, pixels four apart share a direction set (and mostly a tap
        // table); visiting them in that order keeps consecutive pixels' taps on the same cache
        // lines. Each pixel's result is independent of the order.
        let stride = if self.table_set.direction_sets.len() > 1 { 4 } else { 1 };
        let len = row.len();
        let columns = (0..stride).flat_map(|phase| (phase..len).step_by(stride));
        self.wide_seed_pixels(stored, y, columns, row, stats);
    }

    /// [`Frame::wide_seed_row`] for the pixels of row `y` at columns `xs`.
    fn wide_seed_pixels(
        &self,
        stored: &[Vec3],
        y: u32,
        xs: impl Iterator<Item = usize>,
        row: &mut [f32],
        stats: &mut AoStats,
    ) {
        let positions = StoredPositions(stored);
        let directions = self.table_set.direction_sets[0].len();
        let pieces_per_pixel = directions.div_ceil(LANES);
        let row_start = y as usize * self.gbuffer.width as usize;
        let mut scratch = wide::Scratch::default();
        let mut block: Vec<wide::Piece<'_>> = Vec::with_capacity(wide::BLOCK_PIECES);
        // The pixel (column) of each piece of the block.
        let mut columns: Vec<usize> = Vec::with_capacity(wide::BLOCK_PIECES);
        let mut values = [0f32; wide::BLOCK_PIECES * LANES];
        // Runs the block and writes its pixels; an odd piece left over takes the AVX2 path.
        let mut flush =
            |block: &mut Vec<wide::Piece<'_>>, columns: &mut Vec<usize>, row: &mut [f32], stats: &mut AoStats| {
                if !block.len().is_multiple_of(2) {
                    let piece = block.pop().expect("odd block");
                    let column = columns.pop().expect("odd block");
                    row[column] = self.interior_avx2(&positions, &piece.shaded, piece.table, stats);
                }
                if block.is_empty() {
                    return;
                }
                // SAFETY: AVX-512 is available (`wide_seed_positions`) and every piece is interior.
                unsafe { wide::seed_block(self, stored, block, &mut scratch, stats, &mut values) };
                for first_piece in (0..block.len()).step_by(pieces_per_pixel) {
                    let rays = &values[first_piece * LANES..first_piece * LANES + directions];
                    let total = rays.iter().fold(0.0f32, |total, value| total + value);
                    row[columns[first_piece]] = map_occlusion(self.params, total / directions as f32);
                }
                block.clear();
                columns.clear();
            };
        for x in xs {
            let index = row_start + x;
            if !self.gbuffer.is_covered(index) {
                continue;
            }
            let (shaded, table, world_radius) = self.setup(
                x as u32,
                y,
                self.gbuffer.depth[index],
                self.keys[index],
                stored[index],
                self.normals[index],
            );
            if !self.is_interior(table, x as u32, y) {
                row[x] = self.evaluate(&positions, &shaded, table, world_radius, x as u32, y, stats);
                continue;
            }
            stats.taps += table.tap_count;
            if block.first().is_some_and(|first| first.table.planned != table.planned)
                || block.len() + pieces_per_pixel > wide::BLOCK_PIECES
            {
                flush(&mut block, &mut columns, row, stats);
            }
            for chunk in 0..pieces_per_pixel {
                block.push(wide::Piece::new(&shaded, table, chunk));
                columns.push(x);
            }
        }
        flush(&mut block, &mut columns, row, stats);
    }

    /// The integration radius ([`Frame::radius_at`]) and radius slot of every covered pixel of
    /// one row of linear depths (the other entries are left as they were): eight at a time with
    /// AVX2, with the scalar path's operations in its order, so the same bits.
    fn row_radii(&self, depth: &[f32], out: &mut RowRadii) {
        out.resize(depth.len());
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if self.simd >= SimdLevel::Avx2 {
            // SAFETY: the level is capped by what the CPU has (`Frame::new`).
            done = unsafe { self.row_radii_avx2(depth, out) };
        }
        for (x, &d) in depth.iter().enumerate().skip(done) {
            if d.is_finite() {
                let radius = self.radius_at(d).1;
                (out.pixels[x], out.world[x], out.slots[x]) =
                    (radius.pixels, radius.world, radius_slot(radius.pixels) as u32);
            }
        }
    }

    /// [`Frame::row_radii`] of the pixels `0..8 n` of `depth` (`n` whole vectors), except where
    /// a radius is not a number (left to the caller, which takes the pixels from the returned
    /// count on); returns how many pixels it did.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn row_radii_avx2(&self, depth: &[f32], out: &mut RowRadii) -> usize {
        use std::arch::x86_64::*;
        let perspective = self.camera.is_perspective();
        let pixel_scale = _mm256_set1_ps(self.pixel_scale);
        let (one, max_radius) = (_mm256_set1_ps(1.0), _mm256_set1_ps(self.params.max_radius_px));
        let (tiny, quanta) = (_mm256_set1_ps(1e-30), _mm256_set1_ps(RADIUS_QUANTUM));
        let infinity = _mm256_set1_ps(f32::INFINITY);
        let magnitude = _mm256_castsi256_ps(_mm256_set1_epi32(i32::MAX));
        let mut x = 0;
        while x + 8 <= depth.len() {
            // SAFETY: `x + 8 <= len` for the depths and for the outputs (resized to it).
            let d = unsafe { _mm256_loadu_ps(depth.as_ptr().add(x)) };
            // `is_finite`: below infinity in magnitude (false for NaN).
            let covered = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(d, magnitude), infinity);
            if _mm256_movemask_ps(covered) == 0 {
                x += 8;
                continue;
            }
            let pixels_per_unit = if perspective {
                _mm256_div_ps(pixel_scale, d)
            } else {
                pixel_scale
            };
            // `integration_radius_at`, operation for operation.
            let (world, pixels) = match self.params.radius {
                RadiusMode::ObjectFraction(f) => {
                    let world = _mm256_set1_ps(f * self.bounding_radius);
                    (world, _mm256_mul_ps(world, pixels_per_unit))
                }
                RadiusMode::ViewFraction(f) => {
                    let pixels = _mm256_set1_ps(f * self.diagonal);
                    (_mm256_div_ps(pixels, pixels_per_unit), pixels)
                }
                RadiusMode::World(r) => {
                    let world = _mm256_set1_ps(r);
                    (world, _mm256_mul_ps(world, pixels_per_unit))
                }
            };
            // `f32::clamp` keeps a NaN, as `max`/`min` with it second do; `f32::max` drops one,
            // as `max` with it first does.
            let clamped = _mm256_min_ps(max_radius, _mm256_max_ps(one, pixels));
            let world = _mm256_div_ps(_mm256_mul_ps(world, clamped), _mm256_max_ps(pixels, tiny));
            // `radius_slot`: the clamped radius is in [1, max_radius_px], far inside i32.
            let scaled = _mm256_div_ps(clamped, quanta);
            let whole = _mm256_cvttps_epi32(scaled);
            let half_up =
                _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_sub_ps(scaled, _mm256_cvtepi32_ps(whole)), _mm256_set1_ps(0.5));
            let slot = _mm256_sub_epi32(whole, _mm256_castps_si256(half_up));
            if _mm256_movemask_ps(_mm256_and_ps(covered, _mm256_cmp_ps::<_CMP_UNORD_Q>(clamped, clamped))) != 0 {
                // A radius that is not a number (a zero depth with a zero radius): the scalar path
                // says what its slot is.
                return x;
            }
            // SAFETY: as for the load.
            unsafe {
                _mm256_storeu_ps(out.pixels.as_mut_ptr().add(x), clamped);
                _mm256_storeu_ps(out.world.as_mut_ptr().add(x), world);
                _mm256_storeu_si256(out.slots.as_mut_ptr().add(x) as *mut __m256i, slot);
            }
            x += 8;
        }
        x
    }

    /// The groups of one image row `y` for the row-vectorised paths ([`split`]): the covered
    /// pixels (`split`'s coverage) of each residue class of the columns (mod 4), sixteen at a
    /// time; those with the same radius slot (hence tap table) form a group when there are at
    /// least [`MIN_GROUP_LANES`] of them (near the edges, a bounded one), passed to `group` with
    /// every lane's radius. The columns of the other covered pixels are pushed to `others`.
    fn split_groups(
        &self,
        split: &SplitLayout,
        y: u32,
        mut group: impl FnMut(&split::Group<'_>, &[Radius; split::GROUP]),
        others: &mut Vec<usize>,
        row_radii: &mut RowRadii,
    ) {
        let gb = self.gbuffer;
        let width = gb.width as usize;
        let sets = self.table_set.direction_sets.len();
        let row_start = y as usize * width;
        self.row_radii(&gb.depth[row_start..row_start + width], row_radii);
        // Along each sub-row of the split layout in order, which the hardware prefetcher follows.
        for residue in 0..width.min(4) {
            let set = set_index(sets, residue as u32, y);
            let count = (width - residue).div_ceil(4);
            for first in (0..count).step_by(split::GROUP) {
                let lanes = (count - first).min(split::GROUP);
                let column = |lane: usize| 4 * (first + lane) + residue;
                let mut slots = [usize::MAX; split::GROUP];
                let mut radii = [Radius {
                    pixels: 0.0,
                    world: 0.0,
                }; split::GROUP];
                let sub_row = 4 * y as usize + residue;
                let split_base = SPLIT_PAD + sub_row * split.quarter + first;
                let mut pending = split.covered(sub_row, first);
                let mut lanes_left = pending;
                while lanes_left != 0 {
                    let lane = lanes_left.trailing_zeros() as usize;
                    lanes_left &= lanes_left - 1;
                    let x = column(lane);
                    radii[lane] = Radius {
                        pixels: row_radii.pixels[x],
                        world: row_radii.world[x],
                    };
                    slots[lane] = row_radii.slots[x] as usize;
                }
                while pending != 0 {
                    let slot = slots[pending.trailing_zeros() as usize];
                    let mut same = 0u16;
                    for (lane, &lane_slot) in slots.iter().enumerate() {
                        if lane_slot == slot && pending & (1 << lane) != 0 {
                            same |= 1 << lane;
                        }
                    }
                    pending &= !same;
                    if same.count_ones() < MIN_GROUP_LANES {
                        others.extend((0..lanes).filter(|lane| same & (1 << lane) != 0).map(column));
                        continue;
                    }
                    let table = self.table(set, slot);
                    // Near the edges, rays end at their first sample outside the image.
                    let bounded = (0..lanes)
                        .any(|lane| same & (1 << lane) != 0 && !self.is_interior(table, column(lane) as u32, y));
                    group(
                        &split::Group {
                            table,
                            residue,
                            active: same,
                            bounded,
                            y: y as i32,
                            column: column(0) as i32,
                            split_base,
                            set,
                        },
                        &radii,
                    );
                }
            }
        }
    }

    /// The rows of one band (from row `y0`) of the note's estimator by the row-vectorised path
    /// ([`Frame::split_groups`], [`split::seed_group`] with AVX-512, [`split::seed_group_avx2`]
    /// with AVX2); the other pixels go through [`Frame::wide_seed_pixels`] (AVX-512) or
    /// [`Frame::pixel`]. Every path gives the same bits.
    fn split_seed_rows(&self, stored: &[Vec3], split: &SplitLayout, y0: u32, rows: &mut [f32], stats: &mut AoStats) {
        let width = self.gbuffer.width as usize;
        let directions = self.table_set.direction_sets[0].len() as f32;
        let mut scratch = split::Scratch::default();
        let mut row_radii = RowRadii::default();
        let band = rows.len() / width;
        let mut others: Vec<Vec<usize>> = vec![Vec::new(); band];
        for (band_row, (row, others)) in rows.chunks_mut(width).zip(&mut others).enumerate() {
            let y = y0 + band_row as u32;
            let group = |group: &split::Group<'_>, radii: &[Radius; split::GROUP]| {
                let falloff_b = std::array::from_fn(|lane| {
                    if group.active & (1 << lane) != 0 {
                        self.params.falloff_b(radii[lane].world)
                    } else {
                        0.0
                    }
                });
                // SAFETY: AVX2 at least is available (the split keys exist only then) and the
                // AVX-512 path is taken only at that level; the active lanes are covered pixels of
                // the table, interior unless `bounded`, and the image and the direction count are
                // within the path's limits (`split_seed_applies`).
                let totals = unsafe {
                    if self.simd == SimdLevel::Avx512 {
                        split::seed_group(self, stored, &split.values, group, &falloff_b, &mut scratch, stats)
                    } else {
                        split::seed_group_avx2(self, stored, &split.values, group, &falloff_b, &mut scratch, stats)
                    }
                };
                for lane in (0..split::GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                    row[group.column as usize + 4 * lane] = map_occlusion(self.params, totals[lane] / directions);
                }
            };
            self.split_groups(split, y, group, others, &mut row_radii);
        }
        for (band_row, (row, others)) in rows.chunks_mut(width).zip(others).enumerate() {
            let y = y0 + band_row as u32;
            if self.simd == SimdLevel::Avx512 {
                self.wide_seed_pixels(stored, y, others.into_iter(), row, stats);
            } else {
                for x in others {
                    row[x] = self.pixel(&StoredPositions(stored), x as u32, y, stats);
                }
            }
        }
    }

    /// The rows of one band (from row `y0`) of the horizon integral ([`split::horizon_group`],
    /// [`split::slice_visibility_lanes`]) or the visibility bitmask
    /// ([`bitmask::group_visibility`]) by the row-vectorised path ([`Frame::split_groups`]); the
    /// other pixels go through [`Frame::pixel`]. Every path gives the same bits.
    fn split_horizon_rows<P: PositionSource>(
        &self,
        positions: &P,
        split: &SplitLayout,
        y0: u32,
        rows: &mut [f32],
        stats: &mut AoStats,
    ) {
        let gb = self.gbuffer;
        let width = gb.width as usize;
        let perspective = self.camera.is_perspective();
        let thickness = self.params.thickness;
        let mut others = Vec::new();
        let mut row_radii = RowRadii::default();
        let mut horizons = [[0f32; split::GROUP]; split::MAX_DIRECTIONS];
        for (band_row, row) in rows.chunks_mut(width).enumerate() {
            let y = y0 + band_row as u32;
            let row_start = y as usize * width;
            let group = |group: &split::Group<'_>, radii: &[Radius; split::GROUP]| {
                // What `Frame::horizon_integral` sets up per pixel, lane by lane.
                let mut lanes = split::HorizonLanes {
                    plane_y: self.camera.pixel_center_ndc(0, y).y * self.plane_half.y,
                    ..Default::default()
                };
                for lane in (0..split::GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                    let x = group.column as u32 + 4 * lane as u32;
                    let index = row_start + x as usize;
                    let position = positions.at(x, y, index);
                    let normal = self.normals[index];
                    let view = if perspective {
                        (-position).normalize_or(Vec3::Z)
                    } else {
                        Vec3::Z
                    };
                    for axis in 0..3 {
                        lanes.position[axis][lane] = position[axis];
                        lanes.normal[axis][lane] = normal[axis];
                        lanes.view[axis][lane] = view[axis];
                    }
                    lanes.plane_x[lane] = self.camera.pixel_center_ndc(x, y).x * self.plane_half.x;
                    if self.params.estimator == Estimator::VisibilityBitmask {
                        let plane = Vec2::new(lanes.plane_x[lane], lanes.plane_y);
                        let tangent = TangentPlane::new(position, normal, plane, self.plane_step, perspective);
                        let fields = [tangent.base, tangent.per_dx, tangent.per_dy, tangent.other];
                        for (field, value) in fields.into_iter().enumerate() {
                            lanes.tangent[field][lane] = value;
                        }
                        let floor = RiseFloor::new(position, plane, self.plane_extent, perspective);
                        lanes.floor_scale[lane] = floor.scale;
                        lanes.floor_slack = lanes.floor_slack.max(floor.slack);
                    }
                    let world_radius = radii[lane].world;
                    lanes.radius_sq[lane] = world_radius * world_radius;
                    if self.params.estimator != Estimator::VisibilityBitmask {
                        // What only the horizon integral's occluders use.
                        lanes.thickness_sq[lane] = (thickness * world_radius) * (thickness * world_radius);
                        lanes.reach_sq[lane] = reach_sq(lanes.radius_sq[lane], lanes.thickness_sq[lane]);
                        lanes.line_scale[lane] = 1.0 / (-position.z).max(f32::MIN_POSITIVE);
                    }
                }
                let directions = group.table.ranges.len();
                let visibility = if self.params.estimator == Estimator::VisibilityBitmask {
                    if group.table.planned as usize > bitmask::MAX_PLANNED {
                        for lane in (0..split::GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                            let x = group.column as u32 + 4 * lane as u32;
                            row[x as usize] = self.pixel(positions, x, y, stats);
                        }
                        return;
                    }
                    // SAFETY: AVX2 at least is available (the split depths of the bitmask exist only
                    // then, `split_horizon_applies`), and `group_visibility` takes the path of
                    // `self.simd`; the active lanes are covered pixels of the table, interior unless
                    // `bounded`; the table has at most `split::MAX_DIRECTIONS` directions and plans at
                    // most `MAX_PLANNED` samples.
                    let (visibility, taps) = unsafe { bitmask::group_visibility(self, &split.values, group, &lanes) };
                    stats.taps += taps;
                    visibility
                } else {
                    // SAFETY: AVX2 at least is available (the split depths exist only then) and the
                    // AVX-512 path is taken only at that level; the active lanes are covered pixels
                    // of the table, interior unless `bounded`; the table has at most
                    // `split::MAX_DIRECTIONS` directions (`split_horizon_applies`).
                    unsafe {
                        let horizons = &mut horizons[..directions];
                        stats.taps += if self.simd == SimdLevel::Avx512 {
                            split::horizon_group(self, &split.values, group, &lanes, horizons)
                        } else {
                            split::horizon_group_avx2(self, &split.values, group, &lanes, horizons)
                        };
                        split::slice_visibility_lanes(
                            &self.table_set.direction_sets[group.set],
                            horizons,
                            &lanes,
                            self.simd,
                        )
                    }
                };
                for lane in (0..split::GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                    row[group.column as usize + 4 * lane] = map_occlusion(self.params, 1.0 - visibility[lane]);
                }
            };
            others.clear();
            self.split_groups(split, y, group, &mut others, &mut row_radii);
            for &x in &others {
                row[x] = self.pixel(positions, x as u32, y, stats);
            }
        }
    }

    /// The AVX2 path of an interior pixel whose taps are already counted.
    fn interior_avx2<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        stats: &mut AoStats,
    ) -> f32 {
        // SAFETY: only called for interior pixels on a CPU with AVX-512 (hence AVX2).
        let total = unsafe { simd::interior_pixel(self, positions, shaded, table, stats) };
        map_occlusion(self.params, total / table.ranges.len() as f32)
    }

    /// Sum over directions of the per-ray values, one sample at a time.
    fn scalar_pixel<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> f32 {
        let (width, height) = (self.gbuffer.width, self.gbuffer.height);
        let mut total = 0.0f32;
        for &(start, end) in &table.ranges {
            let mut ray = RayState::default();
            for tap in &table.taps[start..end] {
                let (qx, qy) = (x + tap.dx, y + tap.dy);
                // Offsets grow along the ray, so the first sample outside the image ends it.
                if qx as u32 >= width || qy as u32 >= height {
                    break;
                }
                stats.taps += 1;
                let q_index = (shaded.index as isize + tap.delta) as usize;
                let coefficient = (self.keys[q_index] - shaded.key) * tap.inv_distance;
                if coefficient > ray.horizon {
                    ray.horizon = coefficient;
                    self.visible_sample(positions, shaded, q_index, &mut ray, stats);
                }
            }
            total += self.ray_value(&ray, table);
        }
        total
    }

    /// What the visibility estimators' marches need about shaded point `shaded` of pixel
    /// `(x, y)` with tap table `table` and world radius `world_radius`.
    fn visibility_march<'t>(
        &self,
        shaded: &'t Shaded,
        table: &'t TapTable,
        x: u32,
        y: u32,
        world_radius: f32,
    ) -> HorizonMarch<'t> {
        let thickness = self.params.thickness * world_radius;
        let plane = self.camera.pixel_center_ndc(x, y) * self.plane_half;
        HorizonMarch {
            shaded,
            table,
            plane,
            tangent: TangentPlane::new(
                shaded.position,
                shaded.normal,
                plane,
                self.plane_step,
                self.camera.is_perspective(),
            ),
            view: if self.camera.is_perspective() {
                (-shaded.position).normalize_or(Vec3::Z)
            } else {
                Vec3::Z
            },
            radius_sq: world_radius * world_radius,
            thickness_sq: thickness * thickness,
            line_scale: 1.0 / (-shaded.position.z).max(f32::MIN_POSITIVE),
        }
    }

    /// The truth-matched estimator (see [`Estimator::HorizonIntegral`]): cosine-weighted
    /// visibility of the shaded point, hard cutoff at `world_radius`. Each direction is half a
    /// slice; its horizon is the largest cosine to the view vector of the samples within the
    /// radius ([`Frame::scalar_horizon`] and its SIMD twins), and [`slice_visibility`] integrates
    /// the visible arcs.
    ///
    /// The samples' positions are reconstructed from their depth (one fetch per tap rather than
    /// three, stored positions or not); the shaded point keeps its own position (stored,
    /// reconstructed, or a projected vertex).
    fn horizon_integral(&self, march: &HorizonMarch<'_>, x: i32, y: i32, stats: &mut AoStats) -> f32 {
        let (shaded, table, view) = (march.shaded, march.table, march.view);
        let directions = table.ranges.len();
        // Largest cosine to the view vector per direction, -1 where nothing rises above the
        // tangent plane within the radius.
        let (mut few, mut many) = ([-1.0f32; 2 * LANES], Vec::new());
        let horizons = if directions <= few.len() {
            &mut few[..]
        } else {
            many.resize(directions, -1.0f32);
            &mut many[..]
        };
        let interior = self.is_interior(table, x as u32, y as u32);
        if !interior && self.simd == SimdLevel::Avx512 {
            // SAFETY: the CPU has AVX-512 and `march.shaded` is pixel (x, y).
            stats.taps += unsafe { wide::bounded_horizons(self, march, x, y, &mut horizons[..directions]) };
        } else if interior && self.simd >= SimdLevel::Avx2 {
            stats.taps += table.tap_count;
            // SAFETY: the CPU has the selected level and the pixel is at least `reach` pixels
            // from every edge, so every sample index of the table is a valid pixel.
            unsafe {
                if self.simd == SimdLevel::Avx512 {
                    wide::horizons(self, march, &mut horizons[..directions]);
                } else {
                    simd::horizons(self, march, &mut horizons[..directions]);
                }
            }
        } else {
            for (d, horizon) in horizons[..directions].iter_mut().enumerate() {
                *horizon = self.scalar_horizon(march, d, x, y, stats);
            }
        }
        let set = set_index(self.table_set.direction_sets.len(), x as u32, y as u32);
        let dirs = &self.table_set.direction_sets[set];
        if self.simd >= SimdLevel::Avx2 {
            // SAFETY: the CPU has AVX2 (`simd` never exceeds the detected level).
            unsafe { simd::slice_visibility(dirs, &horizons[..directions], view, shaded.normal) }
        } else {
            slice_visibility(dirs, &horizons[..directions], view, shaded.normal)
        }
    }

    /// The visibility-bitmask estimator (see [`Estimator::VisibilityBitmask`]): per direction,
    /// the [`BITMASK_SECTORS`] sectors of the half-slice that samples occlude
    /// ([`Frame::sector_mask`]), integrated by [`occluded_lanes`]; normalised by the
    /// open-hemisphere sum as [`slice_visibility`] is, so an open surface is exactly 1.
    fn bitmask_visibility(&self, march: &HorizonMarch<'_>, x: i32, y: i32, stats: &mut AoStats) -> f32 {
        if self.simd >= SimdLevel::Avx2 && march.table.planned as usize <= bitmask::MAX_PLANNED {
            // SAFETY: the CPU has AVX2 (`simd` never exceeds the detected level) and the table
            // plans at most `MAX_PLANNED` samples.
            unsafe { simd::bitmask_visibility(self, march, x, y, stats) }
        } else {
            // SAFETY: without the lane march there is nothing to uphold.
            unsafe { self.bitmask_lanes::<false>(march, x, y, stats) }
        }
    }

    /// [`Frame::bitmask_visibility`], eight directions at a time; the sector masks by the lane
    /// march ([`bitmask::sector_masks`], `IN_LANES`) or one direction at a time
    /// ([`Frame::sector_mask`]).
    ///
    /// # Safety
    /// With `IN_LANES`, the CPU must have AVX2 and the table plan at most
    /// [`bitmask::MAX_PLANNED`] samples.
    #[inline(always)]
    unsafe fn bitmask_lanes<const IN_LANES: bool>(
        &self,
        march: &HorizonMarch<'_>,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> f32 {
        let (shaded, view, table) = (march.shaded, march.view, march.table);
        let set = set_index(self.table_set.direction_sets.len(), x as u32, y as u32);
        let dirs = &self.table_set.direction_sets[set];
        let bounded = !self.is_interior(table, x as u32, y as u32);
        let (mut visible_total, mut open_total) = (0.0f32, 0.0f32);
        for (chunk, dirs) in dirs.chunks(LANES).enumerate() {
            let (mut dir_x, mut dir_y) = ([0f32; LANES], [0f32; LANES]);
            for (l, dir) in dirs.iter().enumerate() {
                (dir_x[l], dir_y[l]) = (dir.x, dir.y);
            }
            let (mut weighted, mut slices) = ([false; LANES], [HalfSlice::default(); LANES]);
            for l in 0..LANES {
                (weighted[l], slices[l]) = HalfSlice::lane(dir_x[l], dir_y[l], view, shaded.normal);
            }
            // Padding lanes, slices without weight and sides too thin for sectors (infinite
            // scale: open, with nothing to march) are not marched.
            let mut scales = [0f32; LANES];
            for l in 0..dirs.len() {
                if weighted[l] && slices[l].sector_scale.is_finite() {
                    scales[l] = slices[l].sector_scale;
                }
            }
            let mut masks = [0u32; LANES];
            if IN_LANES {
                // SAFETY: the caller checked AVX2 and the table's length; `bounded` is set unless
                // every sample of the table around (x, y) lies inside the image.
                stats.taps += unsafe { bitmask::sector_masks(self, march, chunk, &scales, x, y, bounded, &mut masks) };
            } else {
                for l in 0..LANES {
                    if scales[l] > 0.0 {
                        masks[l] = self.sector_mask(march, &slices[l], chunk * LANES + l, x, y, stats);
                    }
                }
            }
            let occluded = occluded_lanes(&slices, masks);
            for l in 0..dirs.len() {
                if weighted[l] {
                    visible_total += slices[l].open - occluded[l];
                    open_total += slices[l].open;
                }
            }
        }
        if open_total > 0.0 {
            (visible_total / open_total).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// The sectors of direction `d`'s half-slice hidden by its samples. The march is cut into
    /// occluders, runs of consecutive covered samples on one continuous surface: each sample
    /// within [`RUN_LINK`] lateral pixel spacings (at its depth) of the previous one. An occluder whose samples above the shaded point's tangent plane span `extent`
    /// (at least one spacing; the part of a run below that plane is the surface it stands on,
    /// not the occluder) is taken to reach `depth_ratio x extent` behind its front surface, and
    /// each of its samples hides the segment of its line of sight from the front surface to
    /// that depth ([`segment_sectors`]).
    /// A run's depth is known only at its end, so its samples above the tangent plane are visited
    /// twice (the second time from cache; [`AoStats::taps`] counts each tap once).
    #[allow(clippy::too_many_arguments)]
    fn sector_mask(
        &self,
        march: &HorizonMarch<'_>,
        slice: &HalfSlice,
        d: usize,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> u32 {
        let (width, height) = (self.gbuffer.width, self.gbuffer.height);
        let shaded = march.shaded;
        let (start, end) = march.table.ranges[d];
        let taps = &march.table.taps[start..end];
        let perspective = self.camera.is_perspective();
        let front_of = |tap: &Tap| -> Option<Vec3> {
            let depth = self.gbuffer.depth[(shaded.index as isize + tap.delta) as usize];
            depth
                .is_finite()
                .then(|| march.sample_position(self.plane_step, tap.dx as f32, tap.dy as f32, depth, perspective))
        };
        let mut mask = 0u32;
        // Only the samples above the tangent plane can hide anything (`segment_sectors` tests
        // the same), so the second visit covers the run's taps from its first such sample to
        // its last, and a run with none is not visited again.
        let mut emit = |run: &Run| {
            let Some(above) = run.above else { return };
            let thickness = self.params.depth_ratio * (above.last - above.first).length().max(run.first_spacing);
            for tap in &taps[above.first_tap..=above.last_tap] {
                if let Some(front) = front_of(tap) {
                    let rise = march.tangent.rise(tap.dx as f32, tap.dy as f32, -front.z, perspective);
                    let offset = front - shaded.position;
                    mask |= segment_sectors(march, slice, front, offset, rise, thickness, perspective);
                }
            }
        };
        let mut run: Option<Run> = None;
        let units_per_pixel = 1.0 / self.pixel_scale;
        for (k, tap) in taps.iter().enumerate() {
            let (qx, qy) = (x + tap.dx, y + tap.dy);
            if qx as u32 >= width || qy as u32 >= height {
                break;
            }
            stats.taps += 1;
            let Some(front) = front_of(tap) else {
                if let Some(open) = run.take() {
                    emit(&open);
                }
                continue;
            };
            let offset = front - shaded.position;
            // The lateral length of one pixel step at the sample's depth.
            let lateral = if perspective { -front.z } else { 1.0 };
            let spacing = (tap.step_px * lateral) * units_per_pixel;
            let link = RUN_LINK * spacing;
            match &mut run {
                Some(open) if (offset - open.last).length_squared() <= link * link => open.last = offset,
                _ => {
                    if let Some(open) = run.take() {
                        emit(&open);
                    }
                    run = Some(Run {
                        last: offset,
                        first_spacing: spacing,
                        above: None,
                    });
                }
            }
            let rise = march.tangent.rise(tap.dx as f32, tap.dy as f32, -front.z, perspective);
            if let Some(open) = &mut run {
                if rise > 0.0 && rise * rise > TANGENT_EPSILON_SQ * offset.length_squared() {
                    open.above = Some(match open.above {
                        Some(above) => Above {
                            last: offset,
                            last_tap: k,
                            ..above
                        },
                        None => Above {
                            first: offset,
                            last: offset,
                            first_tap: k,
                            last_tap: k,
                        },
                    });
                }
            }
        }
        if let Some(open) = run.take() {
            emit(&open);
        }
        mask
    }

    /// The horizon of direction `d` (largest cosine to the view vector of the samples within
    /// the radius and above the tangent plane), one sample at a time, as the largest
    /// [`HorizonMarch::key`]. The maximum does not depend on the order of the samples, so the SIMD
    /// twins, which run the same operations per sample, give the same bits.
    fn scalar_horizon(&self, march: &HorizonMarch<'_>, d: usize, x: i32, y: i32, stats: &mut AoStats) -> f32 {
        let (width, height) = (self.gbuffer.width, self.gbuffer.height);
        let shaded = march.shaded;
        let (start, end) = march.table.ranges[d];
        let perspective = self.camera.is_perspective();
        let mut horizon_key = -1.0f32;
        for tap in &march.table.taps[start..end] {
            let (qx, qy) = (x + tap.dx, y + tap.dy);
            if qx as u32 >= width || qy as u32 >= height {
                break;
            }
            stats.taps += 1;
            let q_index = (shaded.index as isize + tap.delta) as usize;
            let depth = self.gbuffer.depth[q_index];
            if !depth.is_finite() {
                continue;
            }
            let front = march.sample_position(self.plane_step, tap.dx as f32, tap.dy as f32, depth, perspective);
            let Some((offset, distance_sq)) = march.occluder(front, front - shaded.position, perspective) else {
                continue;
            };
            if distance_sq <= 0.0 {
                continue;
            }
            // Samples at or below the tangent plane cannot occlude the hemisphere; skipping them
            // also keeps snapped (slightly off-slice) samples of a flat surface, and
            // depth-precision noise on it, from raising the horizon. `above > eps |offset|`:
            let above = offset.dot(shaded.normal);
            if above <= 0.0 || above * above <= TANGENT_EPSILON_SQ * distance_sq {
                continue;
            }
            horizon_key = horizon_key.max(HorizonMarch::key(offset.dot(march.view), distance_sq));
        }
        HorizonMarch::cosine(horizon_key)
    }

    /// Eq. 2 for one finished ray.
    #[inline]
    fn ray_value(&self, ray: &RayState, table: &TapTable) -> f32 {
        match self.params.normalization {
            Normalization::Hits => ray.sum / ray.hits.max(1) as f32,
            Normalization::Steps => ray.sum / table.planned,
        }
    }

    /// Eq. 3 and 4 for a sample that rose above the horizon.
    #[inline]
    fn visible_sample<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        q_index: usize,
        ray: &mut RayState,
        stats: &mut AoStats,
    ) {
        stats.visible_samples += 1;
        let params = self.params;
        let width = self.gbuffer.width as usize;
        let (qx, qy) = ((q_index % width) as u32, (q_index / width) as u32);
        // Eq. 3 as `dot = N . (O - P)` against `min_cos * |O - P|`, so that only a counted sample
        // pays for a division: `dot / (|O - P| (B d^2 + 1))`.
        let (dot, length, distance_sq) = match params.space {
            ComputeSpace::World => {
                let to_occluder = positions.at(qx, qy, q_index) - shaded.position;
                let distance_sq = to_occluder.length_squared();
                let dot = match params.term {
                    OcclusionTerm::Direction => shaded.normal.dot(to_occluder),
                    OcclusionTerm::OccluderNormal => -self.normals[q_index].dot(to_occluder),
                };
                (dot, distance_sq.sqrt(), distance_sq)
            }
            ComputeSpace::Screen => {
                let offset = IVec2::new(qx as i32, qy as i32)
                    - IVec2::new((shaded.index % width) as i32, (shaded.index / width) as i32);
                let to_occluder = shaded.screen.offset(offset, self.keys[q_index] - shaded.key);
                let length_sq = to_occluder.length_squared();
                let dot = match params.term {
                    OcclusionTerm::Direction => shaded.screen.normal.dot(to_occluder),
                    OcclusionTerm::OccluderNormal => {
                        let o = positions.at(qx, qy, q_index);
                        -shaded.screen.normal_of(self.normals[q_index], o).dot(to_occluder)
                    }
                };
                (
                    dot,
                    length_sq.sqrt(),
                    length_sq / (shaded.pixels_per_unit * shaded.pixels_per_unit),
                )
            }
        };
        if length > 0.0 && dot > params.min_cos_angle * length {
            ray.sum += dot / (length * (shaded.falloff_b * distance_sq + 1.0));
            ray.hits += 1;
        }
    }
}

/// What the horizon march of one shaded point needs besides the frame.
struct HorizonMarch<'t> {
    shaded: &'t Shaded,
    table: &'t TapTable,
    /// [`Camera::view_plane_coords`] of the shaded pixel.
    plane: Vec2,
    /// Unit vector from the shaded point towards the eye (perspective) or `+z`.
    view: Vec3,
    /// The world radius squared.
    radius_sq: f32,
    /// [`AoParams::thickness`] in world units, squared.
    thickness_sq: f32,
    /// `1 / depth` of the shaded point: scales lines of sight to about unit length.
    line_scale: f32,
    /// The shaded point's tangent plane (the bitmask's test of its samples).
    tangent: TangentPlane,
}

impl HorizonMarch<'_> {
    /// A bound on the squared distance of the samples whose line of sight can enter the radius
    /// behind their front surface: a point within the radius R of P at most T beyond the front
    /// point O along the line has `|O - P| <= R + T`. With 2% to spare, so that rounding in
    /// [`HorizonMarch::occluder`] cannot pass a sample beyond it: the SIMD paths skip the line of
    /// sight for vectors with no sample within it, which then gives the same bits.
    fn reach_sq(&self) -> f32 {
        reach_sq(self.radius_sq, self.thickness_sq)
    }

    /// View-space position of the sample `(dx, dy)` pixels away with linear depth `depth`:
    /// [`Camera::unproject`] with the sample's view-plane coordinates stepped from the shaded
    /// pixel's. The SIMD twins compute it with the same operations in the same order.
    #[inline(always)]
    fn sample_position(&self, step: Vec2, dx: f32, dy: f32, depth: f32, perspective: bool) -> Vec3 {
        let coords_x = self.plane.x + dx * step.x;
        let coords_y = self.plane.y + dy * step.y;
        if perspective {
            Vec3::new(coords_x * depth, coords_y * depth, -depth)
        } else {
            Vec3::new(coords_x, coords_y, -depth)
        }
    }

    /// The highest occluding point of a sample, as an offset from the shaded point (scaled, see
    /// below) and its squared length, or `None` when the sample cannot occlude: the front surface
    /// `front` itself (offset `offset`) within the radius; beyond it, the first point of the
    /// line of sight behind the front surface, `front + t dir` with `0 <= t <= thickness`, that
    /// lies within the radius (seen from P, the angle of a point moves monotonically along a
    /// line, so the first such point is the highest).
    ///
    /// The line is `offset + s l` with `l = front / depth_P` (perspective) or `-z`, entered at
    /// `s = e / |l|^2`, `e = -(l . o) - sqrt((l . o)^2 - |l|^2 (|o|^2 - R^2))`; the thickness test
    /// is `e^2 <= T^2 |l|^2`. Instead of the point itself this returns `|l|^2` times its offset,
    /// `|l|^2 o + e l`, with squared length `|l|^4 R^2`: the same direction, so the same
    /// tangent-plane test and horizon key, without the division (and without normalising `l`).
    #[inline(always)]
    fn occluder(&self, front: Vec3, offset: Vec3, perspective: bool) -> Option<(Vec3, f32)> {
        let distance_sq = (offset.x * offset.x + offset.y * offset.y) + offset.z * offset.z;
        if distance_sq <= self.radius_sq {
            return Some((offset, distance_sq));
        }
        if self.thickness_sq <= 0.0 {
            return None;
        }
        let line = if perspective {
            Vec3::new(
                front.x * self.line_scale,
                front.y * self.line_scale,
                front.z * self.line_scale,
            )
        } else {
            Vec3::NEG_Z
        };
        let line_sq = (line.x * line.x + line.y * line.y) + line.z * line.z;
        let along = (line.x * offset.x + line.y * offset.y) + line.z * offset.z;
        let discriminant = along * along - line_sq * (distance_sq - self.radius_sq);
        let entry = -along - discriminant.max(0.0).sqrt();
        if along < 0.0 && discriminant >= 0.0 && entry * entry <= self.thickness_sq * line_sq {
            let scaled = Vec3::new(
                offset.x * line_sq + line.x * entry,
                offset.y * line_sq + line.y * entry,
                offset.z * line_sq + line.z * entry,
            );
            Some((scaled, (line_sq * line_sq) * self.radius_sq))
        } else {
            None
        }
    }

    /// A sample's horizon key `c |c|` for its cosine `c = toward_view / |O-P|` to the view
    /// vector, from `toward_view = (O-P) . view` and `distance_sq = |O-P|^2`: it grows with `c`,
    /// and costs a division but no square root. `+ 0.0` turns `-0` into `+0`, so that every
    /// maximum instruction picks the same bits.
    #[inline(always)]
    fn key(toward_view: f32, distance_sq: f32) -> f32 {
        toward_view * toward_view.abs() / distance_sq + 0.0
    }

    /// The cosine of a horizon key ([`HorizonMarch::key`]); the empty horizon, key -1, is -1.
    #[inline(always)]
    fn cosine(key: f32) -> f32 {
        if key < 0.0 {
            -(-key).sqrt()
        } else {
            key.sqrt()
        }
    }
}

/// [`HorizonMarch::reach_sq`] from the squared radius and thickness.
#[inline]
fn reach_sq(radius_sq: f32, thickness_sq: f32) -> f32 {
    let reach = radius_sq.sqrt() + thickness_sq.sqrt();
    reach * reach * 1.02
}

/// The coefficients of [`acos_poly`]'s polynomial in `|x|`, highest power first (Abramowitz &
/// Stegun 4.4.46 as published, rounded to f32 by the compiler); shared with its SIMD twin.
// The coefficients as published.
#[allow(clippy::excessive_precision)]
pub(crate) const ACOS_POLY: [f32; 8] = [
    -0.001_262_491_1,
    0.006_670_090_1,
    -0.017_088_125_6,
    0.030_891_881,
    -0.050_174_304_6,
    0.088_978_987_4,
    -0.214_598_801_6,
    1.570_796_305,
];

/// `acos` on `[-1, 1]` by Abramowitz & Stegun 4.4.46 (absolute error below 2e-8 in exact
/// arithmetic, about 2e-7 in f32): a polynomial the compiler can vectorise, where the library
/// call cannot be. Horner's rule over `ACOS_POLY` (adding a negative coefficient is the
/// published subtraction, exactly).
#[inline(always)]
pub fn acos_poly(x: f32) -> f32 {
    let a = x.abs();
    let p = ACOS_POLY[1..].iter().fold(ACOS_POLY[0], |p, &c| p * a + c);
    let r = (1.0 - a).max(0.0).sqrt() * p;
    if x < 0.0 {
        std::f32::consts::PI - r
    } else {
        r
    }
}

/// The normal projected into the half-slice of screen direction `(dir_x, dir_y)` (image rows
/// grow downwards): `(n . view, n . u, |n_p|)` with `u` the unit vector of the slice orthogonal
/// to `view`, i.e. `|n_p| cos(gamma)`, `|n_p| sin(gamma)` and `|n_p|` (see [`half_slice`]).
#[inline(always)]
fn slice_normal(dir_x: f32, dir_y: f32, view: Vec3, normal: Vec3) -> (f32, f32, f32) {
    let dir_y = -dir_y;
    let normal_on_view = normal.x * view.x + normal.y * view.y + normal.z * view.z;
    // u = (dir - view (dir . view)) / |...|, and |...|^2 = |dir|^2 - (dir . view)^2.
    let dir_on_view = dir_x * view.x + dir_y * view.y;
    let ortho_sq = (dir_x * dir_x + dir_y * dir_y) - dir_on_view * dir_on_view;
    let normal_on_dir = normal.x * dir_x + normal.y * dir_y;
    let normal_on_ortho = if ortho_sq > 0.0 {
        (normal_on_dir - normal_on_view * dir_on_view) / ortho_sq.sqrt()
    } else {
        0.0
    };
    let proj_length = (normal_on_view * normal_on_view + normal_on_ortho * normal_on_ortho).sqrt();
    (normal_on_view, normal_on_ortho, proj_length)
}

/// The visible arc of one half-slice (Jimenez et al. 2016): for screen direction `dir` (image
/// rows grow downwards), the slice plane holds `view` and `dir`; `normal` is projected into it,
/// its length `|n_p|` weighting the slice and its angle `gamma` to `view` centring the
/// cosine-weighted arc, and the visible arc ends at the horizon angle
/// `h = min(acos(horizon_cos), gamma + pi/2)`:
/// `|n_p| a(h)` with `a(h) = (-cos(2h - gamma) + cos(gamma) + 2 h sin(gamma)) / 4`, and the same
/// for an open horizon, `a(gamma + pi/2) = (2 cos(gamma) + (2 gamma + pi) sin(gamma)) / 4`.
///
/// With `u` the unit vector of the slice orthogonal to `view`, `|n_p| cos(gamma) = n . view` and
/// `|n_p| sin(gamma) = n . u`, and `cos(2h - gamma)` expands by the double-angle identities, so
/// the only transcendental functions are two [`acos_poly`]. Returns `(visible, open)`; `(0, 0)`
/// for a normal perpendicular to the slice.
#[inline(always)]
fn half_slice(dir_x: f32, dir_y: f32, horizon_cos: f32, view: Vec3, normal: Vec3) -> (f32, f32) {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (normal_on_view, normal_on_ortho, proj_length) = slice_normal(dir_x, dir_y, view, normal);
    let in_slice = proj_length > 1e-6;
    let safe_length = if in_slice { proj_length } else { 1.0 };
    let cos_gamma = (normal_on_view / safe_length).clamp(-1.0, 1.0);
    let gamma = if normal_on_ortho < 0.0 {
        -acos_poly(cos_gamma)
    } else {
        acos_poly(cos_gamma)
    };
    let cos_theta = horizon_cos.clamp(-1.0, 1.0);
    let theta = acos_poly(cos_theta);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let clamped = theta - gamma >= FRAC_PI_2;
    let h = if clamped { gamma + FRAC_PI_2 } else { theta };
    // |n_p| cos(2h - gamma), with |n_p| cos(gamma) and |n_p| sin(gamma) as above.
    let weighted_cos_2h_minus_gamma = if clamped {
        -normal_on_view
    } else {
        (2.0 * cos_theta * cos_theta - 1.0) * normal_on_view + (2.0 * cos_theta * sin_theta) * normal_on_ortho
    };
    let visible = 0.25 * (normal_on_view - weighted_cos_2h_minus_gamma + 2.0 * h * normal_on_ortho);
    let open = 0.25 * (2.0 * normal_on_view + (2.0 * gamma + PI) * normal_on_ortho);
    if in_slice {
        (visible, open)
    } else {
        (0.0, 0.0)
    }
}

/// Cosine-weighted visibility from the horizons of every direction of `dirs` (see
/// [`half_slice`]): the visible arcs summed and divided by the same sum for an open hemisphere
/// (rather than by N/2), which cancels the error of the finite set of slices, so an open surface
/// is exactly 1 whatever its tilt. Directions go [`LANES`] at a time through straight-line code
/// the compiler vectorises; the sums run in direction order, so every instruction set gives the
/// same bits.
#[inline(always)]
fn slice_visibility(dirs: &[Vec2], horizons: &[f32], view: Vec3, normal: Vec3) -> f32 {
    let (mut visible_total, mut open_total) = (0.0f32, 0.0f32);
    for (dirs, horizons) in dirs.chunks(LANES).zip(horizons.chunks(LANES)) {
        let (mut dir_x, mut dir_y, mut horizon) = ([0f32; LANES], [0f32; LANES], [-1f32; LANES]);
        for (l, dir) in dirs.iter().enumerate() {
            (dir_x[l], dir_y[l], horizon[l]) = (dir.x, dir.y, horizons[l]);
        }
        let (mut visible, mut open) = ([0f32; LANES], [0f32; LANES]);
        for l in 0..LANES {
            (visible[l], open[l]) = half_slice(dir_x[l], dir_y[l], horizon[l], view, normal);
        }
        for l in 0..dirs.len() {
            visible_total += visible[l];
            open_total += open[l];
        }
    }
    if open_total > 0.0 {
        (visible_total / open_total).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The sectors of `slice` that one sample hides (see [`Frame::sector_mask`]): the segment of
/// the line of sight from its front surface `front` (`offset` from the shaded point, `rise`
/// above its tangent plane: [`TangentPlane::rise`]) to `thickness` behind it, clipped to the
/// ball of the world radius.
#[inline(always)]
fn segment_sectors(
    march: &HorizonMarch<'_>,
    slice: &HalfSlice,
    front: Vec3,
    offset: Vec3,
    rise: f32,
    thickness: f32,
    perspective: bool,
) -> u32 {
    // A front surface not above the tangent plane hides nothing: the line of sight behind it
    // only sinks further (for a surface facing the camera). The march's own test (the SIMD
    // marches call this only for the samples it passes).
    if rise <= 0.0 || rise * rise <= TANGENT_EPSILON_SQ * offset.length_squared() {
        return 0;
    }
    // The line of sight through O, away from the eye, unit length.
    let line = if perspective {
        front * (1.0 / front.length())
    } else {
        Vec3::NEG_Z
    };
    // |offset + t line|^2 <= R^2 for t between the roots of
    // t^2 + 2 t (line . offset) + |offset|^2 - R^2.
    let along = line.dot(offset);
    let discriminant = along * along - (offset.length_squared() - march.radius_sq);
    if discriminant < 0.0 {
        return 0;
    }
    let root = discriminant.sqrt();
    let (near, far) = ((-along - root).max(0.0), (-along + root).min(thickness));
    if near >= far {
        return 0;
    }
    // A front surface inside the ball is the segment's first point, already tested above.
    let (first, last) = (offset + line * near, offset + line * far);
    let (first_sq, last_sq) = (first.length_squared(), last.length_squared());
    if near > 0.0 {
        let above = first.dot(march.shaded.normal);
        if above <= 0.0 || above * above <= TANGENT_EPSILON_SQ * first_sq {
            return 0;
        }
    }
    if last_sq <= 0.0 {
        return 0;
    }
    let first_cos = first.dot(march.view) / first_sq.sqrt();
    let last_cos = last.dot(march.view) / last_sq.sqrt();
    let (from, to) = (
        slice.sector(first_cos.max(last_cos)),
        slice.sector(first_cos.min(last_cos)),
    );
    sectors_below(to) & !sectors_below(from)
}

/// Consecutive samples of a march belong to one occluder when they are at most this many
/// lateral pixel spacings apart in view space (a surface up to about 83 degrees from facing the
/// camera stays one occluder; a depth jump to another surface starts a new one, and so does a
/// plane seen at a more grazing angle). Chosen with [`AoParams::depth_ratio`] by measurement
/// (BENCHMARKS.md, "Visibility bitmask").
pub const RUN_LINK: f32 = 8.0;

/// One occluder of [`Frame::sector_mask`] being marched: the offset from the shaded point of
/// its latest sample, the lateral spacing at its first sample, and its samples above the
/// shaded point's tangent plane.
struct Run {
    last: Vec3,
    first_spacing: f32,
    above: Option<Above>,
}

/// The first and latest samples of a [`Run`] above the shaded point's tangent plane: their
/// offsets from the shaded point and their taps (in the direction's taps).
#[derive(Clone, Copy)]
struct Above {
    first: Vec3,
    last: Vec3,
    first_tap: usize,
    last_tap: usize,
}

/// Sectors per half-slice of [`Estimator::VisibilityBitmask`] (one bit each of a `u32`).
pub const BITMASK_SECTORS: u32 = 32;

/// The bits of the sectors `0..count` (`count <= 32`).
#[inline(always)]
fn sectors_below(count: u32) -> u32 {
    if count >= 32 {
        u32::MAX
    } else {
        (1u32 << count) - 1
    }
}

/// One half-slice of the visibility bitmask, as [`half_slice`] sees it: the slice holds `view`
/// and the screen direction, `normal_on_view = n . view = |n_p| cos(gamma)` and
/// `normal_on_ortho = n . u = |n_p| sin(gamma)`. The hemisphere on this side spans angles
/// `theta` from the view vector up to the tangent plane at `gamma + pi/2`, whose cosine is
/// `-sin(gamma)`; the sectors divide that range evenly in `cos(theta)`, sector `i` covering
/// cosines `1 - i w .. 1 - (i + 1) w` with `w = (1 + sin(gamma)) / 32`. Even in the cosine
/// because the slice's measure `cos(theta - gamma) sin(theta) dtheta` is then a bounded weight
/// times `d cos(theta)`; and it needs no `acos` per sample.
#[derive(Clone, Copy, Default)]
struct HalfSlice {
    normal_on_view: f32,
    normal_on_ortho: f32,
    gamma: f32,
    /// `cos(gamma + pi/2)`, the cosine of the tangent-plane end.
    limit_cos: f32,
    /// `32 / (1 - limit_cos)`: sectors per unit of cosine (infinite for a vanishing side).
    sector_scale: f32,
    /// The cosine-weighted measure of the whole side, `a(gamma + pi/2)` of [`half_slice`].
    open: f32,
}

impl HalfSlice {
    /// The half-slice of screen direction `(dir_x, dir_y)` (image rows grow downwards); `None`
    /// for a normal perpendicular to the slice (no weight).
    #[cfg(test)]
    fn new(dir_x: f32, dir_y: f32, view: Vec3, normal: Vec3) -> Option<HalfSlice> {
        let (weighted, slice) = HalfSlice::lane(dir_x, dir_y, view, normal);
        weighted.then_some(slice)
    }

    /// `HalfSlice::new` (tests) without branches, for lanes: whether the slice has weight, and the
    /// slice (its values are meaningless without weight).
    #[inline(always)]
    fn lane(dir_x: f32, dir_y: f32, view: Vec3, normal: Vec3) -> (bool, HalfSlice) {
        use std::f32::consts::PI;
        let (normal_on_view, normal_on_ortho, proj_length) = slice_normal(dir_x, dir_y, view, normal);
        let weighted = proj_length > 1e-6;
        let safe_length = if weighted { proj_length } else { 1.0 };
        let cos_gamma = (normal_on_view / safe_length).clamp(-1.0, 1.0);
        let gamma_magnitude = acos_poly(cos_gamma);
        let gamma = if normal_on_ortho < 0.0 {
            -gamma_magnitude
        } else {
            gamma_magnitude
        };
        let limit_cos = (-normal_on_ortho / safe_length).clamp(-1.0, 1.0);
        let span = 1.0 - limit_cos;
        let slice = HalfSlice {
            normal_on_view,
            normal_on_ortho,
            gamma,
            limit_cos,
            sector_scale: if span > 1e-6 {
                BITMASK_SECTORS as f32 / span
            } else {
                f32::INFINITY
            },
            open: 0.25 * (2.0 * normal_on_view + (2.0 * gamma + PI) * normal_on_ortho),
        };
        (weighted, slice)
    }

    /// The sector boundary nearest to cosine `cos_theta` (0 at the view vector, 32 at the
    /// tangent plane and below): rounding to the nearest boundary rather than outwards, so that
    /// an interval narrower than half a sector (a flat surface's own samples, within rounding of
    /// the tangent plane) sets nothing and quantisation errs both ways.
    #[inline(always)]
    fn sector(&self, cos_theta: f32) -> u32 {
        ((1.0 - cos_theta) * self.sector_scale + 0.5).clamp(0.0, BITMASK_SECTORS as f32 + 0.5) as u32
    }

    /// `a(theta)` of [`half_slice`] without its constant: `(-|n_p| cos(2 theta - gamma) + 2
    /// theta |n_p| sin(gamma)) / 4`, from `cos(theta)`, `sin(theta)` and `theta`.
    #[inline(always)]
    fn antiderivative(&self, cos_theta: f32, sin_theta: f32, theta: f32) -> f32 {
        let weighted_cos_2theta_minus_gamma = (2.0 * cos_theta * cos_theta - 1.0) * self.normal_on_view
            + (2.0 * cos_theta * sin_theta) * self.normal_on_ortho;
        0.25 * (2.0 * theta * self.normal_on_ortho - weighted_cos_2theta_minus_gamma)
    }

    /// `a` at sector boundary `i`; the last boundary is the tangent plane itself, so that the
    /// whole side integrates to [`HalfSlice::open`] exactly. Without branches, for lanes.
    #[inline(always)]
    fn antiderivative_at(&self, i: u32) -> f32 {
        let tangent_plane = i >= BITMASK_SECTORS;
        let boundary_cos = (1.0 - i as f32 / self.sector_scale).clamp(-1.0, 1.0);
        let boundary_theta = acos_poly(boundary_cos);
        let cos_theta = if tangent_plane { self.limit_cos } else { boundary_cos };
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let theta = if tangent_plane {
            self.gamma + std::f32::consts::FRAC_PI_2
        } else {
            boundary_theta
        };
        self.antiderivative(cos_theta, sin_theta, theta)
    }

    /// The cosine-weighted measure of the sectors set in `mask`, one closed-form term per run
    /// of set bits.
    #[cfg(test)]
    fn occluded(&self, mask: u32) -> f32 {
        let mut lanes = [HalfSlice::default(); LANES];
        lanes[0] = *self;
        occluded_lanes(&lanes, [mask, 0, 0, 0, 0, 0, 0, 0])[0]
    }
}

/// The lowest run of set bits of `mask`, as sector boundaries `(from, to)`; `(0, 0)` for none.
#[inline(always)]
fn lowest_run(mask: u32) -> (u32, u32) {
    if mask == 0 {
        return (0, 0);
    }
    let from = mask.trailing_zeros();
    (from, from + (mask >> from).trailing_ones())
}

/// `HalfSlice::occluded` (tests) of `N` slices and masks at once, run by run: straight-line code
/// per lane, which the compiler vectorises (each lane adds its runs in the scalar order).
#[inline(always)]
fn occluded_lanes<const N: usize>(slices: &[HalfSlice; N], mut masks: [u32; N]) -> [f32; N] {
    let mut total = [0f32; N];
    while masks.iter().any(|&mask| mask != 0) {
        let (mut from, mut to) = ([0u32; N], [0u32; N]);
        for l in 0..N {
            (from[l], to[l]) = lowest_run(masks[l]);
        }
        for l in 0..N {
            let term = slices[l].antiderivative_at(to[l]) - slices[l].antiderivative_at(from[l]);
            if masks[l] != 0 {
                total[l] += term;
            }
            masks[l] &= !sectors_below(to[l]);
        }
    }
    for l in 0..N {
        total[l] = total[l].clamp(0.0, slices[l].open.max(0.0));
    }
    total
}

mod bitmask;
mod split;
mod wide;

/// Whether the note's estimator runs in its common configuration (world space, direction term),
/// which the AVX-512 paths take when the G-buffer stores positions.
fn wide_seed_applies(params: &AoParams, gbuffer: &GBuffer) -> bool {
    params.estimator == Estimator::Seed
        && params.space == ComputeSpace::World
        && params.term == OcclusionTerm::Direction
        && params.directions as usize <= 2 * LANES
        // The rise lists pack a pixel index with a lane number into 32 bits.
        && gbuffer.len() <= wide::MAX_PIXELS
}

/// Whether the row-vectorised path of the truth-matched estimators ([`Frame::split_horizon_rows`])
/// takes these parameters at this SIMD level (AVX2 or AVX-512).
fn split_horizon_applies(params: &AoParams, simd: SimdLevel) -> bool {
    params.estimator.is_visibility() && simd >= SimdLevel::Avx2 && params.directions as usize <= split::MAX_DIRECTIONS
}

/// Whether the row-vectorised path ([`Frame::split_seed_rows`]) takes these parameters and image.
fn split_seed_applies(params: &AoParams, gbuffer: &GBuffer) -> bool {
    wide_seed_applies(params, gbuffer)
        && params.directions as usize <= split::MAX_DIRECTIONS
        && gbuffer.len() <= split::MAX_PIXELS
}

/// The interior-pixel path with directions in SIMD lanes: for sample j of [`LANES`] directions at
/// once, gather the keys, form the coefficients, compare with the lanes' horizons and take the
/// maximum; lanes that rose are evaluated one by one by [`Frame::visible_sample`]. The arithmetic
/// per lane and the order of every sum match the scalar path, so both give identical results.
mod simd {
    use super::*;

    /// `v` broadcast to all lanes, one vector per component.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn splat3(v: Vec3) -> [std::arch::x86_64::__m256; 3] {
        use std::arch::x86_64::_mm256_set1_ps;
        [_mm256_set1_ps(v.x), _mm256_set1_ps(v.y), _mm256_set1_ps(v.z)]
    }

    /// Lane-wise `(a.x b.x + a.y b.y) + a.z b.z`: glam's scalar `Vec3::dot`, in its order.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(super) fn dot3(
        a: [std::arch::x86_64::__m256; 3],
        b: [std::arch::x86_64::__m256; 3],
    ) -> std::arch::x86_64::__m256 {
        use std::arch::x86_64::{_mm256_add_ps, _mm256_mul_ps};
        _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(a[0], b[0]), _mm256_mul_ps(a[1], b[1])),
            _mm256_mul_ps(a[2], b[2]),
        )
    }

    /// Eq. 3's test, `|v| > 0 and N . v > min_cos |v|` (`v = O - P`), for eight lanes, with a
    /// quick test that rules lanes out first where `min_cos >= 0`: `N . v > 0` and
    /// `(N . v)^2 >= min_cos^2 (1 - 1e-5) |v|^2`. Whatever fails it fails the exact test too: the
    /// margin, 1e-5, is some 40 times the rounding of either side (a few parts in 10^7), and
    /// where a square could be subnormal (`N . v` below [`Eq3Test::TINY_DOT`]) the lane goes on
    /// to the exact test. So the results do not change by a bit.
    #[cfg(target_arch = "x86_64")]
    pub(super) struct Eq3Test {
        min_cos: std::arch::x86_64::__m256,
        min_cos_sq_low: std::arch::x86_64::__m256,
        prefilter: bool,
    }

    #[cfg(target_arch = "x86_64")]
    impl Eq3Test {
        /// Below this, `(N . v)^2` may be subnormal (`1e-18^2 = 1e-36 > f32::MIN_POSITIVE`).
        const TINY_DOT: f32 = 1e-18;

        #[target_feature(enable = "avx2")]
        pub(super) fn new(min_cos_angle: f32) -> Eq3Test {
            use std::arch::x86_64::_mm256_set1_ps;
            Eq3Test {
                min_cos: _mm256_set1_ps(min_cos_angle),
                min_cos_sq_low: _mm256_set1_ps(min_cos_angle * min_cos_angle * (1.0 - 1e-5)),
                prefilter: min_cos_angle >= 0.0,
            }
        }
    }

    /// Eq. 3 and 4 in the lanes of `rose` (occluders at `occluder`, shaded points at
    /// `position`), with [`Frame::visible_sample`]'s arithmetic in its order: `v = O - P;
    /// d2 = (vx vx + vy vy) + vz vz; dot = (nx vx + ny vy) + nz vz`, counted where `|v| > 0` and
    /// `dot > min_cos |v|`; each counted lane's `dot / (|v| (B d2 + 1))` is added to its `sum`
    /// and counted in `hits` (lanes that did not rise may hold anything).
    /// Lanes that [`Eq3Test`]'s quick test rules out are skipped, with the same results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn eq3_lanes(
        occluder: [std::arch::x86_64::__m256; 3],
        position: [std::arch::x86_64::__m256; 3],
        normal: [std::arch::x86_64::__m256; 3],
        falloff_b: std::arch::x86_64::__m256,
        test: &Eq3Test,
        rose: std::arch::x86_64::__m256,
        sum: &mut std::arch::x86_64::__m256,
        hits: &mut std::arch::x86_64::__m256i,
    ) {
        use std::arch::x86_64::*;
        let v = [
            _mm256_sub_ps(occluder[0], position[0]),
            _mm256_sub_ps(occluder[1], position[1]),
            _mm256_sub_ps(occluder[2], position[2]),
        ];
        let d2 = dot3(v, v);
        let dot = dot3(normal, v);
        // Most samples that rise fail Eq. 3's test (87% on the default scene), and in 70% of the
        // vectors every lane does: those need no square root (a slow one on some CPUs).
        if test.prefilter {
            let maybe = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GT_OQ>(dot, _mm256_setzero_ps()),
                _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_mul_ps(dot, dot), _mm256_mul_ps(test.min_cos_sq_low, d2)),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(dot, _mm256_set1_ps(Eq3Test::TINY_DOT)),
                ),
            );
            if _mm256_movemask_ps(_mm256_and_ps(rose, maybe)) == 0 {
                return;
            }
        }
        let length = _mm256_sqrt_ps(d2);
        let counted = _mm256_and_ps(
            rose,
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GT_OQ>(length, _mm256_setzero_ps()),
                _mm256_cmp_ps::<_CMP_GT_OQ>(dot, _mm256_mul_ps(test.min_cos, length)),
            ),
        );
        if _mm256_movemask_ps(counted) != 0 {
            let one = _mm256_set1_ps(1.0);
            let denominator = _mm256_mul_ps(length, _mm256_add_ps(_mm256_mul_ps(falloff_b, d2), one));
            let contribution = _mm256_div_ps(dot, _mm256_blendv_ps(one, denominator, counted));
            *sum = _mm256_add_ps(*sum, _mm256_and_ps(contribution, counted));
            *hits = _mm256_sub_epi32(*hits, _mm256_castps_si256(counted));
        }
    }

    /// # Safety
    /// `available()` must be true and every `shaded.index + delta` of `table` must be a valid
    /// pixel index.
    #[cfg(target_arch = "x86_64")]
    pub unsafe fn interior_pixel<P: PositionSource>(
        frame: &Frame<'_>,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        stats: &mut AoStats,
    ) -> f32 {
        // SAFETY: the caller checked AVX2 and the bounds.
        unsafe { interior_pixel_avx2(frame, positions, shaded, table, stats) }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn interior_pixel_avx2<P: PositionSource>(
        frame: &Frame<'_>,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        stats: &mut AoStats,
    ) -> f32 {
        use std::arch::x86_64::*;
        let planned = table.planned as usize;
        let directions = table.ranges.len();
        let keys = frame.keys.as_ptr();
        let key_p = _mm256_set1_ps(shaded.key);
        let base = _mm256_set1_epi32(shaded.index as i32);
        let params = frame.params;
        // The common configuration evaluates Eq. 3 in lanes too; the others go lane by lane.
        let lane_eq3 = match positions.stored() {
            Some(stored) if params.space == ComputeSpace::World && params.term == OcclusionTerm::Direction => {
                Some(stored.as_ptr() as *const f32)
            }
            _ => None,
        };
        let [px, py, pz] = splat3(shaded.position);
        let normal = splat3(shaded.normal);
        let eq3_test = Eq3Test::new(params.min_cos_angle);
        // The samples lie at most the table's reach below the pixel's row: unless that is the
        // last row, none is the image's last pixel, whose point has no float after it.
        let points_fit =
            (shaded.index / frame.gbuffer.width as usize) as i32 + table.reach < frame.gbuffer.height as i32 - 1;
        let falloff_b = _mm256_set1_ps(shaded.falloff_b);
        let three = _mm256_set1_epi32(3);
        let mut total = 0.0f32;
        for chunk in 0..directions.div_ceil(LANES) {
            let mut rays = [RayState::default(); LANES];
            let mut horizon = _mm256_setzero_ps();
            let mut sum = _mm256_setzero_ps();
            let mut hits = _mm256_setzero_si256();
            let first = chunk * planned * LANES;
            for j in 0..planned {
                let slot = first + j * LANES;
                // SAFETY: `slot + LANES <= len` by construction of the lane layout.
                let (delta, inv) = unsafe {
                    (
                        _mm256_loadu_si256(table.lane_delta.as_ptr().add(slot) as *const __m256i),
                        _mm256_loadu_ps(table.lane_inv_distance.as_ptr().add(slot)),
                    )
                };
                let index = _mm256_add_epi32(base, delta);
                // SAFETY: every index is a valid pixel (interior pixel, see the caller).
                let key = unsafe { bitmask::load_lanes(keys, index) };
                let coefficient = _mm256_mul_ps(_mm256_sub_ps(key, key_p), inv);
                let rose_mask = _mm256_cmp_ps::<_CMP_GT_OQ>(coefficient, horizon);
                let rose = _mm256_movemask_ps(rose_mask);
                horizon = _mm256_max_ps(horizon, coefficient);
                if rose == 0 {
                    continue;
                }
                stats.visible_samples += rose.count_ones() as u64;
                if let Some(stored) = lane_eq3 {
                    // The scalar path's arithmetic, lane-wise and in the same order:
                    // v = O - P; d2 = (vx vx + vy vy) + vz vz; dot = (nx vx + ny vy) + nz vz.
                    let i3 = _mm256_mullo_epi32(index, three);
                    // Scalar loads, not the gather instruction (microcoded on AMD's CPUs, as in
                    // the row path); the lanes that did not rise load their samples too.
                    // SAFETY: every sample of an interior pixel is a pixel of the image, and
                    // unless it can be the last one a float follows its point.
                    let occluder = unsafe {
                        if points_fit {
                            bitmask::load_points(stored, i3)
                        } else {
                            [
                                bitmask::load_lanes(stored, i3),
                                bitmask::load_lanes(stored.add(1), i3),
                                bitmask::load_lanes(stored.add(2), i3),
                            ]
                        }
                    };
                    eq3_lanes(
                        occluder,
                        [px, py, pz],
                        normal,
                        falloff_b,
                        &eq3_test,
                        rose_mask,
                        &mut sum,
                        &mut hits,
                    );
                } else {
                    let mut lanes = [0i32; LANES];
                    // SAFETY: `lanes` holds exactly one __m256i.
                    unsafe { _mm256_storeu_si256(lanes.as_mut_ptr() as *mut __m256i, index) };
                    let mut bits = rose;
                    while bits != 0 {
                        let lane = bits.trailing_zeros() as usize;
                        bits &= bits - 1;
                        // `visible_sample` counts the sample itself.
                        stats.visible_samples -= 1;
                        frame.visible_sample(positions, shaded, lanes[lane] as usize, &mut rays[lane], stats);
                    }
                }
            }
            if lane_eq3.is_some() {
                let (mut sums, mut counts) = ([0f32; LANES], [0i32; LANES]);
                // SAFETY: both arrays hold exactly one 256-bit vector.
                unsafe {
                    _mm256_storeu_ps(sums.as_mut_ptr(), sum);
                    _mm256_storeu_si256(counts.as_mut_ptr() as *mut __m256i, hits);
                }
                for (ray, (&s, &c)) in rays.iter_mut().zip(sums.iter().zip(&counts)) {
                    ray.sum = s;
                    ray.hits = c as u32;
                }
            }
            let lanes_used = (directions - chunk * LANES).min(LANES);
            for ray in &rays[..lanes_used] {
                total += frame.ray_value(ray, table);
            }
        }
        total
    }

    /// The horizons of every direction of `march.table` for an interior pixel, 8 directions per
    /// vector: [`Frame::scalar_horizon`]'s arithmetic lane-wise, in the same order (the maximum
    /// does not depend on the order of the samples).
    ///
    /// # Safety
    /// `available()` must be true and every `shaded.index + delta` of the table must be a valid
    /// pixel index of the G-buffer.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub unsafe fn horizons(frame: &Frame<'_>, march: &HorizonMarch<'_>, out: &mut [f32]) {
        if frame.camera.is_perspective() {
            unsafe { horizons_for::<true>(frame, march, out) }
        } else {
            unsafe { horizons_for::<false>(frame, march, out) }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn horizons_for<const PERSPECTIVE: bool>(frame: &Frame<'_>, march: &HorizonMarch<'_>, out: &mut [f32]) {
        use std::arch::x86_64::*;
        let (shaded, table) = (march.shaded, march.table);
        let planned = table.planned as usize;
        let depths = frame.gbuffer.depth.as_ptr();
        let base = _mm256_set1_epi32(shaded.index as i32);
        let (plane_x, plane_y) = (_mm256_set1_ps(march.plane.x), _mm256_set1_ps(march.plane.y));
        let (step_x, step_y) = (_mm256_set1_ps(frame.plane_step.x), _mm256_set1_ps(frame.plane_step.y));
        let thick = if march.thickness_sq > 0.0 { -1 } else { 0 };
        let lanes = split::MarchLanes8 {
            position: splat3(shaded.position),
            normal: splat3(shaded.normal),
            view: splat3(march.view),
            radius_sq: _mm256_set1_ps(march.radius_sq),
            thickness_sq: _mm256_set1_ps(march.thickness_sq),
            line_scale: _mm256_set1_ps(march.line_scale),
            reach_sq: _mm256_set1_ps(march.reach_sq()),
            thick: _mm256_castsi256_ps(_mm256_set1_epi32(thick)),
        };
        let zero = _mm256_setzero_ps();
        let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
        let sign_mask = _mm256_set1_ps(-0.0);
        for (chunk, out_lanes) in out.chunks_mut(LANES).enumerate() {
            let mut horizon = _mm256_set1_ps(-1.0);
            let first = chunk * planned * LANES;
            for j in 0..planned {
                let slot = first + j * LANES;
                // SAFETY: `slot + LANES <= len` by construction of the lane layout.
                let (delta, dx, dy) = unsafe {
                    (
                        _mm256_loadu_si256(table.lane_delta.as_ptr().add(slot) as *const __m256i),
                        _mm256_loadu_ps(table.lane_dx.as_ptr().add(slot)),
                        _mm256_loadu_ps(table.lane_dy.as_ptr().add(slot)),
                    )
                };
                // Padding lanes and samples that round to the centre pixel have offset 0.
                let live = _mm256_xor_ps(
                    _mm256_castsi256_ps(_mm256_cmpeq_epi32(delta, _mm256_setzero_si256())),
                    _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
                );
                let index = _mm256_add_epi32(base, delta);
                // SAFETY: every index is a valid pixel (interior pixel, see the caller).
                let depth = unsafe { bitmask::load_lanes(depths, index) };
                let coords_x = _mm256_add_ps(plane_x, _mm256_mul_ps(dx, step_x));
                let coords_y = _mm256_add_ps(plane_y, _mm256_mul_ps(dy, step_y));
                // The row path's per-sample arithmetic (background samples pass none of its tests).
                let (valid, key) = split::sample_key_avx2::<PERSPECTIVE>(&lanes, live, depth, coords_x, coords_y);
                horizon = _mm256_blendv_ps(horizon, _mm256_max_ps(horizon, key), valid);
            }
            // `HorizonMarch::cosine`, lane-wise.
            let magnitude = _mm256_sqrt_ps(_mm256_and_ps(horizon, abs_mask));
            let horizon = _mm256_blendv_ps(
                magnitude,
                _mm256_xor_ps(magnitude, sign_mask),
                _mm256_cmp_ps::<_CMP_LT_OQ>(horizon, zero),
            );
            let mut values = [0f32; LANES];
            // SAFETY: `values` holds exactly one 256-bit vector.
            unsafe { _mm256_storeu_ps(values.as_mut_ptr(), horizon) };
            out_lanes.copy_from_slice(&values[..out_lanes.len()]);
        }
    }

    /// [`super::slice_visibility`] compiled for AVX2 (8 directions per vector); same bits.
    ///
    /// # Safety
    /// `available()` must be true.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub unsafe fn slice_visibility(dirs: &[Vec2], horizons: &[f32], view: Vec3, normal: Vec3) -> f32 {
        super::slice_visibility(dirs, horizons, view, normal)
    }

    /// [`Frame::bitmask_visibility`] compiled for AVX2, with the lane march; same bits.
    ///
    /// # Safety
    /// `available()` must be true and the table must plan at most [`bitmask::MAX_PLANNED`]
    /// samples.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub unsafe fn bitmask_visibility(
        frame: &Frame<'_>,
        march: &HorizonMarch<'_>,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> f32 {
        // SAFETY: forwarded from the caller.
        unsafe { frame.bitmask_lanes::<true>(march, x, y, stats) }
    }

    /// Never called: `available()` is false off x86-64.
    #[cfg(not(target_arch = "x86_64"))]
    pub unsafe fn bitmask_visibility(
        frame: &Frame<'_>,
        march: &HorizonMarch<'_>,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> f32 {
        let _ = (frame, march, x, y, stats);
        unreachable!("the SIMD path is only selected on x86-64")
    }

    /// Never called: `available()` is false off x86-64.
    #[cfg(not(target_arch = "x86_64"))]
    pub unsafe fn slice_visibility(dirs: &[Vec2], horizons: &[f32], view: Vec3, normal: Vec3) -> f32 {
        let _ = (dirs, horizons, view, normal);
        unreachable!("the SIMD path is only selected on x86-64")
    }

    /// Never called: `available()` is false off x86-64.
    #[cfg(not(target_arch = "x86_64"))]
    pub unsafe fn horizons(frame: &Frame<'_>, march: &HorizonMarch<'_>, out: &mut [f32]) {
        let _ = (frame, march, out);
        unreachable!("the SIMD path is only selected on x86-64")
    }

    /// Never called: `available()` is false off x86-64.
    #[cfg(not(target_arch = "x86_64"))]
    pub unsafe fn interior_pixel<P: PositionSource>(
        frame: &Frame<'_>,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        stats: &mut AoStats,
    ) -> f32 {
        let _ = (frame, positions, shaded, table, stats);
        unreachable!("the SIMD path is only selected on x86-64")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_2, PI};

    /// Eq. 3's quick test must never rule out a sample that the exact test counts: samples at the
    /// threshold (`N . v = min_cos |v|` within a few ulps), from 1e-25 to 1e18 in size, for
    /// `min_cos` from 0 to 0.99 and negative (no quick test), through the AVX2 lanes against the
    /// scalar path's arithmetic; sums and counts bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn eq3_quick_test_never_rules_out_a_counted_sample() {
        use std::arch::x86_64::*;
        assert!(is_x86_feature_detected!("avx2"), "the SIMD paths under test need AVX2");
        #[target_feature(enable = "avx2")]
        fn lanes(occluders: &[[f32; 8]; 3], falloff_b: f32, min_cos: f32) -> ([f32; 8], [i32; 8]) {
            let load = |v: &[f32; 8]| unsafe { _mm256_loadu_ps(v.as_ptr()) };
            let (mut sum, mut hits) = (_mm256_setzero_ps(), _mm256_setzero_si256());
            simd::eq3_lanes(
                occluders.each_ref().map(load),
                [_mm256_setzero_ps(); 3],
                [_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_set1_ps(1.0)],
                _mm256_set1_ps(falloff_b),
                &simd::Eq3Test::new(min_cos),
                _mm256_castsi256_ps(_mm256_set1_epi32(-1)),
                &mut sum,
                &mut hits,
            );
            let (mut sums, mut counts) = ([0f32; 8], [0i32; 8]);
            unsafe {
                _mm256_storeu_ps(sums.as_mut_ptr(), sum);
                _mm256_storeu_si256(counts.as_mut_ptr() as *mut __m256i, hits);
            }
            (sums, counts)
        }
        fn threshold_grid(
            exponents: std::ops::RangeInclusive<i32>,
            mantissas: std::ops::Range<i32>,
            nudges: [i64; 4],
        ) -> impl Iterator<Item = (i32, i32, i64)> {
            exponents.flat_map(move |e| mantissas.clone().flat_map(move |m| nudges.map(|n| (e, m, n))))
        }
        let (mut counted, mut cases) = (0, 0);
        for min_cos in [0.0f32, 1e-4, 0.2, 0.5, 0.75, 0.99, -0.3] {
            for (exponent, mantissa, nudge) in threshold_grid(-25..=18, 0..24, [-16i64, -8, 0, 8]) {
                let across = (1.0 + mantissa as f32 / 24.0) * 10f32.powi(exponent);
                // `N = +z` and `v = (across, 0, up)`: `N . v = up` exactly, near the threshold
                // `up = min_cos across / sqrt(1 - min_cos^2)`, nudged by -16..=11 ulps.
                let threshold = min_cos * across / (1.0 - min_cos * min_cos).sqrt();
                let ups: [f32; 8] = std::array::from_fn(|i| {
                    let bits = threshold.to_bits() as i64 + nudge + i as i64;
                    f32::from_bits(bits.max(0) as u32)
                });
                let occluders = [[across; 8], [0.0; 8], ups];
                let falloff_b = 0.9 / (across * across).max(1e-30);
                let (sums, counts) = unsafe { lanes(&occluders, falloff_b, min_cos) };
                for (lane, &up) in ups.iter().enumerate() {
                    let v = Vec3::new(across, 0.0, up);
                    let (dot, distance_sq) = (Vec3::Z.dot(v), v.length_squared());
                    let length = distance_sq.sqrt();
                    let exact = length > 0.0 && dot > min_cos * length;
                    let contribution = if exact {
                        dot / (length * (falloff_b * distance_sq + 1.0))
                    } else {
                        0.0
                    };
                    let context = format!("min_cos {min_cos}, |v| ~ {across:e}, N.v = {up:e}");
                    assert_eq!(counts[lane], exact as i32, "{context}");
                    assert_eq!(sums[lane].to_bits(), contribution.to_bits(), "{context}");
                    counted += exact as usize;
                    cases += 1;
                }
            }
        }
        // The threshold splits the cases: both outcomes are exercised.
        assert!(
            counted > cases / 4 && counted < cases * 3 / 4,
            "{counted} of {cases} counted"
        );
    }

    #[test]
    fn acos_poly_matches_the_library_acos() {
        let mut worst = 0.0f32;
        for i in 0..=20_000 {
            let x = -1.0 + i as f32 / 10_000.0;
            worst = worst.max((acos_poly(x) - x.acos()).abs());
        }
        assert!(worst < 5e-7, "largest error {worst}");
        assert_eq!(acos_poly(1.0), 0.0);
    }

    /// The slice integral as first written, with library trigonometry.
    fn half_slice_by_trig(dir: Vec2, horizon_cos: f32, view: Vec3, normal: Vec3) -> (f32, f32) {
        let dir = Vec3::new(dir.x, -dir.y, 0.0);
        let ortho = (dir - view * dir.dot(view)).normalize_or_zero();
        let axis = ortho.cross(view);
        let projected = normal - axis * normal.dot(axis);
        let length = projected.length();
        if length <= 1e-6 {
            return (0.0, 0.0);
        }
        let cos_gamma = (projected.dot(view) / length).clamp(-1.0, 1.0);
        let gamma = cos_gamma.acos() * if ortho.dot(projected) < 0.0 { -1.0 } else { 1.0 };
        let arc = |h: f32| 0.25 * (-(2.0 * h - gamma).cos() + cos_gamma + 2.0 * h * gamma.sin());
        let theta = horizon_cos.clamp(-1.0, 1.0).acos();
        let h = gamma + (theta - gamma).min(FRAC_PI_2);
        (length * arc(h), length * arc(gamma + FRAC_PI_2))
    }

    #[test]
    fn half_slice_matches_the_trigonometric_form() {
        let mut worst = 0.0f32;
        for v in 0..6 {
            let view = Vec3::new(0.3 * (v as f32 - 2.5), 0.2 * (v as f32 - 3.0), 1.0).normalize();
            for n in 0..12 {
                let (a, b) = (n as f32 * 0.52, (n % 5) as f32 * 0.31 - 0.6);
                let normal = (view + Vec3::new(a.cos() * b, a.sin(), b)).normalize();
                for d in 0..8 {
                    let angle = d as f32 * PI / 4.0 + 0.1;
                    let dir = Vec2::new(angle.cos(), angle.sin());
                    for h in 0..21 {
                        let horizon_cos = -1.0 + h as f32 * 0.1;
                        let fast = half_slice(dir.x, dir.y, horizon_cos, view, normal);
                        let slow = half_slice_by_trig(dir, horizon_cos, view, normal);
                        worst = worst.max((fast.0 - slow.0).abs()).max((fast.1 - slow.1).abs());
                    }
                }
            }
        }
        // Both are f32: near |cos| = 1, where acos is ill-conditioned, each is off by a few 1e-6.
        assert!(worst < 1e-5, "largest difference {worst}");
    }

    /// Pass 0 of the bitmask's row marches skips a direction where no sample passes
    /// [`RiseFloor`]'s bound, so the bound must pass every sample that the exact test passes
    /// (else a mask would lose a sample; the bit-for-bit tests see that only where a scene puts
    /// one near the edge). Here samples are put at the edge on purpose: for random cameras
    /// (both projections, narrow to wide fields, small to 8K images), shaded points (on their
    /// pixel's ray, or off it as a stored position or a projected vertex may be), normals and
    /// offsets, the sample depths around the one where the exact test flips, float by float.
    #[test]
    fn rise_floor_passes_every_sample_the_exact_test_passes() {
        use crate::Projection;
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let (mut edges, mut tight) = (0, 0);
        for case in 0..4000 {
            let perspective = case % 4 != 3;
            let height = [48, 360, 1080, 4320][case % 4];
            let width = height * 16 / 9;
            let projection = if perspective {
                Projection::Perspective {
                    fov_y_deg: 5.0 + 115.0 * uniform(),
                }
            } else {
                Projection::Orthographic {
                    half_height: 0.01 + 50.0 * uniform(),
                }
            };
            let camera = Camera {
                eye: Vec3::ZERO,
                target: Vec3::NEG_Z,
                up: Vec3::Y,
                projection,
                near: 0.01,
                far: 1e6,
                width,
                height,
            };
            let (x, y) = ((uniform() * width as f32) as u32, (uniform() * height as f32) as u32);
            let depth_o = 0.05 + 500.0 * uniform() * uniform();
            let mut position = camera.unproject(x, y, depth_o);
            if case % 3 == 0 {
                // Off the pixel's ray, by up to a pixel.
                let pixel = 1.0 / camera.pixels_per_unit(depth_o);
                position += Vec3::new(uniform() - 0.5, uniform() - 0.5, 0.0) * pixel;
            }
            let normal = Vec3::new(uniform() - 0.5, uniform() - 0.5, 0.05 + uniform()).normalize();
            let (step, half) = (camera.view_plane_pixel_step(), camera.view_plane_coords_scale());
            let plane = camera.pixel_center_ndc(x, y) * half;
            let extent = if perspective {
                half.extend(1.0).length()
            } else {
                half.length()
            };
            let tangent = TangentPlane::new(position, normal, plane, step, perspective);
            let floor = RiseFloor::new(position, plane, extent, perspective);
            let min_step = step.x.abs().min(step.y.abs());
            let angle = uniform() * 2.0 * PI;
            let distance = 1.0 + 40.0 * uniform();
            let (dx, dy) = ((angle.cos() * distance).round(), (angle.sin() * distance).round());
            if (dx, dy) == (0.0, 0.0) {
                continue;
            }
            let coords = Vec2::new(plane.x + dx * step.x, plane.y + dy * step.y);
            let (sx, sy) = (x as f32 + dx, y as f32 + dy);
            if sx < 0.0 || sy < 0.0 || sx >= width as f32 || sy >= height as f32 {
                continue;
            }
            let front_at = |depth: f32| {
                if perspective {
                    Vec3::new(coords.x * depth, coords.y * depth, -depth)
                } else {
                    Vec3::new(coords.x, coords.y, -depth)
                }
            };
            let exact = |depth: f32| {
                let offset = front_at(depth) - position;
                let rise = tangent.rise(dx, dy, depth, perspective);
                rise > 0.0 && rise * rise > TANGENT_EPSILON_SQ * offset.length_squared()
            };
            // As the row marches compute it (the group's slack is at least this lane's).
            let passes = |depth: f32| {
                let rise = tangent.rise(dx, dy, depth, perspective);
                let lateral = min_step * (dx * dx + dy * dy).sqrt() - floor.slack;
                let bound = if perspective {
                    (depth * floor.scale) * lateral.max(0.0)
                } else {
                    floor.scale * (lateral - RISE_FLOOR_ROUNDING * depth.abs()).max(0.0)
                };
                rise > bound
            };
            // The exact test flips where the elevation angle is ε: bisect for that depth (the
            // test is monotonic in depth near it for a plane facing the eye), then walk floats.
            let (mut near, mut far) = (depth_o * 0.2, depth_o * 5.0);
            if exact(near) == exact(far) {
                continue;
            }
            let near_passes = exact(near);
            for _ in 0..60 {
                let middle = 0.5 * (near + far);
                if exact(middle) == near_passes {
                    near = middle;
                } else {
                    far = middle;
                }
            }
            edges += 1;
            let mut depth = near;
            for _ in 0..64 {
                depth = f32::from_bits(depth.to_bits() - 1);
            }
            for _ in 0..128 {
                if exact(depth) {
                    assert!(
                        passes(depth),
                        "case {case}: {projection:?} {width}x{height} pixel ({x}, {y}) offset ({dx}, {dy}) depth {depth} (shaded at {depth_o}): {floor:?}"
                    );
                    // How close the bound comes: within 5% of the exact test's edge.
                    let rise = tangent.rise(dx, dy, depth, perspective);
                    let lateral = min_step * (dx * dx + dy * dy).sqrt() - floor.slack;
                    let bound = if perspective {
                        depth * floor.scale * lateral.max(0.0)
                    } else {
                        floor.scale * lateral.max(0.0)
                    };
                    tight += (bound > 0.95 * rise) as u32;
                }
                depth = f32::from_bits(depth.to_bits() + 1);
            }
        }
        assert!(edges > 1000, "only {edges} cases reached the edge");
        // The bound is not vacuous: in many cases it sits at the exact test's edge.
        assert!(tight > 1000, "only {tight} samples near the bound");
    }

    /// The bitmask's closed form against quadrature of the slice measure
    /// `|n_p| cos(theta - gamma) sin(theta)` over each run's angles, and its bookkeeping: a full
    /// mask is the open side, disjoint masks add, an empty mask is 0, and a mask equal to the
    /// horizon's occluded arc gives the horizon integral's answer.
    #[test]
    fn bitmask_sectors_integrate_the_slice_measure() {
        let quadrature = |slice: &HalfSlice, projected: f32, from: f32, to: f32| {
            let steps = 4000;
            let (a, b) = (from as f64, to as f64);
            let gamma = slice.gamma as f64;
            (0..steps)
                .map(|k| {
                    let theta = a + (b - a) * (k as f64 + 0.5) / steps as f64;
                    (theta - gamma).cos() * theta.sin() * (b - a) / steps as f64
                })
                .sum::<f64>() as f32
                * projected
        };
        let mut checked = 0;
        for v in 0..4 {
            let view = Vec3::new(0.3 * (v as f32 - 1.5), 0.2 * (v as f32 - 2.0), 1.0).normalize();
            for n in 0..10 {
                let (a, b) = (n as f32 * 0.61, (n % 4) as f32 * 0.35 - 0.5);
                let normal = (view + Vec3::new(a.cos() * b, a.sin(), b)).normalize();
                for d in 0..8 {
                    let angle = d as f32 * PI / 4.0 + 0.2;
                    let Some(slice) = HalfSlice::new(angle.cos(), angle.sin(), view, normal) else {
                        continue;
                    };
                    if !slice.sector_scale.is_finite() {
                        continue;
                    }
                    let projected = (slice.normal_on_view.powi(2) + slice.normal_on_ortho.powi(2)).sqrt();
                    let theta_at = |i: u32| (1.0 - i as f32 / slice.sector_scale).clamp(-1.0, 1.0).acos();
                    assert!((slice.occluded(u32::MAX) - slice.open).abs() < 1e-6);
                    assert_eq!(slice.occluded(0), 0.0);
                    let whole = quadrature(&slice, projected, 0.0, slice.gamma + FRAC_PI_2);
                    assert!((whole - slice.open).abs() < 1e-4, "{whole} vs {}", slice.open);
                    for (from, to) in [(0u32, 5u32), (3, 17), (10, 32), (31, 32), (0, 1)] {
                        let mask = sectors_below(to) & !sectors_below(from);
                        let end = if to == 32 {
                            slice.gamma + FRAC_PI_2
                        } else {
                            theta_at(to)
                        };
                        let expect = quadrature(&slice, projected, theta_at(from), end);
                        let got = slice.occluded(mask);
                        assert!((got - expect).abs() < 2e-5, "sectors {from}..{to}: {got} vs {expect}");
                        let other = !mask & 0x0f0f_0f0f;
                        let sum = slice.occluded(mask) + slice.occluded(other);
                        assert!((slice.occluded(mask | other) - sum).abs() < 1e-5);
                        checked += 1;
                    }
                    // Occluding everything from a horizon down equals the horizon integral.
                    for i in [4u32, 12, 20, 28] {
                        let horizon_cos = 1.0 - i as f32 / slice.sector_scale;
                        let (visible, open) = half_slice(angle.cos(), angle.sin(), horizon_cos, view, normal);
                        let from_mask = slice.open - slice.occluded(!sectors_below(i));
                        assert!((open - slice.open).abs() < 1e-6);
                        assert!((visible - from_mask).abs() < 2e-5, "{visible} vs {from_mask}");
                    }
                }
            }
        }
        assert!(checked > 1000, "{checked} runs checked");
    }

    #[test]
    fn sector_rounding_ignores_slivers_and_clamps_to_the_tangent_plane() {
        let view = Vec3::Z;
        let slice = HalfSlice::new(1.0, 0.0, view, Vec3::new(0.3, 0.0, 1.0).normalize()).unwrap();
        let width = 1.0 / slice.sector_scale;
        // A cosine just inside the tangent plane rounds to the last boundary: nothing is set.
        assert_eq!(slice.sector(slice.limit_cos + 0.4 * width), BITMASK_SECTORS);
        assert_eq!(slice.sector(slice.limit_cos - 1.0), BITMASK_SECTORS);
        assert_eq!(slice.sector(1.0), 0);
        assert_eq!(slice.sector(1.0 - 2.6 * width), 3);
        assert_eq!(sectors_below(0), 0);
        assert_eq!(sectors_below(32), u32::MAX);
        assert_eq!(sectors_below(3), 0b111);
    }
}
