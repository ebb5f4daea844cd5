//! The row-vectorised paths of the note's estimator (world space, direction term, stored
//! positions): sixteen pixels of one row, four columns apart, in sixteen AVX-512 lanes, or as two
//! halves of eight AVX2 lanes ([`seed_group_avx2`]).
//!
//! The per-pixel rotation repeats every four columns, so pixels four apart share a direction set,
//! and where they also share a radius slot they share a tap table: at each tap, their samples are
//! the same offset away. In the split layout of the keys ([`SplitLayout`](super::SplitLayout)) those
//! samples lie side by side, so the march loads each tap's 16 keys with one contiguous load
//! instead of a gather. With AVX-512, rises are listed and evaluated 16 at a time as in the block
//! path ([`wide`](super::wide)); with AVX2, Eq. 3-4 run in the lanes that rose, tap by tap
//! (AVX2 has no compress to list them). Either way, in sample order per ray, with the scalar path's
//! arithmetic: the results are identical bit for bit.
//!
//! The horizon integral takes the same groups ([`horizon_group`]) over the depths in the split
//! layout: its horizon is a maximum, so each lane's march only has to run the scalar path's
//! operations per sample.

use super::wide::{evaluate_rises, ShadedLanes};
use super::{AoStats, Frame, Normalization, TapTable};
use glam::Vec3;

/// Pixels in one group (one per lane).
pub const GROUP: usize = 16;

/// Largest image (pixels) the path takes: a rise is listed as `sample pixel index * 256 + ray`
/// in 32 bits (ray = direction * 16 + lane).
pub const MAX_PIXELS: usize = 1 << 24;

/// Most directions the path takes (rays per group must fit 8 bits).
pub const MAX_DIRECTIONS: usize = 16;

/// Reusable rise list (one per band task).
#[derive(Default)]
pub struct Scratch {
    rises: Vec<u32>,
    /// The AVX2 path's lanes that rose, per direction and tap.
    rose_bits: Vec<u8>,
}

/// Sixteen pixels of one row, columns `4 * (first + lane) + residue`, that share `table`.
pub struct Group<'t> {
    /// Their tap table.
    pub table: &'t TapTable,
    /// Their column modulo 4.
    pub residue: usize,
    /// Lanes holding a pixel of the group.
    pub active: u16,
    /// Whether some lane's samples may leave the image (its rays then end at the first sample
    /// outside, as in the scalar path, and the group counts its own taps).
    pub bounded: bool,
    /// The row of the pixels and the column of lane 0's.
    pub y: i32,
    pub column: i32,
    /// Split-layout index of lane 0's pixel (into the layout's values, padding included).
    pub split_base: usize,
    /// Their direction set.
    pub set: usize,
}

/// The lanes of `group` (pixels at `columns`) whose sample at `tap` lies inside the image of
/// `width` x `height` pixels: a bounded group's rays end at their first sample outside.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
pub fn lanes_inside(
    group: &Group<'_>,
    columns: std::arch::x86_64::__m512i,
    tap: &super::RowTap,
    width: i32,
    height: i32,
) -> u16 {
    use std::arch::x86_64::*;
    let row = group.y + tap.dy;
    if row < 0 || row >= height {
        return 0;
    }
    let sample_columns = _mm512_add_epi32(columns, _mm512_set1_epi32(tap.dx));
    _mm512_cmpge_epi32_mask(sample_columns, _mm512_setzero_si512())
        & _mm512_cmplt_epi32_mask(sample_columns, _mm512_set1_epi32(width))
}

/// [`lanes_inside`] for eight lanes (pixels at `columns`), with AVX2: bit `l` for lane `l`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn lanes_inside_avx2(
    group: &Group<'_>,
    columns: std::arch::x86_64::__m256i,
    tap: &super::RowTap,
    width: i32,
    height: i32,
) -> u8 {
    use std::arch::x86_64::*;
    let row = group.y + tap.dy;
    if row < 0 || row >= height {
        return 0;
    }
    let sample_columns = _mm256_add_epi32(columns, _mm256_set1_epi32(tap.dx));
    let inside = _mm256_and_si256(
        _mm256_cmpgt_epi32(sample_columns, _mm256_set1_epi32(-1)),
        _mm256_cmpgt_epi32(_mm256_set1_epi32(width), sample_columns),
    );
    _mm256_movemask_ps(_mm256_castsi256_ps(inside)) as u8
}

