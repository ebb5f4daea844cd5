//! The SIMD twins of the bitmask's sector masks ([`Frame::sector_mask`]): per pixel, eight
//! directions in eight AVX2 lanes ([`sector_masks`]); the row groups' march is in
//! [`bitmask_rows`](super::bitmask_rows). Each lane marches its own occluder runs.
//!
//! The scalar march visits a run's samples a second time once the run has ended, because a
//! sample's occluder depth is known only then. Lanes end their runs at different samples, so
//! here the two visits become passes over the samples:
//! 0. every sample's depth, loaded first (the loads' latencies overlap), and whether any lane's
//!    sample may rise above its tangent plane: where none may, the mask is empty and passes 1
//!    and 2 are skipped (most directions of most pixels, BENCHMARKS.md). The per-pixel march
//!    asks pass 1's exact test; the row marches a bound every sample that test passes also
//!    passes ([`RiseFloor`]: one product per sample more than the rise);
//! 1. forward: the run link and the tangent-plane test; each lane's running occluder depth
//!    (`depth_ratio x` the extent of its run's samples above the tangent plane so far) is kept per
//!    sample, with a bit for the samples that start a run (or break one: an uncovered pixel);
//! 2. backward: carrying each lane's depth from the last sample of its run, the samples above the
//!    tangent plane hide their segments ([`segment_sectors`], lane-wise).
//!
//! Every lane computes what the scalar path computes, with the same operations in the same order,
//! and a mask is a union, which needs no order: the masks are identical bit for bit.
//!
//! [`Frame::sector_mask`]: crate::kernel::frame::Frame
//! [`segment_sectors`]: crate::kernel::spec::bitmask::segment_sectors

use crate::kernel::frame::Frame;
use crate::kernel::simd::lanes::{add_scaled3, dot3, lanes_of, load_lanes, select3, splat3, sub3};
use crate::kernel::spec::bitmask::RUN_LINK;
use crate::kernel::spec::march::{VisibilityMarch, TANGENT_EPSILON, TANGENT_EPSILON_SQ};
use crate::kernel::spec::slice::BITMASK_SECTORS;
use crate::kernel::taps::{TapTable, LANES};
use crate::kernel::AoStats;
use glam::{Vec2, Vec3};
use std::arch::x86_64::*;
use std::mem::MaybeUninit;

/// Most samples per direction the lane path holds (on the stack); longer marches go scalar.
pub(crate) const MAX_PLANNED: usize = 64;

/// The visibility bitmask of the shaded point of `march`, pixel `(x, y)`: the specification's
/// [`Frame::bitmask_visibility_with`](crate::kernel::frame::Frame) with the sector masks of each
/// eight directions from the lane march ([`sector_masks`]), compiled for AVX2; a table that plans
/// more than [`MAX_PLANNED`] samples by the specification. The same bits either way.
///
/// # Safety
/// The CPU must have AVX2.
#[inline]
pub(crate) unsafe fn bitmask_visibility(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    x: i32,
    y: i32,
    stats: &mut AoStats,
) -> f32 {
    if march.table.planned as usize > MAX_PLANNED {
        return frame.bitmask_visibility(march, x, y, stats);
    }
    // SAFETY: forwarded from the caller; the table plans at most `MAX_PLANNED` samples.
    unsafe { bitmask_visibility_avx2(frame, march, x, y, stats) }
}

/// [`bitmask_visibility`] of a table of at most [`MAX_PLANNED`] samples.
#[target_feature(enable = "avx2")]
unsafe fn bitmask_visibility_avx2(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    x: i32,
    y: i32,
    stats: &mut AoStats,
) -> f32 {
    frame.bitmask_visibility_with(march, x, y, stats, |chunk, _slices, scales, bounded, stats| {
        let mut masks = [0u32; LANES];
        // SAFETY: the CPU has AVX2 and the table plans at most `MAX_PLANNED` samples (the
        // caller's); `bounded` is set unless every sample of the table around (x, y) lies
        // inside the image.
        stats.taps += unsafe { sector_masks(frame, march, chunk, scales, x, y, bounded, &mut masks) };
        masks
    })
}

