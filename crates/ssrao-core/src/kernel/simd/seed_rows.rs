//! The row path of the note's estimator (world space, direction term, stored positions): the
//! sixteen pixels of a row group ([`Group`]) in sixteen AVX-512 lanes ([`seed_group`]), or as
//! two halves of eight AVX2 lanes ([`seed_group_avx2`]), their keys loaded contiguously from the
//! split layout. With AVX-512, rises are listed and evaluated 16 at a time as in the block path
//! ([`evaluate_rises`]); with AVX2, Eq. 3-4 run in the lanes that rose, tap by tap (AVX2 has no
//! compress to list them). Either way in sample order per ray, with the scalar path's
//! arithmetic: the results are identical bit for bit.

use crate::kernel::frame::{map_occlusion, Frame, Radius, StoredPositions};
use crate::kernel::simd::lanes::{lanes_of, load_lanes, load_points};
use crate::kernel::simd::rows::{lanes_inside, lanes_inside_avx2, Group, RowRadii, SplitLayout, GROUP, MAX_DIRECTIONS};
use crate::kernel::simd::seed::{eq3_lanes, evaluate_rises, Eq3Test, ShadedLanes};
use crate::kernel::{AoStats, SimdLevel};
use crate::params::Normalization;
use glam::Vec3;

/// Reusable rise list (one per band task).
#[derive(Default)]
pub(crate) struct Scratch {
    pub(crate) rises: Vec<u32>,
    /// The AVX2 path's lanes that rose, per direction and tap.
    pub(crate) rose_bits: Vec<u8>,
}

/// The sum over directions of the per-ray values (Eq. 2's normalisation applied) of every active
/// lane of `group`; its taps and rises are added to `stats`.
///
/// # Safety
/// The CPU must support AVX-512F; every active lane's pixel must be covered and, unless the group
/// is bounded, at least the table's reach from every image edge; the image must have at most
/// [`MAX_PIXELS`](crate::kernel::simd::rows::MAX_PIXELS) pixels and the table at most [`MAX_DIRECTIONS`] directions.
pub(crate) unsafe fn seed_group(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
) -> [f32; GROUP] {
    // SAFETY: forwarded from the caller.
    unsafe { seed_group_avx512(frame, stored, split_keys, group, falloff_b, scratch, stats) }
}