/// The sum over directions of the per-ray values (Eq. 2's normalisation applied) of every active
/// lane of `group`; its taps and rises are added to `stats`.
///
/// # Safety
/// The CPU must support AVX-512F; every active lane's pixel must be covered and, unless the group
/// is bounded, at least the table's reach from every image edge; the image must have at most
/// [`MAX_PIXELS`] pixels and the table at most [`MAX_DIRECTIONS`] directions.
#[cfg(target_arch = "x86_64")]
pub unsafe fn seed_group(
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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn seed_group_avx512(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
) -> [f32; GROUP] {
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
                let key = _mm512_maskz_loadu_ps(lanes, keys.offset(*tap.split_delta.get_unchecked(residue) as isize));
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

/// [`seed_group`] with AVX2: the group as two halves of eight lanes, each lane's keys loaded
/// contiguously from the split layout as in the AVX-512 path. The march keeps, per tap, the lanes
/// whose sample rose (AVX2 has no compress to list them); then Eq. 3 and 4 run in those lanes
/// for each tap with a rise (as the per-pixel AVX2 path does), tap after tap, so the sums run in
/// sample order per ray and the results are the scalar path's bits.
///
/// # Safety
/// The CPU must support AVX2; otherwise as [`seed_group`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn seed_group_avx2(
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

/// Never called: the AVX2 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn seed_group_avx2(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
) -> [f32; GROUP] {
    let _ = (frame, stored, split_keys, group, falloff_b, scratch, stats);
    unreachable!("the AVX2 path is only selected on x86-64")
}

/// The eight lanes `8 half ..` of [`seed_group_avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn seed_half_avx2(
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
    let lanes_of = |bits: u8| _mm256_castps_si256(super::bitmask::lanes_of(bits));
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
    let eq3_test = super::simd::Eq3Test::new(frame.params.min_cos_angle);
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
                    super::bitmask::load_points(xyz, sample3)
                } else {
                    [
                        super::bitmask::load_lanes(xyz, sample3),
                        super::bitmask::load_lanes(xyz.add(1), sample3),
                        super::bitmask::load_lanes(xyz.add(2), sample3),
                    ]
                }
            };
            super::simd::eq3_lanes(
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

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn seed_group(
    frame: &Frame<'_>,
    stored: &[Vec3],
    split_keys: &[f32],
    group: &Group<'_>,
    falloff_b: &[f32; GROUP],
    scratch: &mut Scratch,
    stats: &mut AoStats,
) -> [f32; GROUP] {
    let _ = (frame, stored, split_keys, group, falloff_b, scratch, stats);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

/// The shaded points of a group for the horizon integral, lane by lane (what
/// [`HorizonMarch`](super::HorizonMarch) holds per pixel); inactive lanes are ignored.
#[derive(Default)]
pub struct HorizonLanes {
    /// View-space position of each lane's shaded point, by axis.
    pub position: [[f32; GROUP]; 3],
    /// Its unit normal, by axis.
    pub normal: [[f32; GROUP]; 3],
    /// Its unit vector towards the eye, by axis.
    pub view: [[f32; GROUP]; 3],
    /// The view-plane x coordinate of each lane's pixel.
    pub plane_x: [f32; GROUP],
    /// The view-plane y coordinate of the row.
    pub plane_y: f32,
    /// The world radius squared, per lane.
    pub radius_sq: [f32; GROUP],
    /// The thickness in world units squared, per lane.
    pub thickness_sq: [f32; GROUP],
    /// `1 / depth` of the shaded point, per lane.
    pub line_scale: [f32; GROUP],
    /// [`HorizonMarch::reach_sq`](super::HorizonMarch), per lane.
    pub reach_sq: [f32; GROUP],
    /// The bitmask's [`TangentPlane`](super::TangentPlane) of each lane, by field (`base`,
    /// `per_dx`, `per_dy`, `other`); unset for the horizon integral.
    pub tangent: [[f32; GROUP]; 4],
    /// [`RiseFloor::scale`](super::RiseFloor) per lane (bitmask only).
    pub floor_scale: [f32; GROUP],
    /// The largest [`RiseFloor::slack`](super::RiseFloor) of the active lanes (bitmask only):
    /// one value per group, so that pass 0's bound has a per-sample factor shared by all lanes.
    pub floor_slack: f32,
}

/// The horizon integral's horizons (cosines, -1 where none) of every active lane of `group`,
/// `horizons[d][lane]` for each direction `d` of its table, from the depths in the split layout:
/// per tap, one contiguous load of the 16 lanes' samples, then [`sample_key`](super::wide::sample_key),
/// the scalar path's arithmetic. Returns the taps taken.
///
/// # Safety
/// The CPU must support AVX-512F; every active lane's pixel must be covered and, unless the group
/// is bounded, at least the table's reach from every image edge; `horizons` must have an entry
/// per direction of the table.
#[cfg(target_arch = "x86_64")]
pub unsafe fn horizon_group(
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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,popcnt")]
unsafe fn horizon_group_avx512<const PERSPECTIVE: bool>(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
) -> u64 {
    use super::wide::{cosine, sample_key, MarchLanes};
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
            // `HorizonMarch::sample_position`'s coordinates, the tap's part computed once.
            let coords_x = _mm512_add_ps(plane_x, _mm512_set1_ps(tap.dx as f32 * step.x));
            let coords_y = _mm512_set1_ps(lanes.plane_y + tap.dy as f32 * step.y);
            let (valid, key) = sample_key::<PERSPECTIVE>(&march, alive, depth, coords_x, coords_y);
            horizon = _mm512_mask_max_ps(horizon, valid, horizon, key);
        }
        _mm512_storeu_ps(out.as_mut_ptr(), cosine(horizon));
    }
    taps
}

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn horizon_group(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
) -> u64 {
    let _ = (frame, split_depth, group, lanes, horizons);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

/// [`horizon_group`] with AVX2: the group as two halves of eight lanes, the same per-lane
/// operations ([`sample_key_avx2`]); `horizons[d][lane]` for the active lanes.
///
/// # Safety
/// The CPU must support AVX2; otherwise as [`horizon_group`].
#[cfg(target_arch = "x86_64")]
pub unsafe fn horizon_group_avx2(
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

/// Never called: the AVX2 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn horizon_group_avx2(
    frame: &Frame<'_>,
    split_depth: &[f32],
    group: &Group<'_>,
    lanes: &HorizonLanes,
    horizons: &mut [[f32; GROUP]],
) -> u64 {
    let _ = (frame, split_depth, group, lanes, horizons);
    unreachable!("the AVX2 path is only selected on x86-64")
}

/// What [`sample_key_avx2`] needs of eight shaded points, lane by lane (one point broadcast, or
/// one per lane): what [`HorizonMarch`](super::HorizonMarch) holds per point.
#[cfg(target_arch = "x86_64")]
pub struct MarchLanes8 {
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
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn horizon_half_avx2<const PERSPECTIVE: bool>(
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
    use super::bitmask::lanes_of;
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
            // `HorizonMarch::sample_position`'s coordinates, the tap's part computed once.
            let coords_x = _mm256_add_ps(plane_x, _mm256_set1_ps(tap.dx as f32 * step.x));
            let coords_y = _mm256_set1_ps(lanes.plane_y + tap.dy as f32 * step.y);
            let (valid, key) = sample_key_avx2::<PERSPECTIVE>(&march, live, depth, coords_x, coords_y);
            horizon = _mm256_blendv_ps(horizon, _mm256_max_ps(horizon, key), valid);
        }
        // `HorizonMarch::cosine`, lane-wise.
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

/// [`sample_key`](super::wide::sample_key) with AVX2, lane sets as vector masks: for the `live`
/// lanes' samples of linear `depth` at view-plane coordinates `coords`, the lanes whose sample
/// counts and its horizon key (meaningful in those lanes only).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn sample_key_avx2<const PERSPECTIVE: bool>(
    lanes: &MarchLanes8,
    live: std::arch::x86_64::__m256,
    depth: std::arch::x86_64::__m256,
    coords_x: std::arch::x86_64::__m256,
    coords_y: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use super::simd::dot3;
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
    // `HorizonMarch::occluder`, lane-wise (see `sample_key`): a background sample has an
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
                _mm256_mul_ps(_mm256_set1_ps(super::TANGENT_EPSILON_SQ), d2),
            ),
        ),
    );
    // `HorizonMarch::key`.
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