/// The sector masks of the directions `chunk * LANES ..` of `march` (`scales[l]` the
/// [`HalfSlice::sector_scale`](crate::kernel::spec::slice::HalfSlice) of lane `l`, 0 for a lane not marched), written
/// to `masks`; returns the taps taken (as [`AoStats::taps`](crate::kernel::AoStats) counts them).
///
/// # Safety
/// The CPU must have AVX2, the table must plan at most [`MAX_PLANNED`] samples, and `bounded`
/// must be set unless every sample of the table around `(x, y)` lies inside the image.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn sector_masks(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    chunk: usize,
    scales: &[f32; LANES],
    x: i32,
    y: i32,
    bounded: bool,
    masks: &mut [u32; LANES],
) -> u64 {
    // SAFETY: forwarded from the caller.
    unsafe {
        match (frame.camera.is_perspective(), bounded) {
            (true, false) => lanes::<true, false>(frame, march, chunk, scales, x, y, masks),
            (true, true) => lanes::<true, true>(frame, march, chunk, scales, x, y, masks),
            (false, false) => lanes::<false, false>(frame, march, chunk, scales, x, y, masks),
            (false, true) => lanes::<false, true>(frame, march, chunk, scales, x, y, masks),
        }
    }
}

/// [`TANGENT_EPSILON`] less 2^-12 of it: the margin by which pass 0's bound of the SIMD row
/// marches ([`RiseFloor`]) stays below the exact test through every rounding of either.
pub(crate) const TANGENT_EPSILON_FLOOR: f32 = TANGENT_EPSILON * (1.0 - 1.0 / 4096.0);

/// Slack per unit of the view plane's extent in [`RiseFloor`] (64 units in the last place):
/// it covers the roundings of the sample positions, offsets and the bound itself.
pub(crate) const RISE_FLOOR_ROUNDING: f32 = 1.0 / 262_144.0;

/// Pass 0's bound of the SIMD row marches of the bitmask: a sample at depth `depth` whose pixel
/// lies `delta` (view-plane units) from the shaded pixel, and that the exact test finds above the
/// tangent plane ([`TangentPlane::rise`](crate::kernel::spec::march::TangentPlane::rise) `> ε |S -
/// P|`), rises more than `depth scale max(delta - slack, 0)` (perspective) or `scale max(delta -
/// slack - ρ |depth|, 0)` (orthographic, `ρ` = [`RISE_FLOOR_ROUNDING`]). One multiply per sample
/// instead of the offset's length: pass 0 only has to know that no sample can rise, and the exact
/// test, run where one may, decides the rest (the masks are those of the scalar path, bit for bit).
///
/// Why: with `c_S = S / depth` and `c_P = P / depth_P` the points' rays scaled to unit depth, `S -
/// P = depth (c_S - c_P) + (depth - depth_P) c_P`; the lateral vector `c_S - c_P` makes an angle
/// with `c_P` (whose z is -1) of sine at least `1 / |c_P|`, so in exact arithmetic `|S - P| >=
/// |depth| |c_S - c_P| / |c_P|`. And `|c_S - c_P| >= delta - |e|`, `e` the offset of the shaded
/// point from its pixel's ray (0 for depth-reconstructed positions; a projected vertex or a stored
/// position may be off it). The row marches take `delta` as the tap's pixel distance times the
/// shorter side of a pixel, which is at most the true one. `slack` is `|e|` plus the roundings:
/// those of the sample's position and offset are at most a few units in the last place of the view
/// plane's extent, and [`RISE_FLOOR_ROUNDING`] is 64; [`TANGENT_EPSILON_FLOOR`] covers the relative
/// ones. Orthographic: `|S - P| >= |c_S - P.xy| >= delta - |e|`, the depth's rounding apart.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct RiseFloor {
    /// `ε' / |c_P|` (perspective) or `ε'` (orthographic), `ε'` = [`TANGENT_EPSILON_FLOOR`]; 0
    /// where the bound does not hold (a shaded point not in front of the eye): the bound is
    /// then 0, which the exact test implies anyway (it needs a positive rise).
    pub(crate) scale: f32,
    /// View-plane units taken off `delta`.
    pub(crate) slack: f32,
}

