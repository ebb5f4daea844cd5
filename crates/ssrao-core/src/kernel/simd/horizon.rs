//! The SIMD paths of the horizon integral, each the bit-for-bit twin of
//! [`Frame::scalar_horizon`](crate::kernel::frame::Frame): per pixel with AVX2
//! ([`horizons_avx2`], eight directions in eight lanes) or AVX-512 ([`horizons_avx512`], eight
//! directions at two consecutive sample indices per vector, positions reconstructed from one
//! 16-wide depth gather), and by row groups ([`horizon_group`]: per tap, one contiguous load of
//! sixteen pixels' samples from the split layout). A horizon is a maximum, which needs no
//! ordering: each lane only has to run the scalar path's operations per sample
//! ([`sample_key`], [`sample_key_avx2`]).

use crate::kernel::frame::Frame;
use crate::kernel::simd::lanes::{dot3, lanes_of, load_lanes, splat3};
use crate::kernel::simd::rows::{lanes_inside, lanes_inside_avx2, Group, HorizonLanes, GROUP};
use crate::kernel::spec::march::{VisibilityMarch, TANGENT_EPSILON_SQ};
use crate::kernel::spec::slice::half_slice;
use crate::kernel::taps::LANES;
use crate::kernel::{AoStats, SimdLevel};
use glam::Vec3;

/// The horizon integral of the shaded point of `march`, pixel `(x, y)`, at `frame.simd`: the
/// specification's [`Frame::horizon_visibility_with`](crate::kernel::frame::Frame) with the
/// horizons of an interior pixel from [`horizons_avx2`] or [`horizons_avx512`], of a pixel near
/// the edges from [`bounded_horizons`] (AVX-512) or the specification, and the slice integrals
/// compiled for AVX2. The same bits as [`Frame::horizon_integral`](crate::kernel::frame::Frame).
///
/// # Safety
/// `frame.simd` must be AVX2 or AVX-512 and at most what the CPU has; `march.shaded` must be
/// pixel `(x, y)`.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn horizon_integral(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    x: i32,
    y: i32,
    stats: &mut AoStats,
) -> f32 {
    let table = march.table;
    frame.horizon_visibility_with(march, x, y, |horizons| {
        let interior = frame.is_interior(table, x as u32, y as u32);
        if !interior && frame.simd == SimdLevel::Avx512 {
            // SAFETY: the CPU has AVX-512 and `march.shaded` is pixel (x, y).
            stats.taps += unsafe { bounded_horizons(frame, march, x, y, horizons) };
        } else if interior {
            stats.taps += table.tap_count;
            // SAFETY: the CPU has the frame's level and the pixel is at least `reach` pixels
            // from every edge, so every sample index of the table is a valid pixel.
            unsafe {
                if frame.simd == SimdLevel::Avx512 {
                    horizons_avx512(frame, march, horizons);
                } else {
                    horizons_avx2(frame, march, horizons);
                }
            }
        } else {
            for (d, horizon) in horizons.iter_mut().enumerate() {
                *horizon = frame.scalar_horizon(march, d, x, y, stats);
            }
        }
    })
}

/// The horizons of every direction of `march.table` for an interior pixel, 8 directions per
/// vector: [`Frame::scalar_horizon`]'s arithmetic lane-wise, in the same order (the maximum
/// does not depend on the order of the samples).
///
/// # Safety
/// `available()` must be true and every `shaded.index + delta` of the table must be a valid
/// pixel index of the G-buffer.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn horizons_avx2(frame: &Frame<'_>, march: &VisibilityMarch<'_>, out: &mut [f32]) {
    if frame.camera.is_perspective() {
        unsafe { horizons_avx2_in::<true>(frame, march, out) }
    } else {
        unsafe { horizons_avx2_in::<false>(frame, march, out) }
    }
}

