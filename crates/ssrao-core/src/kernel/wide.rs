//! The AVX-512 paths: the note's estimator in its common configuration (world space, direction
//! term, stored positions), and the horizon integral's march.
//!
//! A *piece* is eight directions of one pixel (a pixel with 9 to 16 directions is two pieces);
//! sixteen lanes hold two pieces. A block of up to [`BLOCK_PIECES`] pieces is done in two phases,
//! because only about one tap in fourteen rises above its horizon:
//! 1. the horizon march, two pieces at a time: per sample index, one 16-wide key gather, the
//!    coefficients, the running maxima; the rising lanes are appended to one list for the block;
//! 2. Eq. 3 and 4 for the listed rises, 16 at a time whatever piece they belong to (three
//!    position gathers, a square root and a division per 16 rises), each then added to its ray.
//!
//! Each ray's rises are listed in sample order, so every ray sums its contributions in the scalar
//! path's order, with the scalar path's arithmetic: the results are identical bit for bit.
//!
//! [`horizons`] is the AVX-512 march of the truth-matched horizon integral: one pixel's eight
//! directions at two consecutive sample indices per vector, positions reconstructed from one
//! 16-wide depth gather; its result is a maximum, which needs no ordering to match the scalar
//! path. [`sample_key`], its per-sample arithmetic, serves the row path
//! ([`split::horizon_group`](super::split::horizon_group)) too.

use super::{AoStats, Frame, HorizonMarch, Normalization, Shaded, TapTable, LANES, TANGENT_EPSILON_SQ};
use glam::Vec3;

/// Pieces per block: the lane numbers of a block (piece * 8 + direction) fit in 6 bits.
pub const BLOCK_PIECES: usize = 8;

/// Largest image (pixels) the path takes: a rise is listed as `pixel index * 64 + lane number`
/// in a 32-bit integer.
pub const MAX_PIXELS: usize = 1 << 26;

/// Reusable rise list (one per row task).
#[derive(Default)]
pub struct Scratch {
    rises: Vec<i32>,
}

/// Eight directions of one interior pixel.
pub struct Piece<'t> {
    /// The shaded pixel.
    pub shaded: Shaded,
    /// Its tap table.
    pub table: &'t TapTable,
    /// Which eight directions of the table (chunk of the lane layout).
    pub chunk: usize,
}