impl RiseFloor {
    /// The bound for the shaded point `position` at view-plane coordinates `plane`, in a view
    /// whose plane reaches `extent` (its corner's distance from the axis: [`Frame`]'s
    /// `plane_extent`).
    pub(crate) fn new(position: Vec3, plane: Vec2, extent: f32, perspective: bool) -> RiseFloor {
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

/// [`HalfSlice::sector`](crate::kernel::spec::slice::HalfSlice), lane-wise: `((1 - cos) scale + 0.5)` clamped to
/// `[0, 32.5]` and truncated.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn sector(cos_theta: __m256, scale: __m256) -> __m256i {
    let boundary = _mm256_add_ps(
        _mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), cos_theta), scale),
        _mm256_set1_ps(0.5),
    );
    let clamped = _mm256_min_ps(
        _mm256_max_ps(boundary, _mm256_setzero_ps()),
        _mm256_set1_ps(BITMASK_SECTORS as f32 + 0.5),
    );
    _mm256_cvttps_epi32(clamped)
}

/// [`sectors_below`](crate::kernel::spec::slice::sectors_below), lane-wise: a variable shift of 32
/// gives 0, so `(1 << 32) - 1` is all ones, as it should be.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn sectors_below(count: __m256i) -> __m256i {
    let one = _mm256_set1_epi32(1);
    _mm256_sub_epi32(_mm256_sllv_epi32(one, count), one)
}

/// The `covered` lanes whose sample at `offset` from the shaded point, `rise` above its tangent
/// plane ([`TangentLanes::rise`]), lies above that plane as `Frame::sector_mask` tests it: the
/// exact test, one function for every caller.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn above_tangent_plane(covered: __m256, rise: __m256, offset: [__m256; 3]) -> __m256 {
    _mm256_and_ps(
        covered,
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(rise, _mm256_setzero_ps()),
            _mm256_cmp_ps::<_CMP_GT_OQ>(
                _mm256_mul_ps(rise, rise),
                _mm256_mul_ps(_mm256_set1_ps(TANGENT_EPSILON_SQ), dot3(offset, offset)),
            ),
        ),
    )
}

/// [`TangentPlane`](crate::kernel::spec::march::TangentPlane) for eight lanes, by field.
pub(crate) struct TangentLanes {
    pub(crate) base: __m256,
    pub(crate) per_dx: __m256,
    pub(crate) per_dy: __m256,
    pub(crate) other: __m256,
}

impl TangentLanes {
    /// [`TangentPlane::rise`](crate::kernel::spec::march::TangentPlane) lane-wise, for samples `(dx, dy)` pixels away
    /// at linear depth `depth`: the same operations in the same order.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn rise<const PERSPECTIVE: bool>(&self, dx: __m256, dy: __m256, depth: __m256) -> __m256 {
        let along = _mm256_add_ps(
            _mm256_add_ps(self.base, _mm256_mul_ps(dx, self.per_dx)),
            _mm256_mul_ps(dy, self.per_dy),
        );
        if PERSPECTIVE {
            _mm256_sub_ps(_mm256_mul_ps(depth, along), self.other)
        } else {
            _mm256_sub_ps(along, _mm256_mul_ps(self.other, depth))
        }
    }
}

/// The lanes of `live` whose sample depth is finite (a covered pixel).
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn covered_lanes(live: __m256, depth: __m256) -> __m256 {
    let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
    _mm256_and_ps(
        live,
        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(depth, abs_mask), _mm256_set1_ps(f32::INFINITY)),
    )
}

/// What pass 1 of the AVX2 marches needs of the shaded points and the parameters, lane by lane.
pub(crate) struct RunPass {
    /// World units per pixel at unit depth, inverted (`1 / Frame::pixel_scale`).
    pub(crate) units_per_pixel: __m256,
    pub(crate) run_link: __m256,
    pub(crate) depth_ratio: __m256,
}

/// Pass 1's running state per lane: the current run (its last covered sample, its first
/// spacing) and its samples above the tangent plane (the first, and the occluder depth so far).
pub(crate) struct Runs {
    pub(crate) in_run: __m256,
    pub(crate) last: [__m256; 3],
    pub(crate) first_spacing: __m256,
    pub(crate) has_above: __m256,
    pub(crate) above_first: [__m256; 3],
    pub(crate) above_last: [__m256; 3],
    /// The running occluder depth (`depth_ratio` x the extent above the plane so far).
    pub(crate) thickness: __m256,
}