#[target_feature(enable = "avx2")]
unsafe fn horizons_avx2_in<const PERSPECTIVE: bool>(frame: &Frame<'_>, march: &VisibilityMarch<'_>, out: &mut [f32]) {
    use std::arch::x86_64::*;
    let (shaded, table) = (march.shaded, march.table);
    let planned = table.planned as usize;
    let depths = frame.gbuffer.depth.as_ptr();
    let base = _mm256_set1_epi32(shaded.index as i32);
    let (plane_x, plane_y) = (_mm256_set1_ps(march.plane.x), _mm256_set1_ps(march.plane.y));
    let (step_x, step_y) = (_mm256_set1_ps(frame.plane_step.x), _mm256_set1_ps(frame.plane_step.y));
    let thick = if march.thickness_sq > 0.0 { -1 } else { 0 };
    let lanes = MarchLanes8 {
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
            let depth = unsafe { load_lanes(depths, index) };
            let coords_x = _mm256_add_ps(plane_x, _mm256_mul_ps(dx, step_x));
            let coords_y = _mm256_add_ps(plane_y, _mm256_mul_ps(dy, step_y));
            // The row path's per-sample arithmetic (background samples pass none of its tests).
            let (valid, key) = sample_key_avx2::<PERSPECTIVE>(&lanes, live, depth, coords_x, coords_y);
            horizon = _mm256_blendv_ps(horizon, _mm256_max_ps(horizon, key), valid);
        }
        // `VisibilityMarch::cosine`, lane-wise.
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

/// The horizons of the horizon integral for an interior pixel (see
/// [`Frame::scalar_horizon`](crate::kernel::frame::Frame)): 16 lanes hold 8 directions at two consecutive sample
/// indices, and the two halves are merged at the end by a maximum, which does not depend on the
/// order of the samples, so the result equals the scalar path's bit for bit.
///
/// # Safety
/// The CPU must support AVX-512F and every `shaded.index + delta` of the table must be a valid
/// pixel index of the G-buffer.
pub(crate) unsafe fn horizons_avx512(frame: &Frame<'_>, march: &VisibilityMarch<'_>, out: &mut [f32]) {
    // SAFETY: forwarded from the caller.
    unsafe {
        if frame.camera.is_perspective() {
            horizons_avx512_in::<true>(frame, march, None, out);
        } else {
            horizons_avx512_in::<false>(frame, march, None, out);
        }
    }
}

/// [`horizons_avx512`] for a pixel `(x, y)` whose samples may leave the image: each direction's march
/// ends at its first sample outside, as [`Frame::scalar_horizon`](crate::kernel::frame::Frame) does. Returns the
/// taps taken (samples inside the image up to there).
///
/// # Safety
/// The CPU must support AVX-512F and `march.shaded` must be pixel `(x, y)`.
pub(crate) unsafe fn bounded_horizons(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    x: i32,
    y: i32,
    out: &mut [f32],
) -> u64 {
    // SAFETY: forwarded from the caller.
    unsafe {
        if frame.camera.is_perspective() {
            horizons_avx512_in::<true>(frame, march, Some((x, y)), out)
        } else {
            horizons_avx512_in::<false>(frame, march, Some((x, y)), out)
        }
    }
}

#[target_feature(enable = "avx512f,popcnt")]
unsafe fn horizons_avx512_in<const PERSPECTIVE: bool>(
    frame: &Frame<'_>,
    march: &VisibilityMarch<'_>,
    bounds: Option<(i32, i32)>,
    out: &mut [f32],
) -> u64 {
    use std::arch::x86_64::*;
    let (shaded, table) = (march.shaded, march.table);
    let planned = table.planned as usize;
    let depths = frame.gbuffer.depth.as_ptr();
    let splat = |v: Vec3| [_mm512_set1_ps(v.x), _mm512_set1_ps(v.y), _mm512_set1_ps(v.z)];
    let base = _mm512_set1_epi32(shaded.index as i32);
    let lanes = MarchLanes {
        position: splat(shaded.position),
        normal: splat(shaded.normal),
        view: splat(march.view),
        radius_sq: _mm512_set1_ps(march.radius_sq),
        thickness_sq: _mm512_set1_ps(march.thickness_sq),
        line_scale: _mm512_set1_ps(march.line_scale),
        reach_sq: _mm512_set1_ps(march.reach_sq()),
        thick: if march.thickness_sq > 0.0 { 0xFFFF } else { 0 },
    };
    let (plane_x, plane_y) = (_mm512_set1_ps(march.plane.x), _mm512_set1_ps(march.plane.y));
    let (step_x, step_y) = (_mm512_set1_ps(frame.plane_step.x), _mm512_set1_ps(frame.plane_step.y));
    let zero = _mm512_setzero_ps();
    // Bounds of the sample offsets that stay inside the image: `-x <= dx < width - x`, likewise
    // for y (exact in floats: small integers).
    let (low_x, high_x, low_y, high_y) = match bounds {
        Some((x, y)) => (
            _mm512_set1_ps(-x as f32),
            _mm512_set1_ps((frame.gbuffer.width as i32 - x) as f32),
            _mm512_set1_ps(-y as f32),
            _mm512_set1_ps((frame.gbuffer.height as i32 - y) as f32),
        ),
        None => (zero, zero, zero, zero),
    };
    let mut taps = 0u64;
    for (chunk, out) in out.chunks_mut(LANES).enumerate() {
        let mut horizon = _mm512_set1_ps(-1.0);
        // The directions (bit d) whose march is still inside the image.
        let mut alive = 0xffu16;
        let first = chunk * planned * LANES;
        for j in (0..planned).step_by(2) {
            // Samples j and j + 1 are adjacent rows of the lane layout; an odd last one is half.
            let rows: __mmask16 = if j + 1 < planned { 0xffff } else { 0x00ff };
            let slot = first + j * LANES;
            // SAFETY: the masked rows lie inside the lane layout.
            let (delta, dx, dy) = unsafe {
                (
                    _mm512_maskz_loadu_epi32(rows, table.lane_delta.as_ptr().add(slot)),
                    _mm512_maskz_loadu_ps(rows, table.lane_dx.as_ptr().add(slot)),
                    _mm512_maskz_loadu_ps(rows, table.lane_dy.as_ptr().add(slot)),
                )
            };
            // Padding lanes and samples that round to the centre pixel have offset 0.
            let mut live = _mm512_mask_cmpneq_epi32_mask(rows, delta, _mm512_setzero_si512());
            if bounds.is_some() {
                let inside = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(dx, low_x)
                    & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(dx, high_x)
                    & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(dy, low_y)
                    & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(dy, high_y);
                // Sample j (low half), then j + 1 (high half): a direction stays alive while its
                // samples are inside.
                let alive_j = alive & inside;
                let alive_next = alive_j & (inside >> 8) & (rows >> 8);
                alive = if j + 1 < planned { alive_next } else { alive_j };
                live &= (alive_j & 0xff) | (alive_next << 8);
                taps += live.count_ones() as u64;
            }
            let index = _mm512_add_epi32(base, delta);
            // SAFETY: every live index is a valid pixel (interior pixel, see the caller).
            let depth = unsafe { _mm512_mask_i32gather_ps::<4>(zero, live, index, depths) };
            let coords_x = _mm512_add_ps(plane_x, _mm512_mul_ps(dx, step_x));
            let coords_y = _mm512_add_ps(plane_y, _mm512_mul_ps(dy, step_y));
            // SAFETY: AVX-512F is available (this function's features).
            let (valid, key) = unsafe { sample_key::<PERSPECTIVE>(&lanes, live, depth, coords_x, coords_y) };
            horizon = _mm512_mask_max_ps(horizon, valid, horizon, key);
        }
        // Merge the two sample indices of each direction.
        let horizon = _mm512_max_ps(horizon, _mm512_shuffle_f32x4::<0b01_00_11_10>(horizon, horizon));
        let mut values = [0f32; 2 * LANES];
        // SAFETY: AVX-512F is available; `values` holds exactly one 512-bit vector.
        unsafe { _mm512_storeu_ps(values.as_mut_ptr(), cosine(horizon)) };
        out.copy_from_slice(&values[..out.len()]);
    }
    taps
}

/// The shaded points of a horizon march, lane by lane (one point broadcast, or one per lane):
/// what [`VisibilityMarch`] holds per point.
pub(crate) struct MarchLanes {
    /// View-space position of the shaded point, by axis.
    pub position: [std::arch::x86_64::__m512; 3],
    /// Its unit normal, by axis.
    pub normal: [std::arch::x86_64::__m512; 3],
    /// Its unit vector towards the eye, by axis.
    pub view: [std::arch::x86_64::__m512; 3],
    /// The world radius squared.
    pub radius_sq: std::arch::x86_64::__m512,
    /// The thickness in world units squared.
    pub thickness_sq: std::arch::x86_64::__m512,
    /// `1 / depth` of the shaded point.
    pub line_scale: std::arch::x86_64::__m512,
    /// [`VisibilityMarch::reach_sq`].
    pub reach_sq: std::arch::x86_64::__m512,
    /// Lanes whose thickness is positive (the others have no line of sight behind the front).
    pub thick: u16,
}

/// [`VisibilityMarch::occluder`] and [`VisibilityMarch::key`] lane-wise, with the scalar path's
/// operations in its order: for the `live` lanes' samples of linear `depth` at view-plane
/// coordinates `coords` (see [`VisibilityMarch::sample_position`]), the lanes whose sample counts
/// (covered, occluding within the radius, above the tangent plane) and its horizon key.
///
/// # Safety
/// The CPU must support AVX-512F.
#[target_feature(enable = "avx512f,popcnt")]
#[inline]
pub(crate) unsafe fn sample_key<const PERSPECTIVE: bool>(
    lanes: &MarchLanes,
    live: u16,
    depth: std::arch::x86_64::__m512,
    coords_x: std::arch::x86_64::__m512,
    coords_y: std::arch::x86_64::__m512,
) -> (u16, std::arch::x86_64::__m512) {
    use std::arch::x86_64::*;
    // glam's scalar `Vec3::dot` order: `(a.x b.x + a.y b.y) + a.z b.z`.
    let dot3 = |a: [__m512; 3], b: [__m512; 3]| {
        _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(a[0], b[0]), _mm512_mul_ps(a[1], b[1])),
            _mm512_mul_ps(a[2], b[2]),
        )
    };
    let zero = _mm512_setzero_ps();
    let negate = |v: __m512| _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(v), _mm512_set1_epi32(i32::MIN)));
    let [px, py, pz] = lanes.position;
    let radius_sq = lanes.radius_sq;
    let (qx, qy) = if PERSPECTIVE {
        (_mm512_mul_ps(coords_x, depth), _mm512_mul_ps(coords_y, depth))
    } else {
        (coords_x, coords_y)
    };
    let qz = negate(depth);
    let mut offset = [_mm512_sub_ps(qx, px), _mm512_sub_ps(qy, py), _mm512_sub_ps(qz, pz)];
    let mut d2 = dot3(offset, offset);
    // `VisibilityMarch::occluder`, lane-wise: `inside` lanes are kept; only samples beyond the
    // radius but within reach may enter it behind their front surface. A background sample
    // (depth not finite, which the scalar path skips) has an infinite or NaN distance, so it
    // passes neither test: no separate coverage test is needed.
    let beyond = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(live & lanes.thick, d2, radius_sq)
        & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(d2, lanes.reach_sq);
    let mut inside = _mm512_mask_cmp_ps_mask::<_CMP_LE_OQ>(live, d2, radius_sq);
    if beyond != 0 {
        let line = if PERSPECTIVE {
            [
                _mm512_mul_ps(qx, lanes.line_scale),
                _mm512_mul_ps(qy, lanes.line_scale),
                _mm512_mul_ps(qz, lanes.line_scale),
            ]
        } else {
            [zero, zero, _mm512_set1_ps(-1.0)]
        };
        let line_sq = dot3(line, line);
        let along = dot3(line, offset);
        let discriminant = _mm512_sub_ps(
            _mm512_mul_ps(along, along),
            _mm512_mul_ps(line_sq, _mm512_sub_ps(d2, radius_sq)),
        );
        let entry = _mm512_sub_ps(negate(along), _mm512_sqrt_ps(_mm512_max_ps(discriminant, zero)));
        let enter = _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(beyond, along, zero)
            & _mm512_cmp_ps_mask::<_CMP_GE_OQ>(discriminant, zero)
            & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(_mm512_mul_ps(entry, entry), _mm512_mul_ps(lanes.thickness_sq, line_sq));
        for (component, line) in offset.iter_mut().zip(line) {
            let scaled = _mm512_add_ps(_mm512_mul_ps(*component, line_sq), _mm512_mul_ps(line, entry));
            *component = _mm512_mask_mov_ps(*component, enter, scaled);
        }
        d2 = _mm512_mask_mov_ps(d2, enter, _mm512_mul_ps(_mm512_mul_ps(line_sq, line_sq), radius_sq));
        inside |= enter;
    }
    let above = dot3(offset, lanes.normal);
    let toward_view = dot3(offset, lanes.view);
    let near = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(inside, d2, zero);
    let above_plane = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(near, above, zero);
    let valid = _mm512_mask_cmp_ps_mask::<_CMP_GT_OQ>(
        above_plane,
        _mm512_mul_ps(above, above),
        _mm512_mul_ps(_mm512_set1_ps(TANGENT_EPSILON_SQ), d2),
    );
    // `VisibilityMarch::key`.
    let key = _mm512_add_ps(
        _mm512_maskz_div_ps(valid, _mm512_mul_ps(toward_view, _mm512_abs_ps(toward_view)), d2),
        zero,
    );
    (valid, key)
}

