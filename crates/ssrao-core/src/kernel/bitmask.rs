//! The SIMD twins of [`Frame::sector_mask`](super::Frame::sector_mask) and
//! [`Frame::bitmask_visibility`](super::Frame): per pixel, eight directions in eight AVX2 lanes
//! ([`sector_masks`]); by rows, the sixteen pixels of a row group, one direction at a time
//! ([`group_visibility`]), in sixteen AVX-512 lanes or as two halves of eight AVX2 lanes (the
//! contiguous loads of the split layout instead of eight scalar loads per sample: twice as fast on
//! an AVX2-only CPU, BENCHMARKS.md). Each lane marches its own occluder runs.
//!
//! The scalar march visits a run's samples a second time once the run has ended, because a
//! sample's occluder depth is known only then. Lanes end their runs at different samples, so
//! here the two visits become passes over the samples:
//! 0. every sample's depth, loaded first (the loads' latencies overlap), and whether any lane's
//!    sample may rise above its tangent plane: where none may, the mask is empty and passes 1
//!    and 2 are skipped (most directions of most pixels, BENCHMARKS.md). The per-pixel march
//!    asks pass 1's exact test; the row marches a bound every sample that test passes also
//!    passes ([`RiseFloor`](super::RiseFloor): one product per sample more than the rise);
//! 1. forward: the run link and the tangent-plane test; each lane's running occluder depth
//!    (`depth_ratio x` the extent of its run's samples above the tangent plane so far) is kept per
//!    sample, with a bit for the samples that start a run (or break one: an uncovered pixel);
//! 2. backward: carrying each lane's depth from the last sample of its run, the samples above the
//!    tangent plane hide their segments ([`super::segment_sectors`], lane-wise).
//!
//! Every lane computes what the scalar path computes, with the same operations in the same order,
//! and a mask is a union, which needs no order: the masks are identical bit for bit.

#[cfg(target_arch = "x86_64")]
use super::simd::{dot3, splat3};
use super::split::{Group, HorizonLanes, GROUP};
#[cfg(target_arch = "x86_64")]
use super::{
    occluded_lanes,
    split::{lanes_inside, MAX_DIRECTIONS},
    HalfSlice, RUN_LINK, TANGENT_EPSILON_SQ,
};
use super::{Frame, HorizonMarch, SimdLevel, LANES};
#[cfg(target_arch = "x86_64")]
use std::mem::MaybeUninit;

/// Most samples per direction the lane path holds (on the stack); longer marches go scalar.
pub const MAX_PLANNED: usize = 64;

/// The sector masks of the directions `chunk * LANES ..` of `march` (`scales[l]` the
/// [`HalfSlice::sector_scale`](super::HalfSlice) of lane `l`, 0 for a lane not marched), written
/// to `masks`; returns the taps taken (as [`AoStats::taps`](super::AoStats) counts them).
///
/// # Safety
/// The CPU must have AVX2, the table must plan at most [`MAX_PLANNED`] samples, and `bounded`
/// must be set unless every sample of the table around `(x, y)` lies inside the image.
#[cfg(target_arch = "x86_64")]
#[allow(clippy::too_many_arguments)]
pub unsafe fn sector_masks(
    frame: &Frame<'_>,
    march: &HorizonMarch<'_>,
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

/// Never called: the lane path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[allow(clippy::too_many_arguments)]
pub unsafe fn sector_masks(
    frame: &Frame<'_>,
    march: &HorizonMarch<'_>,
    chunk: usize,
    scales: &[f32; LANES],
    x: i32,
    y: i32,
    bounded: bool,
    masks: &mut [u32; LANES],
) -> u64 {
    let _ = (frame, march, chunk, scales, x, y, bounded, masks);
    unreachable!("the SIMD path is only selected on x86-64")
}

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// `base[index[l]]` for the eight lanes: what `_mm256_i32gather_ps` does, by eight scalar loads,
/// which are faster than the gather instruction on the project VM's CPU (BENCHMARKS.md, "The
/// bitmask on the CPU"; the gather is slow on many x86 CPUs).
///
/// # Safety
/// Every `base + index[l]` must be readable.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub unsafe fn load_lanes(base: *const f32, index: __m256i) -> __m256 {
    let mut lane_index = [0i32; LANES];
    // SAFETY: `lane_index` holds exactly one 256-bit vector; the loads are the caller's.
    unsafe {
        _mm256_storeu_si256(lane_index.as_mut_ptr() as *mut __m256i, index);
        _mm256_setr_ps(
            *base.offset(lane_index[0] as isize),
            *base.offset(lane_index[1] as isize),
            *base.offset(lane_index[2] as isize),
            *base.offset(lane_index[3] as isize),
            *base.offset(lane_index[4] as isize),
            *base.offset(lane_index[5] as isize),
            *base.offset(lane_index[6] as isize),
            *base.offset(lane_index[7] as isize),
        )
    }
}

/// The three components of the `Vec3`s at float offsets `index[l]` of `base` (an array of
/// packed `Vec3`), as three vectors: what three [`load_lanes`] give, from eight 16-byte loads (a
/// point and the next float) and two 4x4 transpositions instead of 24 scalar loads.
///
/// # Safety
/// The four floats from every `base + index[l]` must be readable (a point that is not the
/// array's last, or an array with a float after it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub unsafe fn load_points(base: *const f32, index: __m256i) -> [__m256; 3] {
    let mut lane_index = [0i32; LANES];
    // SAFETY: `lane_index` holds exactly one 256-bit vector; the loads are the caller's.
    let rows: [__m128; LANES] = unsafe {
        _mm256_storeu_si256(lane_index.as_mut_ptr() as *mut __m256i, index);
        lane_index.map(|offset| _mm_loadu_ps(base.offset(offset as isize)))
    };
    // Per half, rows [x y z -] of four lanes to columns x, y, z.
    let columns = |r: &[__m128]| {
        let (low01, low23) = (_mm_unpacklo_ps(r[0], r[1]), _mm_unpacklo_ps(r[2], r[3]));
        let (high01, high23) = (_mm_unpackhi_ps(r[0], r[1]), _mm_unpackhi_ps(r[2], r[3]));
        [
            _mm_movelh_ps(low01, low23),
            _mm_movehl_ps(low23, low01),
            _mm_movelh_ps(high01, high23),
        ]
    };
    let (low, high) = (columns(&rows[..4]), columns(&rows[4..]));
    [0, 1, 2].map(|axis| _mm256_set_m128(high[axis], low[axis]))
}

