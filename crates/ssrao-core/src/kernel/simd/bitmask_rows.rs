//! The bitmask's row path: the sixteen pixels of a row group ([`Group`]), one direction at a
//! time, in sixteen AVX-512 lanes ([`group_masks`]) or as two halves of eight AVX2 lanes
//! ([`group_masks_avx2`]), each lane marching its own occluder runs with the passes of
//! [`bitmask`](super::bitmask), its samples loaded contiguously from the depths in the split
//! layout (instead of eight scalar loads per sample: twice as fast on an AVX2-only CPU,
//! BENCHMARKS.md); half-slices and their integrals sixteen pixels at a time. The masks, and so
//! the visibilities, are the specification's bit for bit.

use crate::kernel::frame::Frame;
use crate::kernel::simd::bitmask::RISE_FLOOR_ROUNDING;
use crate::kernel::simd::bitmask::{RunPass, Runs, Segment, TangentLanes, MAX_PLANNED};
use crate::kernel::simd::lanes::{add_scaled3_16, dot3, dot3_16, lane_sum, lanes_of, select3_16, sub3, sub3_16};
use crate::kernel::simd::rows::{lanes_inside, lanes_inside_avx2, Group, HorizonLanes, GROUP, MAX_DIRECTIONS};
use crate::kernel::spec::bitmask::RUN_LINK;
use crate::kernel::spec::march::TANGENT_EPSILON_SQ;
use crate::kernel::spec::slice::{occluded_lanes, HalfSlice, ACOS_POLY, BITMASK_SECTORS};
use crate::kernel::taps::RowTap;
use crate::kernel::taps::LANES;
use crate::kernel::SimdLevel;
use std::arch::x86_64::*;
use std::mem::MaybeUninit;

/// [`HalfSlice::lane`](crate::kernel::spec::slice::HalfSlice) for eight lanes, field by field.
pub(crate) struct SliceLanes {
    /// The lanes whose slice has weight (a mask).
    pub(crate) weighted: __m256,
    pub(crate) normal_on_view: __m256,
    pub(crate) normal_on_ortho: __m256,
    pub(crate) gamma: __m256,
    pub(crate) limit_cos: __m256,
    pub(crate) sector_scale: __m256,
    pub(crate) open: __m256,
}