/// [`VisibilityMarch::cosine`] lane-wise.
///
/// # Safety
/// The CPU must support AVX-512F.
#[target_feature(enable = "avx512f,popcnt")]
#[inline]
pub(crate) unsafe fn cosine(key: std::arch::x86_64::__m512) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    let zero = _mm512_setzero_ps();
    let magnitude = _mm512_sqrt_ps(_mm512_abs_ps(key));
    let negative = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(key, zero);
    _mm512_mask_sub_ps(magnitude, negative, zero, magnitude)
}

/// The horizon integral's horizons (cosines, -1 where none) of every active lane of `group`,
/// `horizons[d][lane]` for each direction `d` of its table, from the depths in the split layout:
/// per tap, one contiguous load of the 16 lanes' samples, then [`sample_key`],
/// the scalar path's arithmetic. Returns the taps taken.
///
/// # Safety
/// The CPU must support AVX-512F; every active lane's pixel must be covered and, unless the group
/// is bounded, at least the table's reach from every image edge; `horizons` must have an entry
/// per direction of the table.
pub(crate) unsafe fn horizon_group(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
) -> u64 {
    // SAFETY: forwarded from the caller.
    unsafe {
        if frame.camera.is_perspective() {
            horizon_group_avx512::<true>(frame, split_depth, group, lanes, horizons)
        } else {
            horizon_group_avx512::<false>(frame, split_depth, group, lanes, horizons)
        }
    }
}