/// Lane-wise `a - b`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn sub3(a: [__m256; 3], b: [__m256; 3]) -> [__m256; 3] {
    [
        _mm256_sub_ps(a[0], b[0]),
        _mm256_sub_ps(a[1], b[1]),
        _mm256_sub_ps(a[2], b[2]),
    ]
}

/// Lane-wise `a + b * s` (glam's `a + b * s`, unfused).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn add_scaled3(a: [__m256; 3], b: [__m256; 3], s: __m256) -> [__m256; 3] {
    [
        _mm256_add_ps(a[0], _mm256_mul_ps(b[0], s)),
        _mm256_add_ps(a[1], _mm256_mul_ps(b[1], s)),
        _mm256_add_ps(a[2], _mm256_mul_ps(b[2], s)),
    ]
}

/// `a` where `mask` is set, `b` elsewhere, per component.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn select3(mask: __m256, a: [__m256; 3], b: [__m256; 3]) -> [__m256; 3] {
    [
        _mm256_blendv_ps(b[0], a[0], mask),
        _mm256_blendv_ps(b[1], a[1], mask),
        _mm256_blendv_ps(b[2], a[2], mask),
    ]
}

/// The lanes whose bit is set in `bits` (bit `l` for lane `l`), as a mask.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn lanes_of(bits: u8) -> __m256 {
    // SAFETY: each entry of the table is one 256-bit vector.
    unsafe { _mm256_loadu_ps(LANE_MASKS[bits as usize].as_ptr() as *const f32) }
}

/// [`lanes_of`] for every byte: one load instead of a broadcast, an and and a compare (8 KB).
#[cfg(target_arch = "x86_64")]
static LANE_MASKS: [[i32; LANES]; 256] = {
    let mut table = [[0; LANES]; 256];
    let mut bits = 0;
    while bits < 256 {
        let mut lane = 0;
        while lane < LANES {
            if bits & (1 << lane) != 0 {
                table[bits][lane] = -1;
            }
            lane += 1;
        }
        bits += 1;
    }
    table
};

/// [`HalfSlice::sector`](super::HalfSlice), lane-wise: `((1 - cos) scale + 0.5)` clamped to
/// `[0, 32.5]` and truncated.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn sector(cos_theta: __m256, scale: __m256) -> __m256i {
    let boundary = _mm256_add_ps(
        _mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), cos_theta), scale),
        _mm256_set1_ps(0.5),
    );
    let clamped = _mm256_min_ps(
        _mm256_max_ps(boundary, _mm256_setzero_ps()),
        _mm256_set1_ps(super::BITMASK_SECTORS as f32 + 0.5),
    );
    _mm256_cvttps_epi32(clamped)
}

/// [`super::sectors_below`], lane-wise: a variable shift of 32 gives 0, so `(1 << 32) - 1` is
/// all ones, as it should be.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn sectors_below(count: __m256i) -> __m256i {
    let one = _mm256_set1_epi32(1);
    _mm256_sub_epi32(_mm256_sllv_epi32(one, count), one)
}

/// The `covered` lanes whose sample at `offset` from the shaded point, `rise` above its tangent
/// plane ([`TangentLanes::rise`]), lies above that plane as `Frame::sector_mask` tests it: the
/// exact test, one function for every caller.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn above_tangent_plane(covered: __m256, rise: __m256, offset: [__m256; 3]) -> __m256 {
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

/// [`TangentPlane`](super::TangentPlane) for eight lanes, by field.
#[cfg(target_arch = "x86_64")]
struct TangentLanes {
    base: __m256,
    per_dx: __m256,
    per_dy: __m256,
    other: __m256,
}

#[cfg(target_arch = "x86_64")]
impl TangentLanes {
    /// [`TangentPlane::rise`](super::TangentPlane) lane-wise, for samples `(dx, dy)` pixels away
    /// at linear depth `depth`: the same operations in the same order.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn rise<const PERSPECTIVE: bool>(&self, dx: __m256, dy: __m256, depth: __m256) -> __m256 {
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
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn covered_lanes(live: __m256, depth: __m256) -> __m256 {
    let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
    _mm256_and_ps(
        live,
        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(depth, abs_mask), _mm256_set1_ps(f32::INFINITY)),
    )
}

/// [`HalfSlice::lane`](super::HalfSlice) for eight lanes, field by field.
#[cfg(target_arch = "x86_64")]
struct SliceLanes {
    /// The lanes whose slice has weight (a mask).
    weighted: __m256,
    normal_on_view: __m256,
    normal_on_ortho: __m256,
    gamma: __m256,
    limit_cos: __m256,
    sector_scale: __m256,
    open: __m256,
}