#[target_feature(enable = "avx512f,popcnt")]
pub(crate) unsafe fn seed_group_avx512(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
) -> [f32; GROUP] {
    // SAFETY: the caller's contract (`# Safety` of `seed_group`): the CPU has AVX-512F, every
    // active lane is a covered pixel whose taps (unless the group is bounded) lie inside the split
    // layout and the image, and the scratch lists are sized for every rise.
    unsafe {
        use std::arch::x86_64::*;
        let table = group.table;
        let active = group.active;
        debug_assert!(table.ranges.len() <= MAX_DIRECTIONS);
        // Phase 1 writes whole vectors past the end of the list, hence the slack of one vector.
        let capacity = table.row_taps.len() * GROUP + GROUP;
        if scratch.rises.len() < capacity {
            scratch.rises.resize(capacity, 0);
        }
        let rise_list = scratch.rises.as_mut_ptr();
        let lane_ids = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let (width, height) = (frame.gbuffer.width as i32, frame.gbuffer.height as i32);
        // Lane l's column is `column + 4 l`; its pixel `y * width + column + 4 l` (row-major) and
        // `split_base + l` (split layout).
        let columns = _mm512_add_epi32(_mm512_set1_epi32(group.column), _mm512_slli_epi32::<2>(lane_ids));
        let pixel = _mm512_add_epi32(columns, _mm512_set1_epi32(group.y * width));
        let keys = split_keys.as_ptr().add(group.split_base);
        let key_p = _mm512_maskz_loadu_ps(active, keys);
        let packed_base = _mm512_or_si512(_mm512_slli_epi32::<8>(pixel), lane_ids);

        // Phase 1: the horizon march, four directions at a time (independent chains of maxima),
        // samples nearest first; each ray's rises are listed in sample order.
        let planned = table.planned as usize;
        let directions = table.ranges.len();
        let residue = group.residue;
        let mut rises = 0usize;
        // Taps of a bounded group are counted as they are taken; an unbounded one takes them all.
        let mut taps = if group.bounded {
            0
        } else {
            table.tap_count * active.count_ones() as u64
        };
        let mut march = |first: usize, count: usize| {
            let mut horizons = [_mm512_setzero_ps(); 4];
            // The lanes whose ray in each direction is still inside the image.
            let mut alive = [active; 4];
            for j in 0..planned {
                for (i, horizon) in horizons.iter_mut().enumerate().take(count) {
                    let tap = table.row_taps.get_unchecked((first + i) * planned + j);
                    let lanes = if group.bounded {
                        alive[i] &= lanes_inside(group, columns, tap, width, height);
                        // Samples that round to the centre pixel are padding, not taps.
                        if tap.inv_distance != 0.0 {
                            taps += alive[i].count_ones() as u64;
                        }
                        alive[i]
                    } else {
                        active
                    };
                    // SAFETY: the loaded lanes' samples are inside the image (interior pixels, or
                    // lanes still alive); the other lanes load nothing.
                    let key =
                        _mm512_maskz_loadu_ps(lanes, keys.offset(*tap.split_delta.get_unchecked(residue) as isize));
                    let coefficient = _mm512_mul_ps(_mm512_sub_ps(key, key_p), _mm512_set1_ps(tap.inv_distance));
                    let rose = lanes & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(coefficient, *horizon);
                    *horizon = _mm512_max_ps(*horizon, coefficient);
                    // One entry per rise, `sample pixel * 256 + direction * 16 + lane`, branch-free.
                    let packed = _mm512_add_epi32(packed_base, _mm512_set1_epi32(tap.packed));
                    // SAFETY: `rises + 16 <= capacity`: at most 16 rises per tap.
                    _mm512_storeu_si512(
                        rise_list.add(rises) as *mut _,
                        _mm512_maskz_compress_epi32(rose, packed),
                    );
                    rises += rose.count_ones() as usize;
                }
            }
        };
        let mut first = 0;
        while first + 4 <= directions {
            march(first, 4);
            first += 4;
        }
        while first < directions {
            march(first, 1);
            first += 1;
        }
        stats.visible_samples += rises as u64;
        stats.taps += taps;

        // Phase 2: Eq. 3 and 4 for the listed rises, 16 at a time; the shaded point's values are
        // looked up by lane.
        let xyz = stored.as_ptr() as *const f32;
        let normals = frame.normals.as_ptr() as *const f32;
        let pixel3 = _mm512_mullo_epi32(pixel, _mm512_set1_epi32(3));
        let zero = _mm512_setzero_ps();
        let gather = |base: *const f32| _mm512_mask_i32gather_ps::<4>(zero, active, pixel3, base);
        let (px, py, pz) = (gather(xyz), gather(xyz.add(1)), gather(xyz.add(2)));
        let (nx, ny, nz) = (gather(normals), gather(normals.add(1)), gather(normals.add(2)));
        let shaded = ShadedLanes {
            position: [px, py, pz],
            normal: [nx, ny, nz],
            falloff_b: _mm512_loadu_ps(falloff_b.as_ptr()),
        };
        let mut sums = [0f32; MAX_DIRECTIONS * GROUP];
        let mut hits = [0u32; MAX_DIRECTIONS * GROUP];
        // A ray is `direction * 16 + lane`.
        let lane_of = |ray: __m512i| _mm512_and_si512(ray, _mm512_set1_epi32(15));
        // SAFETY: the list holds `rises` entries whose pixel indices lie inside `stored`.
        evaluate_rises(
            rise_list as *const i32,
            rises,
            8,
            lane_of,
            stored,
            &shaded,
            frame.params.min_cos_angle,
            &mut sums,
            &mut hits,
        );

        // Eq. 2 per ray, as `Frame::ray_value` does it, summed over directions in order (lane-wise
        // IEEE operations: the scalar path's bits).
        let mut totals = _mm512_setzero_ps();
        for d in 0..table.ranges.len() {
            let sum = _mm512_loadu_ps(sums.as_ptr().add(d * GROUP));
            let value = match frame.params.normalization {
                Normalization::Hits => {
                    let count = _mm512_max_epu32(
                        _mm512_loadu_si512(hits.as_ptr().add(d * GROUP) as *const _),
                        _mm512_set1_epi32(1),
                    );
                    _mm512_div_ps(sum, _mm512_cvtepu32_ps(count))
                }
                Normalization::Steps => _mm512_div_ps(sum, _mm512_set1_ps(table.planned)),
            };
            totals = _mm512_add_ps(totals, value);
        }
        let mut out = [0f32; GROUP];
        _mm512_storeu_ps(out.as_mut_ptr(), totals);
        out
    }
}