/// The visibility of the horizon integral ([`slice_visibility`](super::slice_visibility)) for
/// the 16 lanes of a group at once: the same per-lane operations and sums in direction order, in
/// straight-line code the compiler vectorises over lanes (compiled for AVX-512 or AVX2, as
/// `simd` says).
///
/// # Safety
/// The CPU must support `simd`, at least AVX2.
#[cfg(target_arch = "x86_64")]
pub unsafe fn slice_visibility_lanes(
    dirs: &[glam::Vec2],
    horizons: &[[f32; GROUP]],
    lanes: &HorizonLanes,
    simd: super::SimdLevel,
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
    if simd == super::SimdLevel::Avx512 {
        unsafe { wide(dirs, horizons, lanes) }
    } else {
        unsafe { narrow(dirs, horizons, lanes) }
    }
}

/// [`slice_visibility_lanes`]' body, inlined into each instruction set's entry point.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn slice_visibility_in(dirs: &[glam::Vec2], horizons: &[[f32; GROUP]], lanes: &HorizonLanes) -> [f32; GROUP] {
    let (mut visible_total, mut open_total) = ([0f32; GROUP], [0f32; GROUP]);
    for (dir, horizon) in dirs.iter().zip(horizons) {
        for l in 0..GROUP {
            let view = Vec3::new(lanes.view[0][l], lanes.view[1][l], lanes.view[2][l]);
            let normal = Vec3::new(lanes.normal[0][l], lanes.normal[1][l], lanes.normal[2][l]);
            let (visible, open) = super::half_slice(dir.x, dir.y, horizon[l], view, normal);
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

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn slice_visibility_lanes(
    dirs: &[glam::Vec2],
    horizons: &[[f32; GROUP]],
    lanes: &HorizonLanes,
    simd: super::SimdLevel,
) -> [f32; GROUP] {
    let _ = (dirs, horizons, lanes, simd);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

/// One image row of `depth` in the split layout: its [`horizon_key`](super::horizon_key)s
/// (`Some(perspective)`), written to `keys` (row-major, when given) and to `split` (the row's four
/// sub-rows of `quarter` entries; padding entries get the background key), or the depths
/// themselves (`None`; padding entries infinite), in one pass; `coverage[residue * groups + g]`
/// gets which lanes of group `g` of each sub-row are covered (`groups = quarter.div_ceil(16)`).
///
/// # Safety
/// The CPU must support AVX-512F; `keys`, when given, has `depth.len()` entries,
/// `split.len() == 4 * quarter` with `quarter == depth.len().div_ceil(4)`, and
/// `coverage.len() == 4 * groups`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub unsafe fn split_row(
    depth: &[f32],
    mut keys: Option<&mut [f32]>,
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
) {
    use std::arch::x86_64::*;
    debug_assert!(keys.as_ref().is_none_or(|keys| keys.len() == depth.len()));
    debug_assert!(split.len() == 4 * quarter && quarter == depth.len().div_ceil(4));
    let groups = quarter.div_ceil(GROUP);
    debug_assert!(coverage.len() == 4 * groups);
    let width = depth.len();
    let perspective = key_projection == Some(true);
    let background = _mm512_set1_ps(match key_projection {
        Some(perspective) => super::horizon_key(f32::INFINITY, perspective),
        None => f32::INFINITY,
    });
    let exponent = _mm512_set1_epi32(0x7f80_0000);
    let one = _mm512_set1_ps(1.0);
    let key_of = |d: __m512| {
        if key_projection.is_none() {
            return d;
        }
        // Finite: the exponent bits are not all ones.
        let finite =
            _mm512_cmp_epi32_mask::<_MM_CMPINT_NE>(_mm512_and_si512(_mm512_castps_si512(d), exponent), exponent);
        // Most vectors of a sparse frame are all background: no division for them.
        let key = if perspective && finite == 0 {
            background
        } else if perspective {
            _mm512_div_ps(one, d)
        } else {
            _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(d), _mm512_set1_epi32(i32::MIN)))
        };
        _mm512_mask_blend_ps(finite, background, key)
    };
    // Picks elements r, r + 4, ..., r + 28 of a 32-element pair into the low eight lanes.
    let pick = |residue: i32| {
        _mm512_setr_epi32(
            residue,
            residue + 4,
            residue + 8,
            residue + 12,
            residue + 16,
            residue + 20,
            residue + 24,
            residue + 28,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        )
    };
    let picks = [pick(0), pick(1), pick(2), pick(3)];
    let halves = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23);
    let mut column = 0;
    while column < width {
        // 64 columns, the last chunk masked; masked lanes read nothing and hold background.
        let mut chunk = [background; 4];
        for (v, vector) in chunk.iter_mut().enumerate() {
            let start = column + 16 * v;
            if start < width {
                let lanes = (width - start).min(16);
                let mask: __mmask16 = if lanes == 16 { 0xFFFF } else { (1u16 << lanes) - 1 };
                // SAFETY: the masked lanes lie inside the row.
                let d = unsafe { _mm512_mask_loadu_ps(_mm512_set1_ps(f32::INFINITY), mask, depth.as_ptr().add(start)) };
                *vector = key_of(d);
                if let Some(keys) = keys.as_deref_mut() {
                    // SAFETY: as above.
                    unsafe { _mm512_mask_storeu_ps(keys.as_mut_ptr().add(start), mask, *vector) };
                }
            }
        }
        let m = column / 4;
        let lanes = (quarter - m).min(16);
        let mask: __mmask16 = if lanes == 16 { 0xFFFF } else { (1u16 << lanes) - 1 };
        for (residue, pick) in picks.iter().enumerate() {
            let low = _mm512_permutex2var_ps(chunk[0], *pick, chunk[1]);
            let high = _mm512_permutex2var_ps(chunk[2], *pick, chunk[3]);
            let sub_row = _mm512_permutex2var_ps(low, halves, high);
            // SAFETY: the masked lanes lie inside the sub-row.
            unsafe { _mm512_mask_storeu_ps(split.as_mut_ptr().add(residue * quarter + m), mask, sub_row) };
            // Covered: keys other than the background's, or finite depths (`GBuffer::is_covered`).
            coverage[residue * groups + m / GROUP] = match key_projection {
                Some(_) => _mm512_mask_cmp_ps_mask::<_CMP_NEQ_OQ>(mask, sub_row, background),
                None => _mm512_mask_cmp_ps_mask::<_CMP_LT_OQ>(mask, _mm512_abs_ps(sub_row), background),
            };
        }
        column += 64;
    }
}