#[target_feature(enable = "avx512f,popcnt")]
pub(crate) unsafe fn horizon_group_avx512<const PERSPECTIVE: bool>(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
) -> u64 {
    // SAFETY: the caller's contract (`# Safety` of `horizon_group`): the CPU has AVX-512F, every
    // active lane is a covered pixel whose taps (unless the group is bounded) lie inside the split
    // layout, and the arrays read and written hold 16 lanes per row.
    unsafe {
        use std::arch::x86_64::*;
        let table = group.table;
        let active = group.active;
        let planned = table.planned as usize;
        let load3 = |v: &[[f32; GROUP]; 3]| v.each_ref().map(|c| _mm512_loadu_ps(c.as_ptr()));
        let thickness_sq = _mm512_loadu_ps(lanes.thickness_sq.as_ptr());
        let march = MarchLanes {
            position: load3(&lanes.position),
            normal: load3(&lanes.normal),
            view: load3(&lanes.view),
            radius_sq: _mm512_loadu_ps(lanes.radius_sq.as_ptr()),
            thickness_sq,
            line_scale: _mm512_loadu_ps(lanes.line_scale.as_ptr()),
            reach_sq: _mm512_loadu_ps(lanes.reach_sq.as_ptr()),
            thick: active & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(thickness_sq, _mm512_setzero_ps()),
        };
        let plane_x = _mm512_loadu_ps(lanes.plane_x.as_ptr());
        let step = frame.plane_step;
        let (width, height) = (frame.gbuffer.width as i32, frame.gbuffer.height as i32);
        let lane_ids = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let columns = _mm512_add_epi32(_mm512_set1_epi32(group.column), _mm512_slli_epi32::<2>(lane_ids));
        let depths = split_depth.as_ptr().add(group.split_base);
        // Taps of a bounded group are counted as they are taken; an unbounded one takes them all.
        let mut taps = if group.bounded {
            0
        } else {
            table.tap_count * active.count_ones() as u64
        };
        for (d, out) in horizons.iter_mut().enumerate().take(table.ranges.len()) {
            let mut horizon = _mm512_set1_ps(-1.0);
            // The lanes whose ray is still inside the image.
            let mut alive = active;
            for tap in table.row_taps.get_unchecked(d * planned..(d + 1) * planned) {
                if group.bounded {
                    alive &= lanes_inside(group, columns, tap, width, height);
                    if alive == 0 {
                        break;
                    }
                }
                // Samples that round to the centre pixel are padding, not taps.
                if tap.inv_distance == 0.0 {
                    continue;
                }
                if group.bounded {
                    taps += alive.count_ones() as u64;
                }
                // SAFETY: the loaded lanes' samples are inside the image (interior pixels, or lanes
                // still alive); the other lanes load nothing.
                let depth = _mm512_maskz_loadu_ps(
                    alive,
                    depths.offset(*tap.split_delta.get_unchecked(group.residue) as isize),
                );
                // `VisibilityMarch::sample_position`'s coordinates, the tap's part computed once.
                let coords_x = _mm512_add_ps(plane_x, _mm512_set1_ps(tap.dx as f32 * step.x));
                let coords_y = _mm512_set1_ps(lanes.plane_y + tap.dy as f32 * step.y);
                let (valid, key) = sample_key::<PERSPECTIVE>(&march, alive, depth, coords_x, coords_y);
                horizon = _mm512_mask_max_ps(horizon, valid, horizon, key);
            }
            _mm512_storeu_ps(out.as_mut_ptr(), cosine(horizon));
        }
        taps
    }
}