impl Runs {
    /// No run yet in any lane.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn new() -> Runs {
        let zero = _mm256_setzero_ps();
        Runs {
            in_run: zero,
            last: [zero; 3],
            first_spacing: zero,
            has_above: zero,
            above_first: [zero; 3],
            above_last: [zero; 3],
            thickness: zero,
        }
    }

    /// One sample of pass 1 in the `live` lanes, at linear `depth` and `offset` from the shaded
    /// point, `rise` above its tangent plane, `step_px` pixels from the previous sample: the run
    /// link and the tangent-plane test,
    /// as `Frame::sector_mask` does them. Returns the lanes where the sample starts (or breaks) a
    /// run and those where it lies above the tangent plane; updates the occluder depth.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn step<const PERSPECTIVE: bool>(
        &mut self,
        pass: &RunPass,
        live: __m256,
        depth: __m256,
        offset: [__m256; 3],
        rise: __m256,
        step_px: __m256,
    ) -> (u8, u8) {
        let covered = covered_lanes(live, depth);
        let uncovered = _mm256_andnot_ps(covered, live);
        let lateral = if PERSPECTIVE { depth } else { _mm256_set1_ps(1.0) };
        let spacing = _mm256_mul_ps(_mm256_mul_ps(step_px, lateral), pass.units_per_pixel);
        let link = _mm256_mul_ps(pass.run_link, spacing);
        let gap = sub3(offset, self.last);
        let linked = _mm256_and_ps(
            self.in_run,
            _mm256_cmp_ps::<_CMP_LE_OQ>(dot3(gap, gap), _mm256_mul_ps(link, link)),
        );
        let new_run = _mm256_andnot_ps(linked, covered);
        self.last = select3(covered, offset, self.last);
        self.first_spacing = _mm256_blendv_ps(self.first_spacing, spacing, new_run);
        self.has_above = _mm256_andnot_ps(new_run, self.has_above);
        self.in_run = _mm256_or_ps(_mm256_andnot_ps(uncovered, self.in_run), covered);
        let starts = _mm256_movemask_ps(_mm256_or_ps(new_run, uncovered)) as u8;
        let above = above_tangent_plane(covered, rise, offset);
        let above_mask = _mm256_movemask_ps(above) as u8;
        if above_mask != 0 {
            self.above_first = select3(_mm256_andnot_ps(self.has_above, above), offset, self.above_first);
            self.above_last = select3(above, offset, self.above_last);
            self.has_above = _mm256_or_ps(self.has_above, above);
            let extent = sub3(self.above_last, self.above_first);
            let length = _mm256_sqrt_ps(dot3(extent, extent));
            self.thickness = _mm256_blendv_ps(
                self.thickness,
                _mm256_mul_ps(pass.depth_ratio, _mm256_max_ps(length, self.first_spacing)),
                above,
            );
        }
        (starts, above_mask)
    }
}

/// What [`segment_sectors`](crate::kernel::spec::bitmask::segment_sectors) needs of the shaded
/// points, lane by lane (pass 2 of both AVX2 marches).
pub(crate) struct Segment {
    pub(crate) normal: [__m256; 3],
    pub(crate) view: [__m256; 3],
    pub(crate) radius_sq: __m256,
    /// [`HalfSlice::sector_scale`](crate::kernel::spec::slice::HalfSlice) per lane.
    pub(crate) scale: __m256,
}