/// [`HalfSlice::lane`](super::HalfSlice) for the eight lanes `first_lane ..` (0 or 8) of a
/// group in direction `dir`, from the same operations in the same order (so the same bits;
/// `acos_poly` included): the scalar loop would not vectorise (its branches).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn half_slice_lanes(dir: glam::Vec2, lanes: &HorizonLanes, first_lane: usize) -> SliceLanes {
    use std::f32::consts::PI;
    assert!(first_lane + LANES <= GROUP);
    // SAFETY: each row of `lanes` holds 16 values, 8 from `first_lane` (checked above).
    let load = |values: &[f32; GROUP]| unsafe { _mm256_loadu_ps(values.as_ptr().add(first_lane)) };
    let (view, normal) = (lanes.view.each_ref().map(load), lanes.normal.each_ref().map(load));
    let (dir_x, dir_y) = (dir.x, dir.y);
    let zero = _mm256_setzero_ps();
    let one = _mm256_set1_ps(1.0);
    let sign = _mm256_set1_ps(-0.0);
    // `f32::clamp(x, -1, 1)`: the constant first, so that a NaN passes through as it does there.
    let clamp_unit = |x: __m256| _mm256_min_ps(one, _mm256_max_ps(_mm256_set1_ps(-1.0), x));
    // `slice_normal`.
    let dir_y = -dir_y;
    let normal_on_view = dot3(normal, view);
    let (dir_x_v, dir_y_v) = (_mm256_set1_ps(dir_x), _mm256_set1_ps(dir_y));
    let dir_on_view = _mm256_add_ps(_mm256_mul_ps(dir_x_v, view[0]), _mm256_mul_ps(dir_y_v, view[1]));
    let ortho_sq = _mm256_sub_ps(
        _mm256_set1_ps(dir_x * dir_x + dir_y * dir_y),
        _mm256_mul_ps(dir_on_view, dir_on_view),
    );
    let normal_on_dir = _mm256_add_ps(_mm256_mul_ps(normal[0], dir_x_v), _mm256_mul_ps(normal[1], dir_y_v));
    let has_ortho = _mm256_cmp_ps::<_CMP_GT_OQ>(ortho_sq, zero);
    let normal_on_ortho = _mm256_and_ps(
        has_ortho,
        _mm256_div_ps(
            _mm256_sub_ps(normal_on_dir, _mm256_mul_ps(normal_on_view, dir_on_view)),
            _mm256_sqrt_ps(_mm256_blendv_ps(one, ortho_sq, has_ortho)),
        ),
    );
    let proj_length = _mm256_sqrt_ps(_mm256_add_ps(
        _mm256_mul_ps(normal_on_view, normal_on_view),
        _mm256_mul_ps(normal_on_ortho, normal_on_ortho),
    ));
    // `HalfSlice::lane`.
    let weighted = _mm256_cmp_ps::<_CMP_GT_OQ>(proj_length, _mm256_set1_ps(1e-6));
    let safe_length = _mm256_blendv_ps(one, proj_length, weighted);
    let cos_gamma = clamp_unit(_mm256_div_ps(normal_on_view, safe_length));
    // `acos_poly`.
    let magnitude = _mm256_andnot_ps(sign, cos_gamma);
    let mut poly = _mm256_set1_ps(super::ACOS_POLY[0]);
    for coefficient in &super::ACOS_POLY[1..] {
        poly = _mm256_add_ps(_mm256_mul_ps(poly, magnitude), _mm256_set1_ps(*coefficient));
    }
    let root = _mm256_mul_ps(_mm256_sqrt_ps(_mm256_max_ps(_mm256_sub_ps(one, magnitude), zero)), poly);
    let gamma_magnitude = _mm256_blendv_ps(
        root,
        _mm256_sub_ps(_mm256_set1_ps(PI), root),
        _mm256_cmp_ps::<_CMP_LT_OQ>(cos_gamma, zero),
    );
    let gamma = _mm256_blendv_ps(
        gamma_magnitude,
        _mm256_xor_ps(gamma_magnitude, sign),
        _mm256_cmp_ps::<_CMP_LT_OQ>(normal_on_ortho, zero),
    );
    let limit_cos = clamp_unit(_mm256_div_ps(_mm256_xor_ps(normal_on_ortho, sign), safe_length));
    let span = _mm256_sub_ps(one, limit_cos);
    let scale = _mm256_blendv_ps(
        _mm256_set1_ps(f32::INFINITY),
        _mm256_div_ps(_mm256_set1_ps(super::BITMASK_SECTORS as f32), span),
        _mm256_cmp_ps::<_CMP_GT_OQ>(span, _mm256_set1_ps(1e-6)),
    );
    let two = _mm256_set1_ps(2.0);
    let open = _mm256_mul_ps(
        _mm256_set1_ps(0.25),
        _mm256_add_ps(
            _mm256_mul_ps(two, normal_on_view),
            _mm256_mul_ps(
                _mm256_add_ps(_mm256_mul_ps(two, gamma), _mm256_set1_ps(PI)),
                normal_on_ortho,
            ),
        ),
    );
    SliceLanes {
        weighted,
        normal_on_view,
        normal_on_ortho,
        gamma,
        limit_cos,
        sector_scale: scale,
        open,
    }
}

/// The half-slices of direction `dir` for the 16 lanes of a group, by [`half_slice_lanes`],
/// and each lane's open measure where its slice has weight (+0 elsewhere).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn group_half_slices(dir: glam::Vec2, lanes: &HorizonLanes) -> ([HalfSlice; GROUP], [f32; GROUP]) {
    let mut fields = [[0f32; GROUP]; 7];
    for first_lane in [0, LANES] {
        let slice = half_slice_lanes(dir, lanes, first_lane);
        // SAFETY: each row of `fields` holds 16 values, 8 from `first_lane`.
        unsafe {
            let values = [
                slice.normal_on_view,
                slice.normal_on_ortho,
                slice.gamma,
                slice.limit_cos,
                slice.sector_scale,
                slice.open,
                _mm256_and_ps(slice.weighted, slice.open),
            ];
            for (field, value) in fields.iter_mut().zip(values) {
                _mm256_storeu_ps(field.as_mut_ptr().add(first_lane), value);
            }
        }
    }
    let slices = std::array::from_fn(|l| HalfSlice {
        normal_on_view: fields[0][l],
        normal_on_ortho: fields[1][l],
        gamma: fields[2][l],
        limit_cos: fields[3][l],
        sector_scale: fields[4][l],
        open: fields[5][l],
    });
    (slices, fields[6])
}

/// The sum of the eight lanes of `values`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn lane_sum(values: __m256i) -> i32 {
    let quad = _mm_add_epi32(_mm256_castsi256_si128(values), _mm256_extracti128_si256::<1>(values));
    let pair = _mm_add_epi32(quad, _mm_unpackhi_epi64(quad, quad));
    _mm_cvtsi128_si32(_mm_add_epi32(pair, _mm_shuffle_epi32::<0b01>(pair)))
}

/// What pass 1 of the AVX2 marches needs of the shaded points and the parameters, lane by lane.
#[cfg(target_arch = "x86_64")]
struct RunPass {
    /// World units per pixel at unit depth, inverted (`1 / Frame::pixel_scale`).
    units_per_pixel: __m256,
    run_link: __m256,
    depth_ratio: __m256,
}

/// Pass 1's running state per lane: the current run (its last covered sample, its first
/// spacing) and its samples above the tangent plane (the first, and the occluder depth so far).
#[cfg(target_arch = "x86_64")]
struct Runs {
    in_run: __m256,
    last: [__m256; 3],
    first_spacing: __m256,
    has_above: __m256,
    above_first: [__m256; 3],
    above_last: [__m256; 3],
    /// The running occluder depth (`depth_ratio` x the extent above the plane so far).
    thickness: __m256,
}