/// [`horizon_group`] with AVX2: the group as two halves of eight lanes, the same per-lane
/// operations ([`sample_key_avx2`]); `horizons[d][lane]` for the active lanes.
///
/// # Safety
/// The CPU must support AVX2; otherwise as [`horizon_group`].
pub(crate) unsafe fn horizon_group_avx2(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
) -> u64 {
    // SAFETY: forwarded from the caller.
    (0..2)
        .map(|half| unsafe {
            if frame.camera.is_perspective() {
                horizon_half_avx2::<true>(frame, split_depth, group, lanes, horizons, half)
            } else {
                horizon_half_avx2::<false>(frame, split_depth, group, lanes, horizons, half)
            }
        })
        .sum()
}

/// What [`sample_key_avx2`] needs of eight shaded points, lane by lane (one point broadcast, or
/// one per lane): what [`VisibilityMarch`] holds per point.
pub(crate) struct MarchLanes8 {
    pub position: [std::arch::x86_64::__m256; 3],
    pub normal: [std::arch::x86_64::__m256; 3],
    pub view: [std::arch::x86_64::__m256; 3],
    pub radius_sq: std::arch::x86_64::__m256,
    pub thickness_sq: std::arch::x86_64::__m256,
    pub line_scale: std::arch::x86_64::__m256,
    pub reach_sq: std::arch::x86_64::__m256,
    /// Lanes whose thickness is positive, as a vector mask.
    pub thick: std::arch::x86_64::__m256,
}