/// [`seed_group`] with AVX2: the group as two halves of eight lanes, each lane's keys loaded
/// contiguously from the split layout as in the AVX-512 path. The march keeps, per tap, the lanes
/// whose sample rose (AVX2 has no compress to list them); then Eq. 3 and 4 run in those lanes
/// for each tap with a rise (as the per-pixel AVX2 path does), tap after tap, so the sums run in
/// sample order per ray and the results are the scalar path's bits.
///
/// # Safety
/// The CPU must support AVX2; otherwise as [`seed_group`].
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn seed_group_avx2(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
) -> [f32; GROUP] {
    let mut out = [0f32; GROUP];
    for half in 0..2 {
        // SAFETY: forwarded from the caller.
        let totals = unsafe { seed_half_avx2(frame, stored, split_keys, group, falloff_b, scratch, stats, half) };
        out[8 * half..8 * half + 8].copy_from_slice(&totals);
    }
    out
}

/// The eight lanes `8 half ..` of [`seed_group_avx2`].
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn seed_half_avx2(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
    half: usize,
) -> [f32; 8] {
    use std::arch::x86_64::*;
    const HALF: usize = 8;
    let first_lane = HALF * half;
    let active = (group.active >> first_lane) as u8;
    if active == 0 {
        return [0.0; HALF];
    }
    let table = group.table;
    let planned = table.planned as usize;
    let (width, height) = (frame.gbuffer.width as i32, frame.gbuffer.height as i32);
    let lane_ids = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    // Lane sets as integer masks, for the masked loads.
    let lanes_of = |bits: u8| _mm256_castps_si256(lanes_of(bits));
    let columns = _mm256_add_epi32(
        _mm256_set1_epi32(group.column + 4 * first_lane as i32),
        _mm256_slli_epi32::<2>(lane_ids),
    );
    let pixel = _mm256_add_epi32(columns, _mm256_set1_epi32(group.y * width));
    // SAFETY (the block's loads): the active lanes are pixels of the image, the split layout
    // holds the group's 16 entries from `split_base`, and `falloff_b` holds 16 values.
    let (keys, key_p, shaded_b) = unsafe {
        let keys = split_keys.as_ptr().add(group.split_base + first_lane);
        (
            keys,
            _mm256_maskload_ps(keys, lanes_of(active)),
            _mm256_loadu_ps(falloff_b.as_ptr().add(first_lane)),
        )
    };
    // The shaded points, lane by lane (inactive lanes hold zeros and are never counted).
    let (mut position, mut normal) = ([[0f32; HALF]; 3], [[0f32; HALF]; 3]);
    for lane in (0..HALF).filter(|lane| active & (1 << lane) != 0) {
        let index = (group.y * width + group.column) as usize + 4 * (first_lane + lane);
        for axis in 0..3 {
            position[axis][lane] = stored[index][axis];
            normal[axis][lane] = frame.normals[index][axis];
        }
    }
    // SAFETY: each array holds exactly one 256-bit vector.
    let load3 = |v: &[[f32; HALF]; 3]| v.each_ref().map(|c| unsafe { _mm256_loadu_ps(c.as_ptr()) });
    let (position, normal) = (load3(&position), load3(&normal));
    let xyz = stored.as_ptr() as *const f32;
    let eq3_test = Eq3Test::new(frame.params.min_cos_angle);
    let zero = _mm256_setzero_ps();
    let pixel3 = _mm256_mullo_epi32(pixel, _mm256_set1_epi32(3));
    // Taps of a bounded group are counted as they are taken; an unbounded one takes them all.
    let mut taps = if group.bounded {
        0
    } else {
        table.tap_count * active.count_ones() as u64
    };
    // Phase 1: the horizon march, four directions at a time (independent chains of maxima),
    // branch-free: per tap, the lanes whose sample rose, as a byte.
    let directions = table.ranges.len();
    let rose_bits = &mut scratch.rose_bits;
    rose_bits.clear();
    rose_bits.resize(directions * planned, 0);
    let mut first = 0;
    if !group.bounded {
        // The common case, unbounded and four directions at a time, with the taps and the rise
        // bytes addressed from one base each (through the closure below, which serves bounded
        // groups too, LLVM reloaded the table's pointer and moved registers on every tap).
        let rises = rose_bits.as_mut_ptr();
        while first + 4 <= directions {
            // SAFETY: directions `first..first + 4` hold `planned` row taps and rise bytes each,
            // and every sample of an unbounded group's active lanes is inside the image (the
            // loads as in `march`).
            unsafe {
                let taps = table.row_taps.as_ptr().add(first * planned);
                let rises = rises.add(first * planned);
                let mut horizons = [zero; 4];
                for j in 0..planned {
                    let mut coefficients = [zero; 4];
                    for (i, coefficient) in coefficients.iter_mut().enumerate() {
                        let tap = &*taps.add(i * planned + j);
                        let key = _mm256_loadu_ps(keys.offset(*tap.split_delta.get_unchecked(group.residue) as isize));
                        *coefficient = _mm256_mul_ps(_mm256_sub_ps(key, key_p), _mm256_set1_ps(tap.inv_distance));
                    }
                    for (i, (horizon, coefficient)) in horizons.iter_mut().zip(coefficients).enumerate() {
                        let rose = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(coefficient, *horizon)) as u8;
                        *horizon = _mm256_max_ps(*horizon, coefficient);
                        *rises.add(i * planned + j) = rose & active;
                    }
                }
            }
            first += 4;
        }
    }
    let mut march = |first: usize, count: usize| {
        let mut horizons = [zero; 4];
        let mut alive = [active; 4];
        for j in 0..planned {
            for (i, horizon) in horizons.iter_mut().enumerate().take(count) {
                let slot = (first + i) * planned + j;
                // SAFETY: the table holds `planned` row taps per direction.
                let tap = unsafe { table.row_taps.get_unchecked(slot) };
                let lanes = if group.bounded {
                    alive[i] &= lanes_inside_avx2(group, columns, tap, width, height);
                    // Samples that round to the centre pixel are padding, not taps.
                    if tap.inv_distance != 0.0 {
                        taps += alive[i].count_ones() as u64;
                    }
                    alive[i]
                } else {
                    active
                };
                // SAFETY: a bounded group loads only the lanes whose samples are inside the image
                // (lanes still alive). In an unbounded one every active lane's sample is inside,
                // and the eight entries lie within 7 of one of them: inside the layout's padding.
                // Lanes not in `lanes` are never used.
                let key = unsafe {
                    let sample_keys = keys.offset(*tap.split_delta.get_unchecked(group.residue) as isize);
                    if group.bounded {
                        _mm256_maskload_ps(sample_keys, lanes_of(lanes))
                    } else {
                        _mm256_loadu_ps(sample_keys)
                    }
                };
                let coefficient = _mm256_mul_ps(_mm256_sub_ps(key, key_p), _mm256_set1_ps(tap.inv_distance));
                let rose = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(coefficient, *horizon)) as u8;
                *horizon = _mm256_max_ps(*horizon, coefficient);
                // SAFETY: `slot < directions * planned`.
                unsafe { *rose_bits.get_unchecked_mut(slot) = rose & lanes };
            }
        }
    };
    while first + 4 <= directions {
        march(first, 4);
        first += 4;
    }
    while first < directions {
        march(first, 1);
        first += 1;
    }

    // Phase 2: Eq. 3 and 4 in the lanes that rose, in sample order per ray; Eq. 2 per ray, as
    // `Frame::ray_value` does it, summed over directions in order.
    // The samples of an unbounded group lie at most the table's reach below its row: unless that
    // is the last row, no sample is the image's last pixel, whose point has no float after it.
    let points_fit = !group.bounded && group.y + table.reach < height - 1;
    let mut totals = zero;
    for d in 0..directions {
        let mut sum = zero;
        let mut hits = _mm256_setzero_si256();
        for j in 0..planned {
            let slot = d * planned + j;
            // SAFETY: `slot < directions * planned`.
            let rose = unsafe { *rose_bits.get_unchecked(slot) };
            if rose == 0 {
                continue;
            }
            stats.visible_samples += rose.count_ones() as u64;
            // SAFETY: as in phase 1.
            let tap = unsafe { table.row_taps.get_unchecked(slot) };
            let rose_mask = _mm256_castsi256_ps(lanes_of(rose));
            // `Frame::visible_sample`'s arithmetic lane-wise, as the per-pixel AVX2 path has it.
            // The sample's row-major offset is `packed >> 8` (`packed = delta * 256 + d * 16`).
            let sample3 = _mm256_add_epi32(pixel3, _mm256_set1_epi32(3 * (tap.packed >> 8)));
            // Eight scalar loads per component beat the gather instruction here (it is
            // microcoded on AMD's CPUs: 1.1x on the default scene). Lanes that did not rise read
            // pixel 0 and are never counted.
            let sample3 = _mm256_and_si256(sample3, _mm256_castps_si256(rose_mask));
            // SAFETY: the lanes that rose are live, so their samples are pixels of the image; a
            // group whose samples cannot reach the image's last pixel may read a float past each.
            let occluder = unsafe {
                if points_fit {
                    load_points(xyz, sample3)
                } else {
                    [
                        load_lanes(xyz, sample3),
                        load_lanes(xyz.add(1), sample3),
                        load_lanes(xyz.add(2), sample3),
                    ]
                }
            };
            eq3_lanes(
                occluder, position, normal, shaded_b, &eq3_test, rose_mask, &mut sum, &mut hits,
            );
        }
        let value = match frame.params.normalization {
            Normalization::Hits => _mm256_div_ps(sum, _mm256_cvtepi32_ps(_mm256_max_epi32(hits, _mm256_set1_epi32(1)))),
            Normalization::Steps => _mm256_div_ps(sum, _mm256_set1_ps(table.planned)),
        };
        totals = _mm256_add_ps(totals, value);
    }
    stats.taps += taps;
    let mut out = [0f32; HALF];
    // SAFETY: `out` holds exactly one 256-bit vector.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), totals) };
    out
}