#[cfg(target_arch = "x86_64")]
impl Runs {
    /// No run yet in any lane.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn new() -> Runs {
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
    fn step<const PERSPECTIVE: bool>(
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

/// What [`super::segment_sectors`] needs of the shaded points, lane by lane (pass 2 of both AVX2
/// marches).
#[cfg(target_arch = "x86_64")]
struct Segment {
    normal: [__m256; 3],
    view: [__m256; 3],
    radius_sq: __m256,
    /// [`HalfSlice::sector_scale`](super::HalfSlice) per lane.
    scale: __m256,
}

#[cfg(target_arch = "x86_64")]
impl Segment {
    /// `segment_sectors` lane-wise: the sectors hidden by the segment of each line of sight from
    /// the samples' front surface `front` (offset `offset` from the shaded point) to the occluder
    /// depth `carried`, in the `above` lanes (samples above the tangent plane); 0 elsewhere.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn sectors<const PERSPECTIVE: bool>(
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
#[cfg(target_arch = "x86_64")]
struct Samples<'t> {
    table: &'t super::TapTable,
    plane_x: __m256,
    plane_y: __m256,
    step_x: __m256,
    step_y: __m256,
    position: [__m256; 3],
}

#[cfg(target_arch = "x86_64")]
impl Samples<'_> {
    /// The view-space position of the samples at lane-layout `slot` with linear depths `depth`,
    /// and their offsets from the shaded point: `HorizonMarch::sample_position`, lane-wise.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn at<const PERSPECTIVE: bool>(&self, slot: usize, depth: __m256) -> ([__m256; 3], [__m256; 3]) {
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
    fn offsets(&self, slot: usize) -> (__m256, __m256) {
        // SAFETY: `slot + LANES` is within the lane layout by construction.
        unsafe {
            (
                _mm256_loadu_ps(self.table.lane_dx.as_ptr().add(slot)),
                _mm256_loadu_ps(self.table.lane_dy.as_ptr().add(slot)),
            )
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lanes<const PERSPECTIVE: bool, const BOUNDED: bool>(
    frame: &Frame<'_>,
    march: &HorizonMarch<'_>,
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

/// The visibility-bitmask estimator for the 16 pixels of a row group (the row path,
/// [`split`](super::split)): per direction, each lane (pixel) marches its runs with the lane
/// march's two passes, its samples loaded contiguously from the depths in the split layout;
/// half-slices and their integrals sixteen pixels at a time. Returns each lane's visibility
/// ([`Frame::bitmask_visibility`](super::Frame)'s value, same bits) and the taps taken. The
/// march runs at `frame.simd`: AVX-512, or AVX2 below it.
///
/// # Safety
/// The CPU must support AVX2, and AVX-512F where `frame.simd` is that level; every active lane's pixel must be covered and, unless the group
/// is bounded, at least the table's reach from every image edge; the table must plan at most
/// [`MAX_PLANNED`] samples and have at most [`split::MAX_DIRECTIONS`](super::split::MAX_DIRECTIONS)
/// directions.
#[cfg(target_arch = "x86_64")]
pub unsafe fn group_visibility(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
) -> ([f32; GROUP], u64) {
    // SAFETY (both): forwarded from the caller; `frame.simd` never exceeds what the CPU has.
    if frame.simd == SimdLevel::Avx512 {
        unsafe { group_visibility_avx512(frame, split_depth, group, lanes) }
    } else {
        unsafe { group_visibility_avx2(frame, split_depth, group, lanes) }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn group_visibility_avx512(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
) -> ([f32; GROUP], u64) {
    // SAFETY: forwarded from the caller.
    unsafe { group_visibility_in::<true>(frame, split_depth, group, lanes) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn group_visibility_avx2(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
) -> ([f32; GROUP], u64) {
    // SAFETY: forwarded from the caller.
    unsafe { group_visibility_in::<false>(frame, split_depth, group, lanes) }
}

/// [`group_visibility`] with the masks marched 16 lanes at a time (`WIDE`, AVX-512) or as two
/// halves of 8 (AVX2); inlined into each entry point so that the scalar set-up around the march
/// is compiled for its instruction set.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn group_visibility_in<const WIDE: bool>(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
) -> ([f32; GROUP], u64) {
    let dirs = &frame.table_set.direction_sets[group.set];
    let directions = group.table.ranges.len();
    debug_assert!(directions <= MAX_DIRECTIONS && dirs.len() == directions);
    // Per direction, each lane's slice weight and sector scale, eight lanes at a time; the
    // slices' other fields (the open measure's arccosine among them) are needed only where a
    // mask is set, below, and the compiler leaves out what is not used here.
    let mut scales = [[0f32; GROUP]; MAX_DIRECTIONS];
    for (d, dir) in dirs.iter().enumerate() {
        for first_lane in [0, LANES] {
            // SAFETY: the CPU has AVX2 (the caller's contract, and AVX-512 implies it); each row
            // of `scales` holds 16 values, 8 from `first_lane`.
            unsafe {
                let SliceLanes {
                    weighted: lane_weighted,
                    sector_scale: lane_scale,
                    ..
                } = half_slice_lanes(*dir, lanes, first_lane);
                let finite = _mm256_cmp_ps::<_CMP_LT_OQ>(lane_scale, _mm256_set1_ps(f32::INFINITY));
                let active = lanes_of((group.active >> first_lane) as u8);
                let marched = _mm256_and_ps(active, _mm256_and_ps(lane_weighted, finite));
                _mm256_storeu_ps(
                    scales[d].as_mut_ptr().add(first_lane),
                    _mm256_and_ps(marched, lane_scale),
                );
            }
        }
    }
    let mut masks = [[0u32; GROUP]; MAX_DIRECTIONS];
    let scales = &scales[..directions];
    let perspective = frame.camera.is_perspective();
    // SAFETY: forwarded from the caller (the entry point checked the instruction set).
    let taps = unsafe {
        // The AVX2 march by halves, specialised for bounded groups and projection.
        macro_rules! halves {
            ($perspective:literal, $bounded:literal) => {
                (0..2)
                    .map(|half| {
                        group_masks_avx2::<$perspective, $bounded>(
                            frame,
                            split_depth,
                            group,
                            lanes,
                            scales,
                            &mut masks,
                            half,
                        )
                    })
                    .sum()
            };
        }
        match (WIDE, perspective, group.bounded) {
            (true, true, _) => group_masks::<true>(frame, split_depth, group, lanes, scales, &mut masks),
            (true, false, _) => group_masks::<false>(frame, split_depth, group, lanes, scales, &mut masks),
            (false, true, true) => halves!(true, true),
            (false, true, false) => halves!(true, false),
            (false, false, true) => halves!(false, true),
            (false, false, false) => halves!(false, false),
        }
    };
    // Without a mask every lane sees its whole open measure: `visible_total == open_total`
    // (the same sums in the same order; finite, for unit normals), so the visibility is exactly
    // 1, as below.
    if masks[..directions]
        .iter()
        .all(|lanes| lanes.iter().all(|&mask| mask == 0))
    {
        return ([1.0; GROUP], taps);
    }
    let (mut visible_total, mut open_total) = ([0f32; GROUP], [0f32; GROUP]);
    for d in 0..directions {
        // SAFETY: the CPU has AVX2 (the caller's contract; AVX-512 implies it).
        let (slices, open) = unsafe { group_half_slices(dirs[d], lanes) };
        // Most directions of most groups hide nothing (`group_masks_avx2`): nothing to integrate.
        let occluded = if masks[d].iter().any(|&mask| mask != 0) {
            occluded_lanes(&slices, masks[d])
        } else {
            [0.0; GROUP]
        };
        // The open measure is +0 where the slice has no weight (adding +0 to these sums, which
        // never hold -0, changes nothing: the scalar path's skip of those lanes, branch-free). A
        // lane without weight is not marched: its mask is empty and `occluded` is +0.
        for l in 0..GROUP {
            visible_total[l] += open[l] - occluded[l];
            open_total[l] += open[l];
        }
    }
    let visibility = std::array::from_fn(|l| {
        if open_total[l] > 0.0 {
            (visible_total[l] / open_total[l]).clamp(0.0, 1.0)
        } else {
            1.0
        }
    });
    (visibility, taps)
}

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn group_visibility(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
) -> ([f32; GROUP], u64) {
    let _ = (frame, split_depth, group, lanes);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

/// Lane-wise `(a.x b.x + a.y b.y) + a.z b.z`, 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn dot3_16(a: [__m512; 3], b: [__m512; 3]) -> __m512 {
    _mm512_add_ps(
        _mm512_add_ps(_mm512_mul_ps(a[0], b[0]), _mm512_mul_ps(a[1], b[1])),
        _mm512_mul_ps(a[2], b[2]),
    )
}

/// Lane-wise `a - b`, 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn sub3_16(a: [__m512; 3], b: [__m512; 3]) -> [__m512; 3] {
    [
        _mm512_sub_ps(a[0], b[0]),
        _mm512_sub_ps(a[1], b[1]),
        _mm512_sub_ps(a[2], b[2]),
    ]
}

/// Lane-wise `a + b * s` (unfused), 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn add_scaled3_16(a: [__m512; 3], b: [__m512; 3], s: __m512) -> [__m512; 3] {
    [
        _mm512_add_ps(a[0], _mm512_mul_ps(b[0], s)),
        _mm512_add_ps(a[1], _mm512_mul_ps(b[1], s)),
        _mm512_add_ps(a[2], _mm512_mul_ps(b[2], s)),
    ]
}

/// `a` in the lanes of `mask`, `b` elsewhere, per component, 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn select3_16(mask: __mmask16, a: [__m512; 3], b: [__m512; 3]) -> [__m512; 3] {
    [
        _mm512_mask_mov_ps(b[0], mask, a[0]),
        _mm512_mask_mov_ps(b[1], mask, a[1]),
        _mm512_mask_mov_ps(b[2], mask, a[2]),
    ]
}

/// [`sector`], 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn sector_16(cos_theta: __m512, scale: __m512) -> __m512i {
    let boundary = _mm512_add_ps(
        _mm512_mul_ps(_mm512_sub_ps(_mm512_set1_ps(1.0), cos_theta), scale),
        _mm512_set1_ps(0.5),
    );
    let clamped = _mm512_min_ps(
        _mm512_max_ps(boundary, _mm512_setzero_ps()),
        _mm512_set1_ps(super::BITMASK_SECTORS as f32 + 0.5),
    );
    _mm512_cvttps_epi32(clamped)
}

/// [`sectors_below`], 16 lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
fn sectors_below_16(count: __m512i) -> __m512i {
    let one = _mm512_set1_epi32(1);
    _mm512_sub_epi32(_mm512_sllv_epi32(one, count), one)
}

/// The lane march's two passes with the 16 pixels of a group in lanes, one direction at a time:
/// `masks[d][lane]` for every direction with `scales[d]` (0 for a lane not marched).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn group_masks<const PERSPECTIVE: bool>(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    scales: &[[f32; GROUP]],
    masks: &mut [[u32; GROUP]; MAX_DIRECTIONS],
) -> u64 {
    let table = group.table;
    let planned = table.planned as usize;
    debug_assert!(planned <= MAX_PLANNED);
    let load3 = |v: &[[f32; GROUP]; 3]| v.each_ref().map(|c| _mm512_loadu_ps(c.as_ptr()));
    let (position, normal, view) = (load3(&lanes.position), load3(&lanes.normal), load3(&lanes.view));
    let plane_x = _mm512_loadu_ps(lanes.plane_x.as_ptr());
    let radius_sq = _mm512_loadu_ps(lanes.radius_sq.as_ptr());
    let [base, per_dx, per_dy, other] = lanes.tangent.each_ref().map(|field| _mm512_loadu_ps(field.as_ptr()));
    let floor_scale = _mm512_loadu_ps(lanes.floor_scale.as_ptr());
    let floor_rounding = _mm512_set1_ps(super::RISE_FLOOR_ROUNDING);
    let (min_step, floor_slack) = (frame.min_plane_step, lanes.floor_slack);
    let step = frame.plane_step;
    let (width, height) = (frame.gbuffer.width as i32, frame.gbuffer.height as i32);
    let lane_ids = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let columns = _mm512_add_epi32(_mm512_set1_epi32(group.column), _mm512_slli_epi32::<2>(lane_ids));
    // SAFETY: the group's base lies inside the split layout.
    let depths = unsafe { split_depth.as_ptr().add(group.split_base) };
    let units_per_pixel = _mm512_set1_ps(1.0 / frame.pixel_scale);
    let run_link = _mm512_set1_ps(RUN_LINK);
    let depth_ratio = _mm512_set1_ps(frame.params.depth_ratio);
    let epsilon_sq = _mm512_set1_ps(TANGENT_EPSILON_SQ);
    let zero = _mm512_setzero_ps();
    let infinity = _mm512_set1_ps(f32::INFINITY);
    let sign_mask = _mm512_set1_epi32(i32::MIN);
    let negate = |v: __m512| _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(v), sign_mask));
    let mut taps = 0u64;
    let mut sample_depth = [const { MaybeUninit::<__m512>::uninit() }; MAX_PLANNED];
    let mut run_depth = [const { MaybeUninit::<__m512>::uninit() }; MAX_PLANNED];
    let mut live_bits = [0u16; MAX_PLANNED];
    let mut starts = [0u16; MAX_PLANNED];
    let mut above_bits = [0u16; MAX_PLANNED];
    for (d, scales) in scales.iter().enumerate() {
        let scale = _mm512_loadu_ps(scales.as_ptr());
        let marched = group.active & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(scale, zero);
        if marched == 0 {
            masks[d] = [0; GROUP];
            continue;
        }
        // SAFETY: the table holds `planned` row taps per direction.
        let row_taps = unsafe { table.row_taps.get_unchecked(d * planned..(d + 1) * planned) };
        let sample_at = |tap: &super::RowTap, depth: __m512| {
            let coords_x = _mm512_add_ps(plane_x, _mm512_set1_ps(tap.dx as f32 * step.x));
            let coords_y = _mm512_set1_ps(lanes.plane_y + tap.dy as f32 * step.y);
            let front = if PERSPECTIVE {
                [
                    _mm512_mul_ps(coords_x, depth),
                    _mm512_mul_ps(coords_y, depth),
                    negate(depth),
                ]
            } else {
                [coords_x, coords_y, negate(depth)]
            };
            (front, sub3_16(front, position))
        };
        // `TangentPlane::rise` lane-wise, the same operations in the same order.
        let rise_at = |tap: &super::RowTap, depth: __m512| {
            let along = _mm512_add_ps(
                _mm512_add_ps(base, _mm512_mul_ps(_mm512_set1_ps(tap.dx_f), per_dx)),
                _mm512_mul_ps(_mm512_set1_ps(tap.dy_f), per_dy),
            );
            if PERSPECTIVE {
                _mm512_sub_ps(_mm512_mul_ps(depth, along), other)
            } else {
                _mm512_sub_ps(along, _mm512_mul_ps(other, depth))
            }
        };
        // The `covered` lanes whose sample at `offset`, `rise` above its tangent plane, lies
        // above that plane: `Frame::sector_mask`'s exact test.
        let above_plane = |covered: __mmask16, rise: __m512, offset: [__m512; 3]| {
            covered
                & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(rise, zero)
                & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(
                    _mm512_mul_ps(rise, rise),
                    _mm512_mul_ps(epsilon_sq, dot3_16(offset, offset)),
                )
        };
        // Pass 0: the depths (see `lanes`), and whether any sample may rise (`RiseFloor`'s
        // bound, as in `group_masks_avx2`).
        let mut alive = marched;
        let mut any_above: __mmask16 = 0;
        for (j, tap) in row_taps.iter().enumerate() {
            if group.bounded {
                alive &= lanes_inside(group, columns, tap, width, height);
            }
            // Samples that round to the centre pixel are padding, not taps.
            let live = alive & (tap.live as u16 * 0x0101);
            taps += live.count_ones() as u64;
            live_bits[j] = live;
            // SAFETY: the loaded lanes' samples are inside the image (interior pixels, or lanes
            // still alive); the other lanes load nothing.
            let depth = unsafe {
                _mm512_mask_loadu_ps(
                    infinity,
                    live,
                    depths.offset(*tap.split_delta.get_unchecked(group.residue) as isize),
                )
            };
            sample_depth[j].write(depth);
            let rise = rise_at(tap, depth);
            let lateral = min_step * tap.distance_px - floor_slack;
            any_above |= if PERSPECTIVE {
                // Lanes without a sample (depth +inf) compare with +inf or NaN: never above.
                let bound = _mm512_mul_ps(_mm512_mul_ps(depth, floor_scale), _mm512_set1_ps(lateral.max(0.0)));
                _mm512_cmp_ps_mask::<_CMP_GT_OQ>(rise, bound)
            } else {
                let depth_rounding = _mm512_mul_ps(floor_rounding, _mm512_abs_ps(depth));
                let lateral = _mm512_max_ps(_mm512_sub_ps(_mm512_set1_ps(lateral), depth_rounding), zero);
                let covered = live & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(depth), infinity);
                covered & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(rise, _mm512_mul_ps(floor_scale, lateral))
            };
        }
        if any_above == 0 {
            masks[d] = [0; GROUP];
            continue;
        }
        // Pass 1: runs.
        let mut in_run: __mmask16 = 0;
        let mut has_above: __mmask16 = 0;
        let mut last = [zero; 3];
        let mut first_spacing = zero;
        let mut above_first = [zero; 3];
        let mut above_last = [zero; 3];
        let mut thickness = zero;
        for (j, tap) in row_taps.iter().enumerate() {
            let live = live_bits[j];
            (starts[j], above_bits[j]) = (0, 0);
            if live != 0 {
                // SAFETY: written for every `j < planned` by pass 0.
                let depth = unsafe { sample_depth[j].assume_init() };
                let finite = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(depth), infinity);
                let covered = live & finite;
                let uncovered = live & !covered;
                let (_, offset) = sample_at(tap, depth);
                let lateral = if PERSPECTIVE { depth } else { _mm512_set1_ps(1.0) };
                let spacing = _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(tap.step_px), lateral), units_per_pixel);
                let link = _mm512_mul_ps(run_link, spacing);
                let gap = sub3_16(offset, last);
                let linked = in_run & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(dot3_16(gap, gap), _mm512_mul_ps(link, link));
                let new_run = covered & !linked;
                last = select3_16(covered, offset, last);
                first_spacing = _mm512_mask_mov_ps(first_spacing, new_run, spacing);
                has_above &= !new_run;
                in_run = (in_run & !uncovered) | covered;
                starts[j] = new_run | uncovered;
                let above = above_plane(covered, rise_at(tap, depth), offset);
                if above != 0 {
                    above_first = select3_16(above & !has_above, offset, above_first);
                    above_last = select3_16(above, offset, above_last);
                    has_above |= above;
                    let extent = sub3_16(above_last, above_first);
                    let length = _mm512_sqrt_ps(dot3_16(extent, extent));
                    thickness = _mm512_mask_mov_ps(
                        thickness,
                        above,
                        _mm512_mul_ps(depth_ratio, _mm512_max_ps(length, first_spacing)),
                    );
                }
                above_bits[j] = above;
            }
            run_depth[j].write(thickness);
        }
        // Pass 2: segments, last sample first.
        let mut mask = _mm512_setzero_si512();
        let mut carried = zero;
        for (j, tap) in row_taps.iter().enumerate().rev() {
            let run_ends = if j + 1 == planned { 0xffff } else { starts[j + 1] };
            // SAFETY: written for every `j < planned` by passes 0 and 1.
            let (run_depth, depth) = unsafe { (run_depth[j].assume_init(), sample_depth[j].assume_init()) };
            carried = _mm512_mask_mov_ps(carried, run_ends, run_depth);
            let above = above_bits[j];
            if above == 0 {
                continue;
            }
            let (front, offset) = sample_at(tap, depth);
            let line = if PERSPECTIVE {
                let inverse_length = _mm512_div_ps(_mm512_set1_ps(1.0), _mm512_sqrt_ps(dot3_16(front, front)));
                [
                    _mm512_mul_ps(front[0], inverse_length),
                    _mm512_mul_ps(front[1], inverse_length),
                    _mm512_mul_ps(front[2], inverse_length),
                ]
            } else {
                [zero, zero, _mm512_set1_ps(-1.0)]
            };
            let along = dot3_16(line, offset);
            let discriminant = _mm512_sub_ps(
                _mm512_mul_ps(along, along),
                _mm512_sub_ps(dot3_16(offset, offset), radius_sq),
            );
            let mut hides = above & _mm512_cmp_ps_mask::<_CMP_NLT_UQ>(discriminant, zero);
            let root = _mm512_sqrt_ps(discriminant);
            let toward = negate(along);
            let near = _mm512_max_ps(_mm512_sub_ps(toward, root), zero);
            let far = _mm512_min_ps(_mm512_add_ps(toward, root), carried);
            hides &= _mm512_cmp_ps_mask::<_CMP_NGE_UQ>(near, far);
            let first = add_scaled3_16(offset, line, near);
            let last = add_scaled3_16(offset, line, far);
            let (first_sq, last_sq) = (dot3_16(first, first), dot3_16(last, last));
            let first_rise = dot3_16(first, normal);
            let first_above = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(first_rise, zero)
                & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(
                    _mm512_mul_ps(first_rise, first_rise),
                    _mm512_mul_ps(epsilon_sq, first_sq),
                );
            hides &= first_above | _mm512_cmp_ps_mask::<_CMP_NGT_UQ>(near, zero);
            hides &= _mm512_cmp_ps_mask::<_CMP_NLE_UQ>(last_sq, zero);
            if hides == 0 {
                continue;
            }
            let first_cos = _mm512_div_ps(dot3_16(first, view), _mm512_sqrt_ps(first_sq));
            let last_cos = _mm512_div_ps(dot3_16(last, view), _mm512_sqrt_ps(last_sq));
            let from = sector_16(_mm512_max_ps(first_cos, last_cos), scale);
            let to = sector_16(_mm512_min_ps(first_cos, last_cos), scale);
            let bits = _mm512_andnot_si512(sectors_below_16(from), sectors_below_16(to));
            mask = _mm512_mask_or_epi32(mask, hides, mask, bits);
        }
        _mm512_storeu_si512(masks[d].as_mut_ptr() as *mut __m512i, mask);
    }
    taps
}