impl Segment {
    /// `segment_sectors` lane-wise: the sectors hidden by the segment of each line of sight from
    /// the samples' front surface `front` (offset `offset` from the shaded point) to the occluder
    /// depth `carried`, in the `above` lanes (samples above the tangent plane); 0 elsewhere.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn sectors<const PERSPECTIVE: bool>(
        &self,
        front: [__m256; 3],
        offset: [__m256; 3],
        above: __m256,
        carried: __m256,
    ) -> __m256i {
        let zero = _mm256_setzero_ps();
        let epsilon_sq = _mm256_set1_ps(TANGENT_EPSILON_SQ);
        let line = if PERSPECTIVE {
            let inverse_length = _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_sqrt_ps(dot3(front, front)));
            [
                _mm256_mul_ps(front[0], inverse_length),
                _mm256_mul_ps(front[1], inverse_length),
                _mm256_mul_ps(front[2], inverse_length),
            ]
        } else {
            [zero, zero, _mm256_set1_ps(-1.0)]
        };
        let along = dot3(line, offset);
        let discriminant = _mm256_sub_ps(
            _mm256_mul_ps(along, along),
            _mm256_sub_ps(dot3(offset, offset), self.radius_sq),
        );
        let mut hides = _mm256_and_ps(above, _mm256_cmp_ps::<_CMP_NLT_UQ>(discriminant, zero));
        let root = _mm256_sqrt_ps(discriminant);
        let toward = _mm256_xor_ps(along, _mm256_set1_ps(-0.0));
        let near = _mm256_max_ps(_mm256_sub_ps(toward, root), zero);
        let far = _mm256_min_ps(_mm256_add_ps(toward, root), carried);
        hides = _mm256_and_ps(hides, _mm256_cmp_ps::<_CMP_NGE_UQ>(near, far));
        let first = add_scaled3(offset, line, near);
        let last = add_scaled3(offset, line, far);
        let (first_sq, last_sq) = (dot3(first, first), dot3(last, last));
        let first_rise = dot3(first, self.normal);
        let first_above = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(first_rise, zero),
            _mm256_cmp_ps::<_CMP_GT_OQ>(
                _mm256_mul_ps(first_rise, first_rise),
                _mm256_mul_ps(epsilon_sq, first_sq),
            ),
        );
        hides = _mm256_and_ps(
            hides,
            _mm256_or_ps(first_above, _mm256_cmp_ps::<_CMP_NGT_UQ>(near, zero)),
        );
        hides = _mm256_and_ps(hides, _mm256_cmp_ps::<_CMP_NLE_UQ>(last_sq, zero));
        if _mm256_movemask_ps(hides) == 0 {
            return _mm256_setzero_si256();
        }
        let first_cos = _mm256_div_ps(dot3(first, self.view), _mm256_sqrt_ps(first_sq));
        let last_cos = _mm256_div_ps(dot3(last, self.view), _mm256_sqrt_ps(last_sq));
        let from = sector(_mm256_max_ps(first_cos, last_cos), self.scale);
        let to = sector(_mm256_min_ps(first_cos, last_cos), self.scale);
        let bits = _mm256_andnot_si256(sectors_below(from), sectors_below(to));
        _mm256_and_si256(bits, _mm256_castps_si256(hides))
    }
}

/// What reconstructs a sample of the lane layout.
pub(crate) struct Samples<'t> {
    pub(crate) table: &'t TapTable,
    pub(crate) plane_x: __m256,
    pub(crate) plane_y: __m256,
    pub(crate) step_x: __m256,
    pub(crate) step_y: __m256,
    pub(crate) position: [__m256; 3],
}

impl Samples<'_> {
    /// The view-space position of the samples at lane-layout `slot` with linear depths `depth`,
    /// and their offsets from the shaded point: `VisibilityMarch::sample_position`, lane-wise.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn at<const PERSPECTIVE: bool>(&self, slot: usize, depth: __m256) -> ([__m256; 3], [__m256; 3]) {
        let (dx, dy) = self.offsets(slot);
        let coords_x = _mm256_add_ps(self.plane_x, _mm256_mul_ps(dx, self.step_x));
        let coords_y = _mm256_add_ps(self.plane_y, _mm256_mul_ps(dy, self.step_y));
        let depth_z = _mm256_xor_ps(depth, _mm256_set1_ps(-0.0));
        let front = if PERSPECTIVE {
            [_mm256_mul_ps(coords_x, depth), _mm256_mul_ps(coords_y, depth), depth_z]
        } else {
            [coords_x, coords_y, depth_z]
        };
        (front, sub3(front, self.position))
    }

    /// The pixel offsets (`dx`, `dy`) of the samples at lane-layout `slot`.
    #[target_feature(enable = "avx2")]
    #[inline]
    pub(crate) fn offsets(&self, slot: usize) -> (__m256, __m256) {
        // SAFETY: `slot + LANES` is within the lane layout by construction.
        unsafe {
            (
                _mm256_loadu_ps(self.table.lane_dx.as_ptr().add(slot)),
                _mm256_loadu_ps(self.table.lane_dy.as_ptr().add(slot)),
            )
        }
    }
}