impl<'t> Piece<'t> {
    /// A piece of `shaded`.
    pub fn new(shaded: &Shaded, table: &'t TapTable, chunk: usize) -> Piece<'t> {
        Piece {
            shaded: *shaded,
            table,
            chunk,
        }
    }
}

/// The value of every ray of a block (Eq. 2's normalisation applied): `values[piece * 8 + d]`.
/// The block holds an even number of pieces, at most [`BLOCK_PIECES`], whose tables plan the
/// same number of samples.
///
/// # Safety
/// The CPU must support AVX-512F, every `index + delta` of every piece's table must be a valid
/// pixel of `stored` and `frame.keys` (interior pixels), and the image must have at most
/// [`MAX_PIXELS`] pixels.
#[cfg(target_arch = "x86_64")]
pub unsafe fn seed_block(
    frame: &Frame<'_>,
    stored: &[Vec3],
    pieces: &[Piece<'_>],
    scratch: &mut Scratch,
    stats: &mut AoStats,
    values: &mut [f32; BLOCK_PIECES * LANES],
) {
    // SAFETY: forwarded from the caller.
    unsafe { seed_block_avx512(frame, stored, pieces, scratch, stats, values) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn seed_block_avx512(
    frame: &Frame<'_>,
    stored: &[Vec3],
    pieces: &[Piece<'_>],
    scratch: &mut Scratch,
    stats: &mut AoStats,
    values: &mut [f32; BLOCK_PIECES * LANES],
) {
    use std::arch::x86_64::*;
    debug_assert!(pieces.len().is_multiple_of(2) && pieces.len() <= BLOCK_PIECES);
    let planned = pieces[0].table.planned as usize;
    // Phase 1 writes whole vectors past the end of the list, hence the slack of one vector.
    let capacity = pieces.len() * LANES * planned + 2 * LANES;
    if scratch.rises.len() < capacity {
        scratch.rises.resize(capacity, 0);
    }
    let rise_list = scratch.rises.as_mut_ptr();
    let halves_f32 = |low: __m256, high: __m256| -> __m512 {
        _mm512_castpd_ps(_mm512_insertf64x4::<1>(
            _mm512_castpd256_pd512(_mm256_castps_pd(low)),
            _mm256_castps_pd(high),
        ))
    };
    let halves_i32 =
        |low: __m256i, high: __m256i| -> __m512i { _mm512_inserti64x4::<1>(_mm512_castsi256_si512(low), high) };

    // Phase 1: the horizon march, two pieces per vector.
    let keys = frame.keys.as_ptr();
    let lane_ids = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let mut rises = 0usize;
    // Per pair: its table rows, whether both pixels share them, base indices, keys, lane ids.
    struct Pair {
        delta: [*const i32; 2],
        inv: [*const f32; 2],
        shared: bool,
        base: __m512i,
        key_p: __m512,
        ids: __m512i,
        horizon: __m512,
    }
    let mut pairs: [Option<Pair>; BLOCK_PIECES / 2] = [const { None }; BLOCK_PIECES / 2];
    for (pair, two) in pieces.chunks_exact(2).enumerate() {
        let (a, b) = (&two[0], &two[1]);
        debug_assert_eq!(a.table.planned, b.table.planned);
        let rows = |piece: &Piece<'_>| {
            let offset = piece.chunk * planned * LANES;
            // SAFETY: the chunk's rows lie inside the lane layout of the table.
            unsafe {
                (
                    piece.table.lane_delta.as_ptr().add(offset),
                    piece.table.lane_inv_distance.as_ptr().add(offset),
                )
            }
        };
        let ((delta_a, inv_a), (delta_b, inv_b)) = (rows(a), rows(b));
        pairs[pair] = Some(Pair {
            delta: [delta_a, delta_b],
            inv: [inv_a, inv_b],
            // Pixels sharing a table row (same radius, direction set and chunk) load it once.
            shared: std::ptr::eq(delta_a, delta_b),
            base: halves_i32(
                _mm256_set1_epi32(a.shaded.index as i32),
                _mm256_set1_epi32(b.shaded.index as i32),
            ),
            key_p: halves_f32(_mm256_set1_ps(a.shaded.key), _mm256_set1_ps(b.shaded.key)),
            ids: _mm512_add_epi32(lane_ids, _mm512_set1_epi32((pair * 2 * LANES) as i32)),
            horizon: _mm512_setzero_ps(),
        });
    }
    let pairs = &mut pairs[..pieces.len() / 2];
    // Sample index outermost, so that the pairs' independent gathers overlap; each lane's rises
    // are still listed in sample order.
    for j in 0..planned {
        let row = j * LANES;
        for pair in pairs.iter_mut() {
            let pair = pair.as_mut().expect("filled above");
            // SAFETY: row `j` of each chunk holds LANES entries.
            let (delta, inv) = unsafe {
                if pair.shared {
                    (
                        _mm512_broadcast_i64x4(_mm256_loadu_si256(pair.delta[0].add(row) as *const __m256i)),
                        broadcast_row(pair.inv[0].add(row)),
                    )
                } else {
                    (
                        halves_i32(
                            _mm256_loadu_si256(pair.delta[0].add(row) as *const __m256i),
                            _mm256_loadu_si256(pair.delta[1].add(row) as *const __m256i),
                        ),
                        halves_f32(
                            _mm256_loadu_ps(pair.inv[0].add(row)),
                            _mm256_loadu_ps(pair.inv[1].add(row)),
                        ),
                    )
                }
            };
            let index = _mm512_add_epi32(pair.base, delta);
            // SAFETY: every index is a valid pixel (interior pixels, see the caller).
            let key = unsafe { _mm512_i32gather_ps::<4>(index, keys) };
            let coefficient = _mm512_mul_ps(_mm512_sub_ps(key, pair.key_p), inv);
            let rose = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(coefficient, pair.horizon);
            pair.horizon = _mm512_max_ps(pair.horizon, coefficient);
            // One list entry per rise, `index * 64 + lane`. Branch-free: rises are too frequent
            // and irregular to predict.
            let packed = _mm512_or_si512(_mm512_slli_epi32::<6>(index), pair.ids);
            // SAFETY: `rises + 16 <= capacity`: at most 16 rises per sample index and pair.
            unsafe {
                _mm512_storeu_si512(
                    rise_list.add(rises) as *mut _,
                    _mm512_maskz_compress_epi32(rose, packed),
                )
            };
            rises += rose.count_ones() as usize;
        }
    }
    stats.visible_samples += rises as u64;

    // Phase 2: Eq. 3 and 4 for the listed rises, 16 at a time. Per-piece values are looked up
    // by permutation from one vector each (lane p holds piece p's value).
    let mut per_piece = [[0f32; 16]; 7];
    for (p, piece) in pieces.iter().enumerate() {
        let s = &piece.shaded;
        for (k, v) in [
            s.position.x,
            s.position.y,
            s.position.z,
            s.normal.x,
            s.normal.y,
            s.normal.z,
            s.falloff_b,
        ]
        .into_iter()
        .enumerate()
        {
            per_piece[k][p] = v;
        }
    }
    // SAFETY: each row holds exactly one 512-bit vector.
    let [px, py, pz, nx, ny, nz, falloff_b] = per_piece.map(|row| unsafe { _mm512_loadu_ps(row.as_ptr()) });
    let mut sums = [0f32; BLOCK_PIECES * LANES];
    let mut hits = [0u32; BLOCK_PIECES * LANES];
    let shaded = ShadedLanes {
        position: [px, py, pz],
        normal: [nx, ny, nz],
        falloff_b,
    };
    // A ray is `piece * 8 + direction`.
    let piece_of = |ray: __m512i| _mm512_srli_epi32::<3>(ray);
    // SAFETY: the list holds `rises` entries whose pixel indices lie inside `stored`.
    unsafe {
        evaluate_rises(
            rise_list,
            rises,
            6,
            piece_of,
            stored,
            &shaded,
            frame.params.min_cos_angle,
            &mut sums,
            &mut hits,
        )
    };

    // Eq. 2 per ray, as `Frame::ray_value` does it.
    let lanes = pieces.len() * LANES;
    match frame.params.normalization {
        Normalization::Hits => {
            for ((value, &sum), &hits) in values[..lanes].iter_mut().zip(&sums).zip(&hits) {
                *value = sum / hits.max(1) as f32;
            }
        }
        Normalization::Steps => {
            let planned = pieces[0].table.planned;
            for (value, &sum) in values[..lanes].iter_mut().zip(&sums) {
                *value = sum / planned;
            }
        }
    }
}

/// The shaded points of the rays of a block or group, lane by lane: view-space position,
/// normal, B of Eq. 4.
#[cfg(target_arch = "x86_64")]
pub struct ShadedLanes {
    pub position: [std::arch::x86_64::__m512; 3],
    pub normal: [std::arch::x86_64::__m512; 3],
    pub falloff_b: std::arch::x86_64::__m512,
}

/// Phase 2 of both AVX-512 paths of the note's estimator: Eq. 3 and 4 for the `rises` entries
/// of `rise_list`, each `occluder pixel index << index_shift | ray`, 16 at a time, with the scalar
/// path's operations in its order (`v = O - P; d2 = (vx vx + vy vy) + vz vz;
/// dot = (nx vx + ny vy) + nz vz`), counted where `|v| > 0` and `dot > min_cos |v|`, and added to
/// `sums[ray]` (`dot / (|v| (B d2 + 1))`) and `hits[ray]` in list order, so that every ray sums
/// in sample order. Ray `r`'s shaded point is lane `shaded_lane(r)` of `shaded`.
///
/// # Safety
/// The list must hold `rises` entries (and be readable 16 entries at a time from each multiple
/// of 16 below `rises`, masked), every listed pixel index must lie inside `stored`, and every ray
/// inside `sums` and `hits`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub unsafe fn evaluate_rises(
    rise_list: *const i32,
    rises: usize,
    index_shift: u32,
    shaded_lane: impl Fn(std::arch::x86_64::__m512i) -> std::arch::x86_64::__m512i,
    stored: &[Vec3],
    shaded: &ShadedLanes,
    min_cos: f32,
    sums: &mut [f32],
    hits: &mut [u32],
) {
    use std::arch::x86_64::*;
    let xyz = stored.as_ptr() as *const f32;
    let (zero, one) = (_mm512_setzero_ps(), _mm512_set1_ps(1.0));
    let min_cos = _mm512_set1_ps(min_cos);
    let shift = _mm_cvtsi32_si128(index_shift as i32);
    let ray_mask = _mm512_set1_epi32((1 << index_shift) - 1);
    let mut contributions = [0f32; 16];
    let mut ray_of = [0i32; 16];
    for start in (0..rises).step_by(16) {
        let remaining = rises - start;
        let valid: __mmask16 = if remaining >= 16 {
            0xFFFF
        } else {
            (1u16 << remaining) - 1
        };
        // SAFETY: the list holds `rises` entries; masked lanes read nothing.
        let packed = unsafe { _mm512_maskz_loadu_epi32(valid, rise_list.add(start)) };
        let ray = _mm512_and_si512(packed, ray_mask);
        let lane = shaded_lane(ray);
        let pick = |v: __m512| _mm512_permutexvar_ps(lane, v);
        let i3 = _mm512_mullo_epi32(_mm512_srl_epi32(packed, shift), _mm512_set1_epi32(3));
        // SAFETY: `3 * index + 2` lies inside the stored positions for valid lanes; the others
        // read nothing.
        let o = unsafe {
            [
                _mm512_mask_i32gather_ps::<4>(zero, valid, i3, xyz),
                _mm512_mask_i32gather_ps::<4>(zero, valid, i3, xyz.add(1)),
                _mm512_mask_i32gather_ps::<4>(zero, valid, i3, xyz.add(2)),
            ]
        };
        let [px, py, pz] = shaded.position.map(pick);
        let [nx, ny, nz] = shaded.normal.map(pick);
        let (vx, vy, vz) = (
            _mm512_sub_ps(o[0], px),
            _mm512_sub_ps(o[1], py),
            _mm512_sub_ps(o[2], pz),
        );
        let d2 = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(vx, vx), _mm512_mul_ps(vy, vy)),
            _mm512_mul_ps(vz, vz),
        );
        let dot = _mm512_add_ps(
            _mm512_add_ps(_mm512_mul_ps(nx, vx), _mm512_mul_ps(ny, vy)),
            _mm512_mul_ps(nz, vz),
        );
        let length = _mm512_sqrt_ps(d2);
        let counted = valid
            & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(length, zero)
            & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(dot, _mm512_mul_ps(min_cos, length));
        if counted == 0 {
            continue;
        }
        let denominator = _mm512_mul_ps(length, _mm512_add_ps(_mm512_mul_ps(pick(shaded.falloff_b), d2), one));
        let contribution = _mm512_div_ps(dot, _mm512_mask_blend_ps(counted, one, denominator));
        // SAFETY: both arrays hold exactly one 512-bit vector.
        unsafe {
            _mm512_storeu_ps(contributions.as_mut_ptr(), contribution);
            _mm512_storeu_si512(ray_of.as_mut_ptr() as *mut _, ray);
        }
        let mut bits = counted;
        while bits != 0 {
            let k = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let ray = ray_of[k] as usize;
            sums[ray] += contributions[k];
            hits[ray] += 1;
        }
    }
}

/// An 8-float row loaded into both halves of a vector.
///
/// # Safety
/// `row` must point at 8 readable floats.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
#[inline]
unsafe fn broadcast_row(row: *const f32) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    // SAFETY: forwarded from the caller.
    unsafe { _mm512_castpd_ps(_mm512_broadcast_f64x4(_mm256_loadu_pd(row as *const f64))) }
}

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn seed_block(
    frame: &Frame<'_>,
    stored: &[Vec3],
    pieces: &[Piece<'_>],
    scratch: &mut Scratch,
    stats: &mut AoStats,
    values: &mut [f32; BLOCK_PIECES * LANES],
) {
    let _ = (frame, stored, pieces, scratch, stats, values);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

/// The horizons of the horizon integral for an interior pixel (see
/// [`Frame::scalar_horizon`](super::Frame)): 16 lanes hold 8 directions at two consecutive sample
/// indices, and the two halves are merged at the end by a maximum, which does not depend on the
/// order of the samples, so the result equals the scalar path's bit for bit.
///
/// # Safety
/// The CPU must support AVX-512F and every `shaded.index + delta` of the table must be a valid
/// pixel index of the G-buffer.
#[cfg(target_arch = "x86_64")]
pub unsafe fn horizons(frame: &Frame<'_>, march: &HorizonMarch<'_>, out: &mut [f32]) {
    // SAFETY: forwarded from the caller.
    unsafe {
        if frame.camera.is_perspective() {
            horizons_avx512::<true>(frame, march, None, out);
        } else {
            horizons_avx512::<false>(frame, march, None, out);
        }
    }
}

/// [`horizons`] for a pixel `(x, y)` whose samples may leave the image: each direction's march
/// ends at its first sample outside, as [`Frame::scalar_horizon`](super::Frame) does. Returns the
/// taps taken (samples inside the image up to there).
///
/// # Safety
/// The CPU must support AVX-512F and `march.shaded` must be pixel `(x, y)`.
#[cfg(target_arch = "x86_64")]
pub unsafe fn bounded_horizons(frame: &Frame<'_>, march: &HorizonMarch<'_>, x: i32, y: i32, out: &mut [f32]) -> u64 {
    // SAFETY: forwarded from the caller.
    unsafe {
        if frame.camera.is_perspective() {
            horizons_avx512::<true>(frame, march, Some((x, y)), out)
        } else {
            horizons_avx512::<false>(frame, march, Some((x, y)), out)
        }
    }
}

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn bounded_horizons(frame: &Frame<'_>, march: &HorizonMarch<'_>, x: i32, y: i32, out: &mut [f32]) -> u64 {
    let _ = (frame, march, x, y, out);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn horizons_avx512<const PERSPECTIVE: bool>(
    frame: &Frame<'_>,
    march: &HorizonMarch<'_>,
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
/// what [`HorizonMarch`] holds per point.
#[cfg(target_arch = "x86_64")]
pub struct MarchLanes {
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
    /// [`HorizonMarch::reach_sq`].
    pub reach_sq: std::arch::x86_64::__m512,
    /// Lanes whose thickness is positive (the others have no line of sight behind the front).
    pub thick: u16,
}

/// [`HorizonMarch::occluder`] and [`HorizonMarch::key`] lane-wise, with the scalar path's
/// operations in its order: for the `live` lanes' samples of linear `depth` at view-plane
/// coordinates `coords` (see [`HorizonMarch::sample_position`]), the lanes whose sample counts
/// (covered, occluding within the radius, above the tangent plane) and its horizon key.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
#[inline]
pub unsafe fn sample_key<const PERSPECTIVE: bool>(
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
    // `HorizonMarch::occluder`, lane-wise: `inside` lanes are kept; only samples beyond the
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
    // `HorizonMarch::key`.
    let key = _mm512_add_ps(
        _mm512_maskz_div_ps(valid, _mm512_mul_ps(toward_view, _mm512_abs_ps(toward_view)), d2),
        zero,
    );
    (valid, key)
}

/// [`HorizonMarch::cosine`] lane-wise.
///
/// # Safety
/// The CPU must support AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
#[inline]
pub unsafe fn cosine(key: std::arch::x86_64::__m512) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    let zero = _mm512_setzero_ps();
    let magnitude = _mm512_sqrt_ps(_mm512_abs_ps(key));
    let negative = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(key, zero);
    _mm512_mask_sub_ps(magnitude, negative, zero, magnitude)
}

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn horizons(frame: &Frame<'_>, march: &HorizonMarch<'_>, out: &mut [f32]) {
    let _ = (frame, march, out);
    unreachable!("the AVX-512 path is only selected on x86-64")
}