/// [`group_masks`] for the eight lanes `8 half ..` of a group, with AVX2: the same per-lane
/// operations in the same order (`masks[d][8 half + l]`), lane sets as bytes instead of
/// AVX-512's mask registers, masked loads of the split-layout depths. `BOUNDED` is
/// `group.bounded`, a parameter so that interior groups' samples carry no bounds test.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn group_masks_avx2<const PERSPECTIVE: bool, const BOUNDED: bool>(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    scales: &[[f32; GROUP]],
    masks: &mut [[u32; GROUP]; MAX_DIRECTIONS],
    half: usize,
) -> u64 {
    let first_lane = LANES * half;
    let active = (group.active >> first_lane) as u8;
    if active == 0 {
        return 0;
    }
    let table = group.table;
    let planned = table.planned as usize;
    // Checked once here rather than at every sample (the per-sample arrays hold MAX_PLANNED).
    assert!(planned <= MAX_PLANNED);
    // SAFETY (the loads of this block): each row of `lanes` holds 16 values, 8 from `first_lane`.
    let load = |values: &[f32; GROUP]| unsafe { _mm256_loadu_ps(values.as_ptr().add(first_lane)) };
    let load3 = |v: &[[f32; GROUP]; 3]| v.each_ref().map(load);
    let (position, normal, view) = (load3(&lanes.position), load3(&lanes.normal), load3(&lanes.view));
    let plane_x = load(&lanes.plane_x);
    let radius_sq = load(&lanes.radius_sq);
    let [base, per_dx, per_dy, other] = lanes.tangent.each_ref().map(load);
    let tangent = TangentLanes {
        base,
        per_dx,
        per_dy,
        other,
    };
    let floor_scale = load(&lanes.floor_scale);
    let floor_rounding = _mm256_set1_ps(super::RISE_FLOOR_ROUNDING);
    let (min_step, floor_slack) = (frame.min_plane_step, lanes.floor_slack);
    let step = frame.plane_step;
    let (width, height) = (frame.gbuffer.width as i32, frame.gbuffer.height as i32);
    let lane_ids = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let columns = _mm256_add_epi32(
        _mm256_set1_epi32(group.column + 4 * first_lane as i32),
        _mm256_slli_epi32::<2>(lane_ids),
    );
    // SAFETY: the group's base lies inside the split layout.
    let depths = unsafe { split_depth.as_ptr().add(group.split_base + first_lane) };
    let units_per_pixel = _mm256_set1_ps(1.0 / frame.pixel_scale);
    let run_link = _mm256_set1_ps(RUN_LINK);
    let depth_ratio = _mm256_set1_ps(frame.params.depth_ratio);
    let zero = _mm256_setzero_ps();
    let infinity = _mm256_set1_ps(f32::INFINITY);
    let sign_mask = _mm256_set1_ps(-0.0);
    let mut taps = 0u64;
    let mut sample_depth = [const { MaybeUninit::<__m256>::uninit() }; MAX_PLANNED];
    let mut run_depth = [const { MaybeUninit::<__m256>::uninit() }; MAX_PLANNED];
    let mut live_bits = [0u8; MAX_PLANNED];
    let mut starts = [0u8; MAX_PLANNED];
    let mut above_bits = [0u8; MAX_PLANNED];
    for (d, scales) in scales.iter().enumerate() {
        let scale = load(scales);
        let marched = active & _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(scale, zero)) as u8;
        if marched == 0 {
            masks[d][first_lane..first_lane + LANES].fill(0);
            continue;
        }
        // SAFETY: the table holds `planned` row taps per direction.
        let row_taps = unsafe { table.row_taps.get_unchecked(d * planned..(d + 1) * planned) };
        let sample_at = |tap: &super::RowTap, depth: __m256| {
            let coords_x = _mm256_add_ps(plane_x, _mm256_set1_ps(tap.dx as f32 * step.x));
            let coords_y = _mm256_set1_ps(lanes.plane_y + tap.dy as f32 * step.y);
            let depth_z = _mm256_xor_ps(depth, sign_mask);
            let front = if PERSPECTIVE {
                [_mm256_mul_ps(coords_x, depth), _mm256_mul_ps(coords_y, depth), depth_z]
            } else {
                [coords_x, coords_y, depth_z]
            };
            (front, sub3(front, position))
        };
        // The depths of the samples at `tap`, eight entries from the lanes' own (in the layout).
        let depth_of = |tap: &super::RowTap| {
            // SAFETY: `residue < 4`; where the entries lie, see the loads below.
            unsafe { depths.offset(*tap.split_delta.get_unchecked(group.residue) as isize) }
        };
        let rise_at = |tap: &super::RowTap, depth: __m256| {
            tangent.rise::<PERSPECTIVE>(_mm256_set1_ps(tap.dx_f), _mm256_set1_ps(tap.dy_f), depth)
        };
        // Pass 0: the depths, and whether any sample may rise above its lane's tangent plane:
        // most directions of most pixels have none (on a smooth surface nothing rises,
        // BENCHMARKS.md), and then the mask is empty and passes 1 and 2 can be skipped. The test
        // is `RiseFloor`'s bound, which every sample that the exact test passes also passes: the
        // exact test needs the offset and its length, the bound one product more than the rise.
        let mut alive = marched;
        // Per lane, minus the taps taken (a live lane's mask is -1), and the lanes where any
        // sample rises: kept in vectors, reduced once per direction.
        let mut lane_taps = _mm256_setzero_si256();
        let mut any_above = zero;
        // An interior group keeps no per-sample lane sets or depths: every marched lane takes
        // every sample but the padding, passes 1 and 2 load the depths again, and the lanes not
        // marched get an infinite bound (+inf or NaN), which no rise passes; as does padding
        // (`RowTap::distance_px`).
        let floor_scale = if BOUNDED {
            floor_scale
        } else {
            _mm256_blendv_ps(infinity, floor_scale, lanes_of(marched))
        };
        for (j, tap) in row_taps.iter().enumerate() {
            // SAFETY: in a bounded group, the lanes whose samples are inside the image (lanes
            // still alive) are loaded. In an interior one every active lane's sample is inside,
            // and the eight entries lie within 7 of one of them: inside the layout's padding.
            let depth = if BOUNDED {
                alive &= super::split::lanes_inside_avx2(group, columns, tap, width, height);
                // Samples that round to the centre pixel are padding, not taps.
                let live = alive & tap.live;
                live_bits[j] = live;
                let live_lanes = _mm256_castps_si256(lanes_of(live));
                let loaded = unsafe { _mm256_maskload_ps(depth_of(tap), live_lanes) };
                lane_taps = _mm256_add_epi32(lane_taps, live_lanes);
                let depth = _mm256_blendv_ps(infinity, loaded, _mm256_castsi256_ps(live_lanes));
                sample_depth[j].write(depth);
                depth
            } else {
                unsafe { _mm256_loadu_ps(depth_of(tap)) }
            };
            let rise = rise_at(tap, depth);
            let lateral = min_step * tap.distance_px - floor_slack;
            let may_rise = if PERSPECTIVE {
                // Lanes without a sample (depth +inf) compare with +inf or NaN: never above.
                let bound = _mm256_mul_ps(_mm256_mul_ps(depth, floor_scale), _mm256_set1_ps(lateral.max(0.0)));
                _mm256_cmp_ps::<_CMP_GT_OQ>(rise, bound)
            } else {
                let depth_rounding = _mm256_mul_ps(floor_rounding, _mm256_andnot_ps(sign_mask, depth));
                let lateral = _mm256_max_ps(_mm256_sub_ps(_mm256_set1_ps(lateral), depth_rounding), zero);
                let bound = _mm256_mul_ps(floor_scale, lateral);
                // Uncovered samples (depth +inf) have bound 0 and a rise of -inf where the normal
                // faces the eye, else +inf: a pass that the exact test does not follow, but the
                // bound only has to pass what that test passes.
                _mm256_cmp_ps::<_CMP_GT_OQ>(rise, bound)
            };
            any_above = _mm256_or_ps(any_above, may_rise);
        }
        taps += if BOUNDED {
            lane_sum(lane_taps).unsigned_abs() as u64
        } else {
            // SAFETY: one count per direction.
            u64::from(marched.count_ones() * unsafe { *table.row_live_taps.get_unchecked(d) })
        };
        if _mm256_movemask_ps(any_above) == 0 {
            masks[d][first_lane..first_lane + LANES].fill(0);
            continue;
        }
        // The lanes of `marched` that take the sample at `tap` and its depth, +inf elsewhere:
        // kept by pass 0 where the group is bounded, else rebuilt.
        let sample = |j: usize, tap: &super::RowTap| {
            if BOUNDED {
                // SAFETY: written for every `j < planned` by pass 0.
                (live_bits[j], unsafe { sample_depth[j].assume_init() })
            } else {
                let live = marched & tap.live;
                // SAFETY: as in pass 0.
                let loaded = unsafe { _mm256_loadu_ps(depth_of(tap)) };
                (live, _mm256_blendv_ps(infinity, loaded, lanes_of(live)))
            }
        };
        // Pass 1: runs.
        let pass = RunPass {
            units_per_pixel,
            run_link,
            depth_ratio,
        };
        let mut runs = Runs::new();
        for (j, tap) in row_taps.iter().enumerate() {
            (starts[j], above_bits[j]) = (0, 0);
            let (live, depth) = sample(j, tap);
            if live != 0 {
                let live = lanes_of(live);
                let (_, offset) = sample_at(tap, depth);
                let step_px = _mm256_set1_ps(tap.step_px);
                let rise = rise_at(tap, depth);
                (starts[j], above_bits[j]) = runs.step::<PERSPECTIVE>(&pass, live, depth, offset, rise, step_px);
            }
            run_depth[j].write(runs.thickness);
        }
        // Pass 2: segments, last sample first.
        let segment = Segment {
            normal,
            view,
            radius_sq,
            scale,
        };
        let mut mask = _mm256_setzero_si256();
        let mut carried = zero;
        for (j, tap) in row_taps.iter().enumerate().rev() {
            let run_ends = if j + 1 == planned { 0xff } else { starts[j + 1] };
            // SAFETY: written for every `j < planned` by pass 1.
            let run_depth = unsafe { run_depth[j].assume_init() };
            carried = _mm256_blendv_ps(carried, run_depth, lanes_of(run_ends));
            if above_bits[j] == 0 {
                continue;
            }
            let (_, depth) = sample(j, tap);
            let (front, offset) = sample_at(tap, depth);
            mask = _mm256_or_si256(
                mask,
                segment.sectors::<PERSPECTIVE>(front, offset, lanes_of(above_bits[j]), carried),
            );
        }
        // SAFETY: the eight entries from `first_lane` lie inside the row of 16.
        unsafe { _mm256_storeu_si256(masks[d].as_mut_ptr().add(first_lane) as *mut __m256i, mask) };
    }
    taps
}
