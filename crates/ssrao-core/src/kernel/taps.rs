//! Where the samples of a ray lie: the distances of Eq. 2's steps (with the note's growing step
//! `k d^2`), their pixel offsets, and the tap tables that hold them per direction set and
//! quarter-pixel radius, in every layout the paths read (per direction for the specification,
//! direction-interleaved lanes and row taps for the SIMD paths).

use crate::directions::direction_sets;
use crate::params::AoParams;
use glam::{IVec2, Vec2};
use std::sync::OnceLock;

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
pub(crate) fn radius_slot(radius_px: f32) -> usize {
    let scaled = radius_px / RADIUS_QUANTUM;
    let whole = scaled as u32;
    (whole + (scaled - whole as f32 >= 0.5) as u32) as usize
}

/// One sample of a ray: its pixel offset, the matching row-major index offset and the inverse
/// of its 2D distance.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tap {
    pub(crate) dx: i32,
    pub(crate) dy: i32,
    pub(crate) delta: isize,
    pub(crate) inv_distance: f32,
    /// Pixel distance from the direction's previous tap (the first: from the shaded pixel).
    pub(crate) step_px: f32,
}

/// The samples of every direction of one direction set at one pixel radius, in two layouts:
/// per direction (scalar path) and direction-interleaved in lanes of [`LANES`] (SIMD path).
pub(crate) struct TapTable {
    pub(crate) taps: Vec<Tap>,
    /// `taps[ranges[d].0..ranges[d].1]` are direction d's samples, nearest first.
    pub(crate) ranges: Vec<(usize, usize)>,
    /// Planned samples per ray (`S` of Eq. 2), including those that round to the centre pixel.
    pub(crate) planned: f32,
    /// Largest `max(|dx|, |dy|)` of any sample: pixels at least this far from every image edge
    /// can take all samples without bounds checks.
    pub(crate) reach: i32,
    /// Samples with a non-zero offset (what the scalar path counts as taps on interior pixels).
    pub(crate) tap_count: u64,
    /// Lane layout: for direction chunk c and sample j, `lane_delta[(c * planned + j) * LANES + l]`
    /// is the index offset of direction `c * LANES + l` (0 where the sample rounds to the centre
    /// pixel or the lane is padding) and `lane_inv_distance` the inverse distance (0 likewise, so
    /// such lanes produce a coefficient of exactly 0, which never rises above the horizon).
    pub(crate) lane_delta: Vec<i32>,
    pub(crate) lane_inv_distance: Vec<f32>,
    /// The pixel offset of each lane (`dx`, `dy`) as floats, 0 likewise: the horizon integral
    /// reconstructs its samples' positions from these and the sampled depth.
    pub(crate) lane_dx: Vec<f32>,
    pub(crate) lane_dy: Vec<f32>,
    /// [`Tap::step_px`] of each lane (0 likewise): the bitmask's run link.
    pub(crate) lane_step_px: Vec<f32>,
    /// The samples for the row paths (the SIMD module `rows`), direction-major and padded like the
    /// lane layout: `row_taps[d * planned + j]` (offset 0 and inverse distance 0 where the sample
    /// rounds to the centre pixel, which never rises above a horizon).
    pub(crate) row_taps: Vec<RowTap>,
    /// Per direction, how many of its row taps are not padding.
    pub(crate) row_live_taps: Vec<u32>,
}

/// One sample of the row-vectorised path.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct RowTap {
    /// Index offset in the split layout (the SIMD row paths' `SplitLayout`) for a pixel whose column is `residue
    /// (mod 4)`: `split_delta[residue]`.
    pub(crate) split_delta: [i32; 4],
    /// `delta * 256 + direction * 16`: added to a lane's `pixel * 256 + lane` it names the sample
    /// and the ray in the rise list.
    pub(crate) packed: i32,
    pub(crate) inv_distance: f32,
    /// The pixel offset (for the bounds of pixels near the edges).
    pub(crate) dx: i32,
    pub(crate) dy: i32,
    /// [`Tap::step_px`] (0 where the sample rounds to the centre pixel).
    pub(crate) step_px: f32,
    /// The pixel offset as floats (the bitmask's
    /// [`TangentPlane::rise`](crate::kernel::spec::march::TangentPlane::rise)).
    pub(crate) dx_f: f32,
    pub(crate) dy_f: f32,
    /// The pixel distance from the shaded pixel: the bitmask row marches' `RiseFloor`'s `delta`, in pixels; +inf where
    /// the sample rounds to the centre pixel, so that its bound is +inf (or NaN): never passed.
    pub(crate) distance_px: f32,
    /// All lanes (`0xff`), or none where the sample rounds to the centre pixel (padding).
    pub(crate) live: u8,
}

