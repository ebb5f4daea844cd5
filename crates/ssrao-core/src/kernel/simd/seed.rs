//! The SIMD paths of the note's estimator, each the bit-for-bit twin of
//! [`Frame::seed_rays`](crate::kernel::frame::Frame):
//! - per pixel with AVX2 ([`accessibility`]): the directions of one pixel in eight lanes; for
//!   sample j of eight directions at once, gather the keys, form the coefficients, compare with
//!   the lanes' horizons and take the maximum; Eq. 3-4 in the lanes that rose ([`eq3_lanes`]);
//! - in blocks with AVX-512 ([`seed_block`], the common configuration: world space, direction
//!   term, stored positions). A *piece* is eight directions of one pixel; sixteen lanes hold two
//!   pieces. A block of up to [`BLOCK_PIECES`] pieces is done in two phases, because only about
//!   one tap in fourteen rises above its horizon: 1. the horizon march, two pieces at a time,
//!   the rising lanes appended to one list for the block; 2. Eq. 3 and 4 for the listed rises,
//!   16 at a time whatever piece they belong to ([`evaluate_rises`]).
//!
//! Each ray's rises are evaluated in sample order, with the scalar path's arithmetic: the
//! results are identical bit for bit.

use crate::kernel::frame::{map_occlusion, Frame, PositionSource, Shaded, StoredPositions};
use crate::kernel::simd::lanes::{dot3, load_lanes, load_points, splat3};
use crate::kernel::spec::seed::RayState;
use crate::kernel::taps::{TapTable, LANES};
use crate::kernel::AoStats;
use crate::params::{ComputeSpace, Normalization, OcclusionTerm};
use glam::Vec3;

/// Pieces per block: the lane numbers of a block (piece * 8 + direction) fit in 6 bits.
pub(crate) const BLOCK_PIECES: usize = 8;

/// Largest image (pixels) the path takes: a rise is listed as `pixel index * 64 + lane number`
/// in a 32-bit integer.
pub(crate) const MAX_PIXELS: usize = 1 << 26;

/// Eq. 3's test, `|v| > 0 and N . v > min_cos |v|` (`v = O - P`), for eight lanes, with a
/// quick test that rules lanes out first where `min_cos >= 0`: `N . v > 0` and
/// `(N . v)^2 >= min_cos^2 (1 - 1e-5) |v|^2`. Whatever fails it fails the exact test too: the
/// margin, 1e-5, is some 40 times the rounding of either side (a few parts in 10^7), and
/// where a square could be subnormal (`N . v` below [`Eq3Test::TINY_DOT`]) the lane goes on
/// to the exact test. So the results do not change by a bit.
pub(crate) struct Eq3Test {
    pub(crate) min_cos: std::arch::x86_64::__m256,
    pub(crate) min_cos_sq_low: std::arch::x86_64::__m256,
    pub(crate) prefilter: bool,
}

impl Eq3Test {
    /// Below this, `(N . v)^2` may be subnormal (`1e-18^2 = 1e-36 > f32::MIN_POSITIVE`).
    const TINY_DOT: f32 = 1e-18;