impl Frame<'_> {
    /// The rows of one band (from row `y0`) of the note's estimator by the row-vectorised path
    /// ([`Frame::split_groups`], [`seed_group`] with AVX-512, [`seed_group_avx2`]
    /// with AVX2); the other pixels go through [`Frame::wide_seed_pixels`] (AVX-512) or
    /// [`pixel`](crate::kernel::simd::pixel). Every path gives the same bits.
    pub(crate) fn split_seed_rows(
        &self,
        stored: &[Vec3],
        split: &SplitLayout,
        y0: u32,
        rows: &mut [f32],
        stats: &mut AoStats,
    ) {
        let width = self.gbuffer.width as usize;
        let directions = self.table_set.direction_sets[0].len() as f32;
        let mut scratch = Scratch::default();
        let mut row_radii = RowRadii::default();
        let band = rows.len() / width;
        let mut others: Vec<Vec<usize>> = vec![Vec::new(); band];
        for (band_row, (row, others)) in rows.chunks_mut(width).zip(&mut others).enumerate() {
            let y = y0 + band_row as u32;
            let group = |group: &Group<'_>, radii: &[Radius; GROUP]| {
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
                        seed_group(self, stored, &split.values, group, &falloff_b, &mut scratch, stats)
                    } else {
                        seed_group_avx2(self, stored, &split.values, group, &falloff_b, &mut scratch, stats)
                    }
                };
                for lane in (0..GROUP).filter(|lane| group.active & (1 << lane) != 0) {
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
                    // SAFETY: the frame runs at AVX2 at least (the row paths exist only then).
                    row[x] = unsafe { super::pixel(self, &StoredPositions(stored), x as u32, y, stats) };
                }
            }
        }
    }
}