/// Directions per lane group of the tap tables' lane layout (and of the SIMD paths' vectors).
pub(crate) const LANES: usize = 8;

impl TapTable {
    pub(crate) fn new(params: &AoParams, dirs: &[Vec2], radius_px: f32, jitter: f32, width: usize) -> TapTable {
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

/// Index offset in the split layout (the SIMD row paths' `SplitLayout`, sub-rows of `quarter` pixels) of the pixel
/// `(dx, dy)` away from a pixel whose column is `residue (mod 4)`.
pub(crate) fn split_offset(residue: i32, dx: i32, dy: i32, quarter: i32) -> i32 {
    let column = residue + dx;
    dy * 4 * quarter + (column.rem_euclid(4) - residue) * quarter + column.div_euclid(4)
}

/// Pixel offset of the sample at distance `t` along unit direction `dir`: the nearest pixel,
/// rounding halves away from zero so that mirrored directions give mirrored offsets.
#[inline]
pub fn sample_offset(dir: Vec2, t: f32) -> IVec2 {
    (dir * t).round().as_ivec2()
}

/// What the tap tables depend on: the direction sets, the sample distances, the pixel clamp and
/// the row pitch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TableKey {
    pub(crate) layout: crate::params::DirectionLayout,
    pub(crate) directions: u32,
    pub(crate) rotate_per_pixel: bool,
    pub(crate) steps: u32,
    pub(crate) step_px: f32,
    pub(crate) step_growth: f32,
    pub(crate) max_radius_px: f32,
    pub(crate) width: u32,
}

/// The direction sets of a parameter set and its tap tables, kept across frames: a real-time
/// caller renders many frames with the same parameters, and building the tables costs about as
/// much as a tenth of a frame.
pub(crate) struct TableSet {
    pub(crate) key: TableKey,
    pub(crate) direction_sets: Vec<Vec<Vec2>>,
    /// One slot per quarter pixel of radius and direction set, most of them never used: boxed,
    /// so that an empty slot costs 16 bytes (a lifted clamp has a million of them).
    pub(crate) tables: Vec<OnceLock<Box<TapTable>>>,
}

/// Table sets with at most this many slots are cached (the rest, e.g. `eval`'s lifted pixel clamp,
/// are built per frame).
pub(crate) const CACHED_TABLE_SLOTS: usize = 1 << 14;

impl TableSet {
    /// An empty table set for `params` (clamp resolved) on an image `width` pixels wide: every
    /// slot is built on first use.
    pub(crate) fn new(params: &AoParams, width: u32) -> TableSet {
        let direction_sets = direction_sets(params);
        TableSet {
            key: TableKey::of(params, width),
            tables: (0..TableSet::slots(params, direction_sets.len()))
                .map(|_| OnceLock::new())
                .collect(),
            direction_sets,
        }
    }

    /// Slots of the table set of `params` with `sets` direction sets.
    fn slots(params: &AoParams, sets: usize) -> usize {
        ((params.max_radius_px / RADIUS_QUANTUM).ceil() as usize + 1) * sets
    }

    /// Whether a kernel keeps this set for later frames (see [`CACHED_TABLE_SLOTS`]).
    pub(crate) fn is_cached(&self) -> bool {
        self.tables.len() <= CACHED_TABLE_SLOTS
    }
}

impl TableKey {
    /// The key of the tables of `params` on an image `width` pixels wide.
    pub(crate) fn of(params: &AoParams, width: u32) -> TableKey {
        TableKey {
            layout: params.layout,
            directions: params.directions,
            rotate_per_pixel: params.rotate_per_pixel,
            steps: params.steps,
            step_px: params.step_px,
            step_growth: params.step_growth,
            max_radius_px: params.max_radius_px,
            width,
        }
    }
}