    #[target_feature(enable = "avx2")]
    pub(crate) fn new(min_cos_angle: f32) -> Eq3Test {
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
#[target_feature(enable = "avx2")]
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn eq3_lanes(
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

/// The note's estimator at a set-up shaded point of pixel `(x, y)` ([`Frame::seed_accessibility`]):
/// an interior pixel (every sample of `table` inside the image) by [`interior_pixel`], the
/// others by the specification. The same bits either way.
///
/// # Safety
/// The CPU must have AVX2.
#[inline]
pub(crate) unsafe fn accessibility<P: PositionSource>(
    frame: &Frame<'_>,
    positions: &P,
    shaded: &Shaded,
    table: &TapTable,
    x: u32,
    y: u32,
    stats: &mut AoStats,
) -> f32 {
    if !frame.is_interior(table, x, y) {
        return frame.seed_accessibility(positions, shaded, table, x, y, stats);
    }
    stats.taps += table.tap_count;
    // SAFETY: the pixel is at least `reach` pixels from every edge, so every sample index
    // `index + delta` of the table lies inside the image; the CPU has AVX2 (the caller's).
    let total = unsafe { interior_pixel(frame, positions, shaded, table, stats) };
    map_occlusion(frame.params, total / table.ranges.len() as f32)
}

/// Sum over the directions of `table` of the per-ray values ([`Frame::seed_rays`]) of an
/// interior pixel, eight directions at a time.
///
/// # Safety
/// The CPU must have AVX2 and every `shaded.index + delta` of `table` must be a valid pixel
/// index.
pub(crate) unsafe fn interior_pixel<P: PositionSource>(
    frame: &Frame<'_>,
    positions: &P,
    shaded: &Shaded,
    table: &TapTable,
    stats: &mut AoStats,
) -> f32 {
    // SAFETY: the caller checked AVX2 and the bounds.
    unsafe { interior_pixel_avx2(frame, positions, shaded, table, stats) }
}

#[target_feature(enable = "avx2")]
pub(crate) unsafe fn interior_pixel_avx2<P: PositionSource>(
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
            let key = unsafe { load_lanes(keys, index) };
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
                        load_points(stored, i3)
                    } else {
                        [
                            load_lanes(stored, i3),
                            load_lanes(stored.add(1), i3),
                            load_lanes(stored.add(2), i3),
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

impl Frame<'_> {
    /// One row by the AVX-512 path: interior pixels are gathered into blocks of up to
    /// [`BLOCK_PIECES`] pieces (a piece is 8 directions of one pixel) with the same number of
    /// planned samples and run through [`seed_block`]; the other pixels, and an odd piece
    /// left over, go through [`accessibility`]'s paths. Every path gives the same bits.
    pub(crate) fn wide_seed_row(&self, stored: &[Vec3], y: u32, row: &mut [f32], stats: &mut AoStats) {
        // With per-pixel rotation, pixels four apart share a direction set (and mostly a tap
        // table); visiting them in that order keeps consecutive pixels' taps on the same cache
        // lines. Each pixel's result is independent of the order.
        let stride = if self.table_set.direction_sets.len() > 1 { 4 } else { 1 };
        let len = row.len();
        let columns = (0..stride).flat_map(|phase| (phase..len).step_by(stride));
        self.wide_seed_pixels(stored, y, columns, row, stats);
    }

    /// [`Frame::wide_seed_row`] for the pixels of row `y` at columns `xs`.
    pub(crate) fn wide_seed_pixels(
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
        let mut scratch = Scratch::default();
        let mut block: Vec<Piece<'_>> = Vec::with_capacity(BLOCK_PIECES);
        // The pixel (column) of each piece of the block.
        let mut columns: Vec<usize> = Vec::with_capacity(BLOCK_PIECES);
        let mut values = [0f32; BLOCK_PIECES * LANES];
        // Runs the block and writes its pixels; an odd piece left over takes the AVX2 path.
        let mut flush = |block: &mut Vec<Piece<'_>>, columns: &mut Vec<usize>, row: &mut [f32], stats: &mut AoStats| {
            if !block.len().is_multiple_of(2) {
                let piece = block.pop().expect("odd block");
                let column = columns.pop().expect("odd block");
                row[column] = self.interior_avx2(&positions, &piece.shaded, piece.table, stats);
            }
            if block.is_empty() {
                return;
            }
            // SAFETY: AVX-512 is available (`wide_seed_positions`) and every piece is interior.
            unsafe { seed_block(self, stored, block, &mut scratch, stats, &mut values) };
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
            let (shaded, table, _) = self.setup(
                x as u32,
                y,
                self.gbuffer.depth[index],
                self.keys[index],
                stored[index],
                self.normals[index],
            );
            if !self.is_interior(table, x as u32, y) {
                row[x] = self.seed_accessibility(&positions, &shaded, table, x as u32, y, stats);
                continue;
            }
            stats.taps += table.tap_count;
            if block.first().is_some_and(|first| first.table.planned != table.planned)
                || block.len() + pieces_per_pixel > BLOCK_PIECES
            {
                flush(&mut block, &mut columns, row, stats);
            }
            for chunk in 0..pieces_per_pixel {
                block.push(Piece::new(&shaded, table, chunk));
                columns.push(x);
            }
        }
        flush(&mut block, &mut columns, row, stats);
    }

    /// The AVX2 path of an interior pixel whose taps are already counted.
    pub(crate) fn interior_avx2<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        stats: &mut AoStats,
    ) -> f32 {
        // SAFETY: only called for interior pixels on a CPU with AVX-512 (hence AVX2).
        let total = unsafe { interior_pixel(self, positions, shaded, table, stats) };
        map_occlusion(self.params, total / table.ranges.len() as f32)
    }
}

/// Reusable rise list (one per row task).
#[derive(Default)]
pub(crate) struct Scratch {
    pub(crate) rises: Vec<i32>,
}

/// Eight directions of one interior pixel.
pub(crate) struct Piece<'t> {
    /// The shaded pixel.
    pub shaded: Shaded,
    /// Its tap table.
    pub table: &'t TapTable,
    /// Which eight directions of the table (chunk of the lane layout).
    pub chunk: usize,
}

impl<'t> Piece<'t> {
    /// A piece of `shaded`.
    pub(crate) fn new(shaded: &Shaded, table: &'t TapTable, chunk: usize) -> Piece<'t> {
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
pub(crate) unsafe fn seed_block(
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

#[target_feature(enable = "avx512f,popcnt")]
pub(crate) unsafe fn seed_block_avx512(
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
pub(crate) struct ShadedLanes {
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
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn evaluate_rises(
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
#[target_feature(enable = "avx512f,popcnt")]
#[inline]
pub(crate) unsafe fn broadcast_row(row: *const f32) -> std::arch::x86_64::__m512 {
    use std::arch::x86_64::*;
    // SAFETY: forwarded from the caller.
    unsafe { _mm512_castpd_ps(_mm512_broadcast_f64x4(_mm256_loadu_pd(row as *const f64))) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 3's quick test must never rule out a sample that the exact test counts: samples at the
    /// threshold (`N . v = min_cos |v|` within a few ulps), from 1e-25 to 1e18 in size, for
    /// `min_cos` from 0 to 0.99 and negative (no quick test), through the AVX2 lanes against the
    /// scalar path's arithmetic; sums and counts bit for bit.
    #[test]
    fn eq3_quick_test_never_rules_out_a_counted_sample() {
        use std::arch::x86_64::*;
        assert!(is_x86_feature_detected!("avx2"), "the SIMD paths under test need AVX2");
        #[target_feature(enable = "avx2")]
        fn lanes(occluders: &[[f32; 8]; 3], falloff_b: f32, min_cos: f32) -> ([f32; 8], [i32; 8]) {
            let load = |v: &[f32; 8]| unsafe { _mm256_loadu_ps(v.as_ptr()) };
            let (mut sum, mut hits) = (_mm256_setzero_ps(), _mm256_setzero_si256());
            eq3_lanes(
                occluders.each_ref().map(load),
                [_mm256_setzero_ps(); 3],
                [_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_set1_ps(1.0)],
                _mm256_set1_ps(falloff_b),
                &Eq3Test::new(min_cos),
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
}