#[target_feature(enable = "avx2")]
pub(crate) unsafe fn lanes<const PERSPECTIVE: bool, const BOUNDED: bool>(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    chunk: usize,
    scales: &[f32; LANES],
    x: i32,
    y: i32,
    masks: &mut [u32; LANES],
) -> u64 {
    let (shaded, table) = (march.shaded, march.table);
    let planned = table.planned as usize;
    debug_assert!(planned <= MAX_PLANNED);
    let first_slot = chunk * planned * LANES;
    let depths = frame.gbuffer.depth.as_ptr();
    let base = _mm256_set1_epi32(shaded.index as i32);
    let (position, normal, view) = (splat3(shaded.position), splat3(shaded.normal), splat3(march.view));
    let (plane_x, plane_y) = (_mm256_set1_ps(march.plane.x), _mm256_set1_ps(march.plane.y));
    let (step_x, step_y) = (_mm256_set1_ps(frame.plane_step.x), _mm256_set1_ps(frame.plane_step.y));
    let (pixel_x, pixel_y) = (_mm256_set1_ps(x as f32), _mm256_set1_ps(y as f32));
    let (width, height) = (
        _mm256_set1_ps(frame.gbuffer.width as f32),
        _mm256_set1_ps(frame.gbuffer.height as f32),
    );
    let units_per_pixel = _mm256_set1_ps(1.0 / frame.pixel_scale);
    let run_link = _mm256_set1_ps(RUN_LINK);
    let depth_ratio = _mm256_set1_ps(frame.params.depth_ratio);
    let radius_sq = _mm256_set1_ps(march.radius_sq);
    let zero = _mm256_setzero_ps();
    let infinity = _mm256_set1_ps(f32::INFINITY);
    // SAFETY: `scales` holds exactly one 256-bit vector.
    let scale = unsafe { _mm256_loadu_ps(scales.as_ptr()) };
    let marched = _mm256_cmp_ps::<_CMP_GT_OQ>(scale, zero);

    let samples = Samples {
        table,
        plane_x,
        plane_y,
        step_x,
        step_y,
        position,
    };
    let tangent = TangentLanes {
        base: _mm256_set1_ps(march.tangent.base),
        per_dx: _mm256_set1_ps(march.tangent.per_dx),
        per_dy: _mm256_set1_ps(march.tangent.per_dy),
        other: _mm256_set1_ps(march.tangent.other),
    };

    // Pass 0: every depth, loaded back to back so that the loads' latencies overlap (the march
    // that uses them is a chain per lane), and whether any sample rises above its lane's
    // tangent plane.
    let mut sample_depth = [const { MaybeUninit::<__m256>::uninit() }; MAX_PLANNED];
    let mut live_bits = [0u8; MAX_PLANNED];
    let mut alive = marched;
    let mut taps = 0u64;
    let mut any_above = zero;
    for j in 0..planned {
        let slot = first_slot + j * LANES;
        // SAFETY: `slot + LANES` is within the lane layout by construction.
        let delta = unsafe { _mm256_loadu_si256(table.lane_delta.as_ptr().add(slot) as *const __m256i) };
        // Samples that round to the centre pixel and padding lanes are not in the scalar
        // path's taps at all.
        let mut live = _mm256_andnot_ps(
            _mm256_castsi256_ps(_mm256_cmpeq_epi32(delta, _mm256_setzero_si256())),
            alive,
        );
        let (dx, dy) = samples.offsets(slot);
        if BOUNDED {
            let (qx, qy) = (_mm256_add_ps(pixel_x, dx), _mm256_add_ps(pixel_y, dy));
            let inside = _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(qx, zero),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(qx, width),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(qy, zero),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(qy, height),
                ),
            );
            // The scalar march stops at its first sample outside the image; later samples are
            // farther out along the same line.
            alive = _mm256_andnot_ps(_mm256_andnot_ps(inside, live), alive);
            live = _mm256_and_ps(live, inside);
        }
        let bits = _mm256_movemask_ps(live) as u8;
        taps += bits.count_ones() as u64;
        live_bits[j] = bits;
        // Lanes not live read the shaded pixel instead (always inside the image).
        let index = _mm256_add_epi32(base, _mm256_and_si256(delta, _mm256_castps_si256(live)));
        // SAFETY: every index is a pixel inside the image (live lanes: interior pixel, or
        // checked above; the others: the shaded pixel).
        let loaded = unsafe { load_lanes(depths, index) };
        let depth = _mm256_blendv_ps(infinity, loaded, live);
        sample_depth[j].write(depth);
        let (_, offset) = samples.at::<PERSPECTIVE>(slot, depth);
        let rise = tangent.rise::<PERSPECTIVE>(dx, dy, depth);
        any_above = _mm256_or_ps(any_above, above_tangent_plane(covered_lanes(live, depth), rise, offset));
    }
    // No sample rises in any lane (the common case, `group_masks_avx2`): every mask is empty.
    if _mm256_movemask_ps(any_above) == 0 {
        *masks = [0; LANES];
        return taps;
    }

    // Pass 1. Per sample: the running occluder depth of its lane's run, the lanes where it
    // starts a run (or breaks one) and those where it lies above the tangent plane.
    let mut run_depth = [const { MaybeUninit::<__m256>::uninit() }; MAX_PLANNED];
    let mut starts = [0u8; MAX_PLANNED];
    let mut above_bits = [0u8; MAX_PLANNED];
    let pass = RunPass {
        units_per_pixel,
        run_link,
        depth_ratio,
    };
    let mut runs = Runs::new();
    for j in 0..planned {
        let slot = first_slot + j * LANES;
        // SAFETY: `slot + LANES` is within the lane layout by construction.
        let step_px = unsafe { _mm256_loadu_ps(table.lane_step_px.as_ptr().add(slot)) };
        let live = lanes_of(live_bits[j]);
        // SAFETY: written for every `j < planned` by pass 0.
        let depth = unsafe { sample_depth[j].assume_init() };
        let (_, offset) = samples.at::<PERSPECTIVE>(slot, depth);
        let (dx, dy) = samples.offsets(slot);
        let rise = tangent.rise::<PERSPECTIVE>(dx, dy, depth);
        (starts[j], above_bits[j]) = runs.step::<PERSPECTIVE>(&pass, live, depth, offset, rise, step_px);
        run_depth[j].write(runs.thickness);
    }

    // Pass 2, last sample first: a lane's occluder depth is its running depth at the last sample
    // of its run, the sample before one that starts a run (or the march's end).
    let mut mask = _mm256_setzero_si256();
    let mut carried = zero;
    for j in (0..planned).rev() {
        let run_ends = if j + 1 == planned { 0xff } else { starts[j + 1] };
        // SAFETY: written for every `j < planned` by passes 0 and 1.
        let (run_depth, depth) = unsafe { (run_depth[j].assume_init(), sample_depth[j].assume_init()) };
        carried = _mm256_blendv_ps(carried, run_depth, lanes_of(run_ends));
        if above_bits[j] == 0 {
            continue;
        }
        let slot = first_slot + j * LANES;
        let (front, offset) = samples.at::<PERSPECTIVE>(slot, depth);
        // The front surface's tangent-plane test is `above_bits`.
        let segment = Segment {
            normal,
            view,
            radius_sq,
            scale,
        };
        mask = _mm256_or_si256(
            mask,
            segment.sectors::<PERSPECTIVE>(front, offset, lanes_of(above_bits[j]), carried),
        );
    }
    // SAFETY: `masks` holds exactly one 256-bit vector.
    unsafe { _mm256_storeu_si256(masks.as_mut_ptr() as *mut __m256i, mask) };
    taps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::kernel::spec::march::TangentPlane;
    use std::f32::consts::PI;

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
                        "case {case}: {projection:?} {width}x{height} pixel ({x}, {y}) offset \
                            ({dx}, {dy}) depth {depth} (shaded at {depth_o}): {floor:?}"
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
}