/// [`HalfSlice::lane`](crate::kernel::spec::slice::HalfSlice) for the eight lanes `first_lane ..` (0 or 8) of a
/// group in direction `dir`, from the same operations in the same order (so the same bits;
/// `acos_poly` included): the scalar loop would not vectorise (its branches).
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn half_slice_lanes(dir: glam::Vec2, lanes: &HorizonLanes, first_lane: usize) -> SliceLanes {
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
    let mut poly = _mm256_set1_ps(ACOS_POLY[0]);
    for coefficient in &ACOS_POLY[1..] {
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
        _mm256_div_ps(_mm256_set1_ps(BITMASK_SECTORS as f32), span),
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
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn group_half_slices(dir: glam::Vec2, lanes: &HorizonLanes) -> ([HalfSlice; GROUP], [f32; GROUP]) {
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

/// The visibility-bitmask estimator for the 16 pixels of a row group (the row path,
/// [`rows`](super::rows)): per direction, each lane (pixel) marches its runs with the lane
/// march's two passes, its samples loaded contiguously from the depths in the split layout;
/// half-slices and their integrals sixteen pixels at a time. Returns each lane's visibility
/// ([`Frame::bitmask_visibility`](crate::kernel::frame::Frame)'s value, same bits) and the taps taken. The
/// march runs at `frame.simd`: AVX-512, or AVX2 below it.
///
/// # Safety
/// The CPU must support AVX2, and AVX-512F where `frame.simd` is that level; every active lane's
/// pixel must be covered and, unless the group is bounded, at least the table's reach from every
/// image edge; the table must plan at most [`MAX_PLANNED`] samples and have at most
/// [`MAX_DIRECTIONS`] directions.
pub(crate) unsafe fn group_visibility(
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

#[target_feature(enable = "avx512f,popcnt")]
pub(crate) unsafe fn group_visibility_avx512(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
) -> ([f32; GROUP], u64) {
    // SAFETY: forwarded from the caller.
    unsafe { group_visibility_in::<true>(frame, split_depth, group, lanes) }
}

#[target_feature(enable = "avx2")]
pub(crate) unsafe fn group_visibility_avx2(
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
#[inline(always)]
pub(crate) unsafe fn group_visibility_in<const WIDE: bool>(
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

/// [`sector`](crate::kernel::simd::bitmask::sector), 16 lanes.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn sector_16(cos_theta: __m512, scale: __m512) -> __m512i {
    let boundary = _mm512_add_ps(
        _mm512_mul_ps(_mm512_sub_ps(_mm512_set1_ps(1.0), cos_theta), scale),
        _mm512_set1_ps(0.5),
    );
    let clamped = _mm512_min_ps(
        _mm512_max_ps(boundary, _mm512_setzero_ps()),
        _mm512_set1_ps(BITMASK_SECTORS as f32 + 0.5),
    );
    _mm512_cvttps_epi32(clamped)
}

/// [`sectors_below`](crate::kernel::simd::bitmask::sectors_below), 16 lanes.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn sectors_below_16(count: __m512i) -> __m512i {
    let one = _mm512_set1_epi32(1);
    _mm512_sub_epi32(_mm512_sllv_epi32(one, count), one)
}

/// The lane march's two passes with the 16 pixels of a group in lanes, one direction at a time:
/// `masks[d][lane]` for every direction with `scales[d]` (0 for a lane not marched).
#[target_feature(enable = "avx512f,popcnt")]
pub(crate) unsafe fn group_masks<const PERSPECTIVE: bool>(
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
    // SAFETY (the loads of this block): each row of `lanes` holds 16 values, one vector.
    let load = |row: &[f32; GROUP]| unsafe { _mm512_loadu_ps(row.as_ptr()) };
    let load3 = |v: &[[f32; GROUP]; 3]| v.each_ref().map(load);
    let (position, normal, view) = (load3(&lanes.position), load3(&lanes.normal), load3(&lanes.view));
    let plane_x = load(&lanes.plane_x);
    let radius_sq = load(&lanes.radius_sq);
    let [base, per_dx, per_dy, other] = lanes.tangent.each_ref().map(load);
    let floor_scale = load(&lanes.floor_scale);
    let floor_rounding = _mm512_set1_ps(RISE_FLOOR_ROUNDING);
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
        let scale = load(scales);
        let marched = group.active & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(scale, zero);
        if marched == 0 {
            masks[d] = [0; GROUP];
            continue;
        }
        // SAFETY: the table holds `planned` row taps per direction.
        let row_taps = unsafe { table.row_taps.get_unchecked(d * planned..(d + 1) * planned) };
        let sample_at = |tap: &RowTap, depth: __m512| {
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
        let rise_at = |tap: &RowTap, depth: __m512| {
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
        // SAFETY: each row of `masks` holds 16 masks, one vector.
        unsafe { _mm512_storeu_si512(masks[d].as_mut_ptr() as *mut __m512i, mask) };
    }
    taps
}

/// [`group_masks`] for the eight lanes `8 half ..` of a group, with AVX2: the same per-lane
/// operations in the same order (`masks[d][8 half + l]`), lane sets as bytes instead of
/// AVX-512's mask registers, masked loads of the split-layout depths. `BOUNDED` is
/// `group.bounded`, a parameter so that interior groups' samples carry no bounds test.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn group_masks_avx2<const PERSPECTIVE: bool, const BOUNDED: bool>(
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
    let floor_rounding = _mm256_set1_ps(RISE_FLOOR_ROUNDING);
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
        let sample_at = |tap: &RowTap, depth: __m256| {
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
        let depth_of = |tap: &RowTap| {
            // SAFETY: `residue < 4`; where the entries lie, see the loads below.
            unsafe { depths.offset(*tap.split_delta.get_unchecked(group.residue) as isize) }
        };
        let rise_at = |tap: &RowTap, depth: __m256| {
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
                alive &= lanes_inside_avx2(group, columns, tap, width, height);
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
        let sample = |j: usize, tap: &RowTap| {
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