/// [`split_row`] without SIMD: the same entries and coverage bits.
///
/// # Panics
/// If the slices do not have the sizes [`split_row`] requires.
pub fn split_row_portable(
    depth: &[f32],
    keys: Option<&mut [f32]>,
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
) {
    split_row_prepare(depth, split, coverage, quarter, key_projection);
    split_row_columns(depth, keys, split, coverage, quarter, key_projection, 0);
}

/// Checks the sizes and fills `split` with the background, `coverage` with zeros.
fn split_row_prepare(
    depth: &[f32],
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
) {
    assert!(split.len() == 4 * quarter && quarter == depth.len().div_ceil(4));
    assert!(coverage.len() == 4 * quarter.div_ceil(GROUP));
    split.fill(split_background(key_projection));
    coverage.fill(0);
}

/// The background entry of the split layout: its key, or an infinite depth.
fn split_background(key_projection: Option<bool>) -> f32 {
    match key_projection {
        Some(perspective) => super::horizon_key(f32::INFINITY, perspective),
        None => f32::INFINITY,
    }
}

/// [`split_row_portable`]'s work for the columns from `first_column` on (the rest prepared).
#[allow(clippy::too_many_arguments)]
fn split_row_columns(
    depth: &[f32],
    mut keys: Option<&mut [f32]>,
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
    first_column: usize,
) {
    let groups = quarter.div_ceil(GROUP);
    let background = split_background(key_projection);
    for (column, &d) in depth.iter().enumerate().skip(first_column) {
        let value = match key_projection {
            Some(perspective) => super::horizon_key(d, perspective),
            None => d,
        };
        if let Some(keys) = keys.as_deref_mut() {
            keys[column] = value;
        }
        let (residue, entry) = (column % 4, column / 4);
        split[residue * quarter + entry] = value;
        // `split_row`'s ordered comparisons: a NaN is never covered.
        let covered = match key_projection {
            Some(_) => !value.is_nan() && value != background,
            None => value.abs() < background,
        };
        if covered {
            coverage[residue * groups + entry / GROUP] |= 1 << (entry % GROUP);
        }
    }
}