/// The eight lanes `8 half ..` of [`horizon_group_avx2`].
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn horizon_half_avx2<const PERSPECTIVE: bool>(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
    half: usize,
) -> u64 {
    use std::arch::x86_64::*;
    const HALF: usize = 8;
    let first_lane = HALF * half;
    let active = (group.active >> first_lane) as u8;
    if active == 0 {
        return 0;
    }
    let table = group.table;
    let planned = table.planned as usize;
    // SAFETY (the loads of this block): each row of `lanes` holds 16 values, 8 from `first_lane`.
    let load = |values: &[f32; GROUP]| unsafe { _mm256_loadu_ps(values.as_ptr().add(first_lane)) };
    let load3 = |v: &[[f32; GROUP]; 3]| v.each_ref().map(load);
    let thickness_sq = load(&lanes.thickness_sq);
    let march = MarchLanes8 {
        position: load3(&lanes.position),
        normal: load3(&lanes.normal),
        view: load3(&lanes.view),
        radius_sq: load(&lanes.radius_sq),
        thickness_sq,
        line_scale: load(&lanes.line_scale),
        reach_sq: load(&lanes.reach_sq),
        thick: _mm256_and_ps(
            lanes_of(active),
            _mm256_cmp_ps::<_CMP_GT_OQ>(thickness_sq, _mm256_setzero_ps()),
        ),
    };
    let plane_x = load(&lanes.plane_x);
    let step = frame.plane_step;
    let (width, height) = (frame.gbuffer.width as i32, frame.gbuffer.height as i32);
    let columns = _mm256_add_epi32(
        _mm256_set1_epi32(group.column + 4 * first_lane as i32),
        _mm256_slli_epi32::<2>(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)),
    );
    // SAFETY: the group's base lies inside the split layout.
    let depths = unsafe { split_depth.as_ptr().add(group.split_base + first_lane) };
    // Taps of a bounded group are counted as they are taken; an unbounded one takes them all.
    let mut taps = if group.bounded {
        0
    } else {
        table.tap_count * active.count_ones() as u64
    };
    for (d, out) in horizons.iter_mut().enumerate().take(table.ranges.len()) {
        let mut horizon = _mm256_set1_ps(-1.0);
        // The lanes whose ray is still inside the image.
        let mut alive = active;
        // SAFETY: the table holds `planned` row taps per direction.
        for tap in unsafe { table.row_taps.get_unchecked(d * planned..(d + 1) * planned) } {
            if group.bounded {
                alive &= lanes_inside_avx2(group, columns, tap, width, height);
                if alive == 0 {
                    break;
                }
            }
            // Samples that round to the centre pixel are padding, not taps.
            if tap.inv_distance == 0.0 {
                continue;
            }
            if group.bounded {
                taps += alive.count_ones() as u64;
            }
            let live = lanes_of(alive);
            // SAFETY: a bounded group loads only the lanes whose samples are inside the image
            // (lanes still alive). In an unbounded one every active lane's sample is inside, and
            // the eight entries lie within 7 of one of them: inside the layout's padding. Lanes
            // not live are never used.
            let depth = unsafe {
                let sample_depths = depths.offset(*tap.split_delta.get_unchecked(group.residue) as isize);
                if group.bounded {
                    _mm256_maskload_ps(sample_depths, _mm256_castps_si256(live))
                } else {
                    _mm256_loadu_ps(sample_depths)
                }
            };
            // `VisibilityMarch::sample_position`'s coordinates, the tap's part computed once.
            let coords_x = _mm256_add_ps(plane_x, _mm256_set1_ps(tap.dx as f32 * step.x));
            let coords_y = _mm256_set1_ps(lanes.plane_y + tap.dy as f32 * step.y);
            let (valid, key) = sample_key_avx2::<PERSPECTIVE>(&march, live, depth, coords_x, coords_y);
            horizon = _mm256_blendv_ps(horizon, _mm256_max_ps(horizon, key), valid);
        }
        // `VisibilityMarch::cosine`, lane-wise.
        let magnitude = _mm256_sqrt_ps(_mm256_and_ps(
            horizon,
            _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)),
        ));
        let cosine = _mm256_blendv_ps(
            magnitude,
            _mm256_xor_ps(magnitude, _mm256_set1_ps(-0.0)),
            _mm256_cmp_ps::<_CMP_LT_OQ>(horizon, _mm256_setzero_ps()),
        );
        // SAFETY: the eight entries from `first_lane` lie inside the row of 16.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr().add(first_lane), cosine) };
    }
    taps
}