/// [`split_row`] with AVX2: 32 columns at a time (the four residues' eight entries each by a
/// permutation and a 4 x 4 transposition of pairs), the last partial chunk column by column.
/// The same entries and coverage bits.
///
/// # Safety
/// The CPU must support AVX2.
///
/// # Panics
/// If the slices do not have the sizes [`split_row`] requires.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub unsafe fn split_row_avx2(
    depth: &[f32],
    mut keys: Option<&mut [f32]>,
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
) {
    use std::arch::x86_64::*;
    split_row_prepare(depth, split, coverage, quarter, key_projection);
    if let Some(keys) = keys.as_deref() {
        assert_eq!(keys.len(), depth.len());
    }
    let groups = quarter.div_ceil(GROUP);
    let background = _mm256_set1_ps(split_background(key_projection));
    let exponent = _mm256_set1_epi32(0x7f80_0000);
    let one = _mm256_set1_ps(1.0);
    let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
    let key_of = |d: __m256| {
        let Some(perspective) = key_projection else {
            return d;
        };
        // Finite: the exponent bits are not all ones.
        let bits = _mm256_castps_si256(d);
        let infinite = _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(bits, exponent), exponent));
        let key = if perspective {
            _mm256_div_ps(one, d)
        } else {
            _mm256_xor_ps(d, _mm256_set1_ps(-0.0))
        };
        _mm256_blendv_ps(key, background, infinite)
    };
    let covered = |v: __m256| {
        let mask = match key_projection {
            Some(_) => _mm256_cmp_ps::<_CMP_NEQ_OQ>(v, background),
            None => _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(v, abs_mask), background),
        };
        _mm256_movemask_ps(mask) as u16
    };
    // Columns c, c + 4 of each residue side by side: [r0 r0 r1 r1 r2 r2 r3 r3].
    let pairs = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
    let chunks = depth.len() / 32;
    for chunk in 0..chunks {
        let column = 32 * chunk;
        let mut vectors = [_mm256_setzero_ps(); 4];
        for (v, vector) in vectors.iter_mut().enumerate() {
            // SAFETY: `column + 8 v + 8 <= depth.len()` (whole chunks only), and `keys`, when
            // given, has as many entries.
            unsafe {
                let key = key_of(_mm256_loadu_ps(depth.as_ptr().add(column + 8 * v)));
                if let Some(keys) = keys.as_deref_mut() {
                    _mm256_storeu_ps(keys.as_mut_ptr().add(column + 8 * v), key);
                }
                *vector = _mm256_permutevar8x32_ps(key, pairs);
            }
        }
        let [a, b, c, d] = vectors.map(|v| _mm256_castps_pd(v));
        // Pairs of residue 0 and 2 of a and b, then of c and d; residue 1 and 3 likewise.
        let (even_ab, odd_ab) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
        let (even_cd, odd_cd) = (_mm256_unpacklo_pd(c, d), _mm256_unpackhi_pd(c, d));
        let sub_rows = [
            _mm256_permute2f128_pd::<0x20>(even_ab, even_cd),
            _mm256_permute2f128_pd::<0x20>(odd_ab, odd_cd),
            _mm256_permute2f128_pd::<0x31>(even_ab, even_cd),
            _mm256_permute2f128_pd::<0x31>(odd_ab, odd_cd),
        ];
        let entry = 8 * chunk;
        for (residue, sub_row) in sub_rows.into_iter().enumerate() {
            let sub_row = _mm256_castpd_ps(sub_row);
            // SAFETY: `entry + 8 <= quarter` (whole chunks only).
            unsafe { _mm256_storeu_ps(split.as_mut_ptr().add(residue * quarter + entry), sub_row) };
            coverage[residue * groups + entry / GROUP] |= covered(sub_row) << (entry % GROUP);
        }
    }
    split_row_columns(depth, keys, split, coverage, quarter, key_projection, 32 * chunks);
}

/// Never called: the AVX2 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn split_row_avx2(
    depth: &[f32],
    keys: Option<&mut [f32]>,
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
) {
    let _ = (depth, keys, split, coverage, quarter, key_projection);
    unreachable!("the AVX2 path is only selected on x86-64")
}

/// Never called: the AVX-512 path is only selected on x86-64.
#[cfg(not(target_arch = "x86_64"))]
pub unsafe fn split_row(
    depth: &[f32],
    keys: Option<&mut [f32]>,
    split: &mut [f32],
    coverage: &mut [u16],
    quarter: usize,
    key_projection: Option<bool>,
) {
    let _ = (depth, keys, split, coverage, quarter, key_projection);
    unreachable!("the AVX-512 path is only selected on x86-64")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::SimdLevel;

    /// A row with every kind of depth the layout must sort: finite of both signs, zeros of both
    /// signs, infinities, NaN, subnormals.
    fn awkward_row(width: usize) -> Vec<f32> {
        let specials = [
            1.5,
            f32::INFINITY,
            0.25,
            -2.0,
            f32::NAN,
            0.0,
            -0.0,
            f32::NEG_INFINITY,
            1e-40,
            3e38,
            7.0,
        ];
        (0..width)
            .map(|column| {
                if column % 3 == 0 {
                    specials[column % specials.len()]
                } else {
                    1.0 + column as f32 * 0.01
                }
            })
            .collect()
    }

    /// `(keys, split, coverage)` of one row by `build`.
    fn split_by(
        depth: &[f32],
        key_projection: Option<bool>,
        build: impl Fn(&[f32], Option<&mut [f32]>, &mut [f32], &mut [u16], usize, Option<bool>),
    ) -> (Vec<u32>, Vec<u32>, Vec<u16>) {
        let quarter = depth.len().div_ceil(4);
        // Filled with garbage: every entry must be written.
        let mut keys = vec![-9.0f32; depth.len()];
        let mut split = vec![-9.0f32; 4 * quarter];
        let mut coverage = vec![0xAAAAu16; 4 * quarter.div_ceil(GROUP)];
        let keys_arg = key_projection.map(|_| keys.as_mut_slice());
        build(depth, keys_arg, &mut split, &mut coverage, quarter, key_projection);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (bits(&keys), bits(&split), coverage)
    }

    #[test]
    fn simd_split_rows_equal_the_portable_one() {
        let level = SimdLevel::detected();
        for width in [1, 3, 4, 31, 32, 33, 64, 97, 130, 203] {
            let depth = awkward_row(width);
            for key_projection in [None, Some(true), Some(false)] {
                let portable = split_by(&depth, key_projection, split_row_portable);
                // The layout by its definition: pixel x at (x % 4) * quarter + x / 4.
                let quarter = width.div_ceil(4);
                for (x, &d) in depth.iter().enumerate() {
                    let expected = match key_projection {
                        Some(perspective) => super::super::horizon_key(d, perspective),
                        None => d,
                    };
                    assert_eq!(portable.1[(x % 4) * quarter + x / 4], expected.to_bits(), "{width} {x}");
                }
                #[cfg(target_arch = "x86_64")]
                {
                    if level >= SimdLevel::Avx2 {
                        // SAFETY: the CPU has AVX2.
                        let avx2 = split_by(&depth, key_projection, |a, b, c, d, e, f| unsafe {
                            split_row_avx2(a, b, c, d, e, f)
                        });
                        assert_eq!(avx2, portable, "AVX2, width {width}, {key_projection:?}");
                    }
                    if level == SimdLevel::Avx512 {
                        // SAFETY: the CPU has AVX-512F.
                        let wide = split_by(&depth, key_projection, |a, b, c, d, e, f| unsafe {
                            split_row(a, b, c, d, e, f)
                        });
                        assert_eq!(wide, portable, "AVX-512, width {width}, {key_projection:?}");
                    }
                }
                let _ = level;
            }
        }
    }
}