/// [`sample_key`] with AVX2, lane sets as vector masks: for the `live`
/// lanes' samples of linear `depth` at view-plane coordinates `coords`, the lanes whose sample
/// counts and its horizon key (meaningful in those lanes only).
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn sample_key_avx2<const PERSPECTIVE: bool>(
    lanes: &MarchLanes8,
    live: std::arch::x86_64::__m256,
    depth: std::arch::x86_64::__m256,
    coords_x: std::arch::x86_64::__m256,
    coords_y: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let zero = _mm256_setzero_ps();
    let sign_mask = _mm256_set1_ps(-0.0);
    let [px, py, pz] = lanes.position;
    let radius_sq = lanes.radius_sq;
    let (qx, qy) = if PERSPECTIVE {
        (_mm256_mul_ps(coords_x, depth), _mm256_mul_ps(coords_y, depth))
    } else {
        (coords_x, coords_y)
    };
    let qz = _mm256_xor_ps(depth, sign_mask);
    let mut offset = [_mm256_sub_ps(qx, px), _mm256_sub_ps(qy, py), _mm256_sub_ps(qz, pz)];
    let mut d2 = dot3(offset, offset);
    // `VisibilityMarch::occluder`, lane-wise (see `sample_key`): a background sample has an
    // infinite or NaN distance and passes neither test.
    let beyond = _mm256_and_ps(
        _mm256_and_ps(live, lanes.thick),
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(d2, radius_sq),
            _mm256_cmp_ps::<_CMP_LE_OQ>(d2, lanes.reach_sq),
        ),
    );
    let mut inside = _mm256_and_ps(live, _mm256_cmp_ps::<_CMP_LE_OQ>(d2, radius_sq));
    if _mm256_movemask_ps(beyond) != 0 {
        let line = if PERSPECTIVE {
            [
                _mm256_mul_ps(qx, lanes.line_scale),
                _mm256_mul_ps(qy, lanes.line_scale),
                _mm256_mul_ps(qz, lanes.line_scale),
            ]
        } else {
            [zero, zero, _mm256_set1_ps(-1.0)]
        };
        let line_sq = dot3(line, line);
        let along = dot3(line, offset);
        let discriminant = _mm256_sub_ps(
            _mm256_mul_ps(along, along),
            _mm256_mul_ps(line_sq, _mm256_sub_ps(d2, radius_sq)),
        );
        let entry = _mm256_sub_ps(
            _mm256_xor_ps(along, sign_mask),
            _mm256_sqrt_ps(_mm256_max_ps(discriminant, zero)),
        );
        let enter = _mm256_and_ps(
            _mm256_and_ps(beyond, _mm256_cmp_ps::<_CMP_LT_OQ>(along, zero)),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(discriminant, zero),
                _mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_mul_ps(entry, entry), _mm256_mul_ps(lanes.thickness_sq, line_sq)),
            ),
        );
        for (component, line) in offset.iter_mut().zip(line) {
            let scaled = _mm256_add_ps(_mm256_mul_ps(*component, line_sq), _mm256_mul_ps(line, entry));
            *component = _mm256_blendv_ps(*component, scaled, enter);
        }
        d2 = _mm256_blendv_ps(d2, _mm256_mul_ps(_mm256_mul_ps(line_sq, line_sq), radius_sq), enter);
        inside = _mm256_or_ps(inside, enter);
    }
    let above = dot3(offset, lanes.normal);
    let toward_view = dot3(offset, lanes.view);
    let valid = _mm256_and_ps(
        _mm256_and_ps(inside, _mm256_cmp_ps::<_CMP_GT_OQ>(d2, zero)),
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(above, zero),
            _mm256_cmp_ps::<_CMP_GT_OQ>(
                _mm256_mul_ps(above, above),
                _mm256_mul_ps(_mm256_set1_ps(TANGENT_EPSILON_SQ), d2),
            ),
        ),
    );
    // `VisibilityMarch::key`.
    let magnitude = _mm256_and_ps(toward_view, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)));
    let key = _mm256_add_ps(
        _mm256_div_ps(
            _mm256_mul_ps(toward_view, magnitude),
            _mm256_blendv_ps(_mm256_set1_ps(1.0), d2, valid),
        ),
        zero,
    );
    (valid, key)
}

/// The visibility of the horizon integral ([`slice_visibility`](crate::kernel::spec::slice::slice_visibility)) for
/// the 16 lanes of a group at once: the same per-lane operations and sums in direction order, in
/// straight-line code the compiler vectorises over lanes (compiled for AVX-512 or AVX2, as
/// `simd` says).
///
/// # Safety
/// The CPU must support `simd`, at least AVX2.
pub(crate) unsafe fn slice_visibility_lanes(
    dirs: &[glam::Vec2],
    horizons: &[[f32; GROUP]],
    lanes: &HorizonLanes,
    simd: SimdLevel,
) -> [f32; GROUP] {
    #[target_feature(enable = "avx512f")]
    unsafe fn wide(dirs: &[glam::Vec2], horizons: &[[f32; GROUP]], lanes: &HorizonLanes) -> [f32; GROUP] {
        slice_visibility_in(dirs, horizons, lanes)
    }
    #[target_feature(enable = "avx2")]
    unsafe fn narrow(dirs: &[glam::Vec2], horizons: &[[f32; GROUP]], lanes: &HorizonLanes) -> [f32; GROUP] {
        slice_visibility_in(dirs, horizons, lanes)
    }
    // SAFETY (both): the caller's contract.
    if simd == SimdLevel::Avx512 {
        unsafe { wide(dirs, horizons, lanes) }
    } else {
        unsafe { narrow(dirs, horizons, lanes) }
    }
}

/// [`slice_visibility_lanes`]' body, inlined into each instruction set's entry point.
#[inline(always)]
pub(crate) fn slice_visibility_in(
    dirs: &[glam::Vec2],
    horizons: &[[f32; GROUP]],
    lanes: &HorizonLanes,
) -> [f32; GROUP] {
    let (mut visible_total, mut open_total) = ([0f32; GROUP], [0f32; GROUP]);
    for (dir, horizon) in dirs.iter().zip(horizons) {
        for l in 0..GROUP {
            let view = Vec3::new(lanes.view[0][l], lanes.view[1][l], lanes.view[2][l]);
            let normal = Vec3::new(lanes.normal[0][l], lanes.normal[1][l], lanes.normal[2][l]);
            let (visible, open) = half_slice(dir.x, dir.y, horizon[l], view, normal);
            visible_total[l] += visible;
            open_total[l] += open;
        }
    }
    std::array::from_fn(|l| {
        if open_total[l] > 0.0 {
            (visible_total[l] / open_total[l]).clamp(0.0, 1.0)
        } else {
            1.0
        }
    })
}
