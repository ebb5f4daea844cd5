//! The row layout of the SIMD paths: sixteen pixels of one image row, four columns apart,
//! marched together in the lanes of one vector ([`Group`]). The per-pixel rotation repeats every
//! four columns, so pixels four apart share a direction set, and where they also share a radius
//! slot they share a tap table: at each tap their samples are the same offset away. In the split
//! layout of the depths or keys ([`SplitLayout`]) those samples lie side by side, so each tap's
//! sixteen samples are one contiguous load instead of a gather.

use crate::directions::set_index;
use crate::kernel::frame::{horizon_key, Frame, Radius};
use crate::kernel::taps::{radius_slot, RowTap, TapTable, RADIUS_QUANTUM};
use crate::kernel::SimdLevel;
use crate::params::RadiusMode;
use rayon::prelude::*;

/// Pixels in one group (one per lane).
pub(crate) const GROUP: usize = 16;

/// Largest image (pixels) the path takes: a rise is listed as `sample pixel index * 256 + ray`
/// in 32 bits (ray = direction * 16 + lane).
pub(crate) const MAX_PIXELS: usize = 1 << 24;

/// Most directions the path takes (rays per group must fit 8 bits).
pub(crate) const MAX_DIRECTIONS: usize = 16;

/// Entries of padding before and after the split layout's values: a load of a group's eight
/// (AVX2) entries at a tap where one lane's sample is inside the image stays inside the buffer,
/// so interior groups load whole vectors (AVX2's masked load is slow on some CPUs: 1.45x on the
/// note's estimator on an AVX2-only EPYC, BENCHMARKS.md) and only mask what they use.
pub(crate) const SPLIT_PAD: usize = 16;

/// Rows per task of the row-vectorised path.
pub(crate) const SPLIT_BAND: usize = 8;

/// Fewest pixels of one tap table that the row-vectorised path takes as a group (its cost per
/// group does not depend on how many lanes are active).
pub(crate) const MIN_GROUP_LANES: u32 = 4;

/// A per-pixel value (horizon keys, or depths) in the *split* layout: each image row as four sub-rows of
/// `quarter = ceil(width / 4)` entries, sub-row `r` holding the columns `x = r (mod 4)` in order,
/// i.e. pixel `(x, y)` at `(4 y + x % 4) * quarter + x / 4`. Pixels four columns apart share a
/// direction set (the rotation pattern repeats every four columns), so sixteen of them with the
/// same tap table find the samples of each tap side by side here: one contiguous load where the
/// row-major layout needs a gather.
pub(crate) struct SplitLayout {
    /// The entries, after [`SPLIT_PAD`] padding entries (and followed by as many).
    pub(crate) values: Vec<f32>,
    pub(crate) quarter: usize,
    /// Which lanes of each group of 16 entries of each sub-row are covered pixels:
    /// `coverage[sub_row * groups + g]`, `groups = quarter.div_ceil(16)` (read instead of the
    /// values themselves to skip the background, most of a sparse frame).
    pub(crate) coverage: Vec<u16>,
}

impl SplitLayout {
    /// The horizon keys of `depth` (`width` per row) in both layouts, in one pass: row-major into
    /// `keys` (resized) and split (returned, in the buffer `values`; padding entries are
    /// background).
    ///
    /// Built with AVX-512 when `simd` is that level.
    ///
    /// # Safety
    /// `simd` must not exceed what the CPU supports.
    pub(crate) unsafe fn keys(
        depth: &[f32],
        width: usize,
        perspective: bool,
        keys: &mut Vec<f32>,
        values: Vec<f32>,
        simd: SimdLevel,
    ) -> SplitLayout {
        let width = width.max(1);
        keys.resize(depth.len(), 0.0);
        // SAFETY: forwarded from the caller.
        unsafe {
            SplitLayout::build(
                depth,
                width,
                Some(keys.par_chunks_mut(width)),
                Some(perspective),
                values,
                simd,
            )
        }
    }

    /// The depths themselves in the split layout (in the buffer `values`; padding entries
    /// infinite): what the row paths of the visibility estimators sample; built with AVX-512 when
    /// `simd` is that level.
    ///
    /// # Safety
    /// `simd` must not exceed what the CPU supports.
    pub(crate) unsafe fn depth(depth: &[f32], width: usize, values: Vec<f32>, simd: SimdLevel) -> SplitLayout {
        // SAFETY: forwarded from the caller.
        unsafe {
            SplitLayout::build(
                depth,
                width.max(1),
                None::<rayon::slice::ChunksMut<'_, f32>>,
                None,
                values,
                simd,
            )
        }
    }

    /// Built with the widest of AVX-512 and AVX2 that `simd` allows.
    ///
    /// # Safety
    /// `simd` must not exceed what the CPU supports; `keys` (when given) yields one row of
    /// `width` per row of `depth`.
    pub(crate) unsafe fn build<'k>(
        depth: &[f32],
        width: usize,
        keys: Option<impl IndexedParallelIterator<Item = &'k mut [f32]>>,
        key_projection: Option<bool>,
        mut split: Vec<f32>,
        simd: SimdLevel,
    ) -> SplitLayout {
        let quarter = width.div_ceil(4);
        let groups = quarter.div_ceil(GROUP);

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
                SimdLevel::Avx512 => unsafe { split_row(depth_row, keys, split, coverage, quarter, key_projection) },
                SimdLevel::Avx2 => unsafe { split_row_avx2(depth_row, keys, split, coverage, quarter, key_projection) },
                SimdLevel::Scalar => split_row_portable(depth_row, keys, split, coverage, quarter, key_projection),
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
    pub(crate) fn covered(&self, sub_row: usize, first: usize) -> u16 {
        self.coverage[sub_row * self.quarter.div_ceil(GROUP) + first / GROUP]
    }
}

/// The integration radius of each pixel of one row ([`Frame::row_radii`]): pixel radius, world
/// radius and radius slot.
#[derive(Default)]
pub(crate) struct RowRadii {
    pub(crate) pixels: Vec<f32>,
    pub(crate) world: Vec<f32>,
    pub(crate) slots: Vec<u32>,
}

impl RowRadii {
    pub(crate) fn resize(&mut self, width: usize) {
        self.pixels.resize(width, 0.0);
        self.world.resize(width, 0.0);
        self.slots.resize(width, 0);
    }
}

/// Sixteen pixels of one row, columns `4 * (first + lane) + residue`, that share `table`.
pub(crate) struct Group<'t> {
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

/// The shaded points of a group for the horizon integral, lane by lane (what
/// [`VisibilityMarch`](crate::kernel::spec::march::VisibilityMarch) holds per pixel); inactive lanes are ignored.
#[derive(Default)]
pub(crate) struct HorizonLanes {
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
    /// [`VisibilityMarch::reach_sq`](crate::kernel::spec::march::VisibilityMarch), per lane.
    pub reach_sq: [f32; GROUP],
    /// The bitmask's [`TangentPlane`](crate::kernel::spec::march::TangentPlane) of each lane, by field (`base`,
    /// `per_dx`, `per_dy`, `other`); unset for the horizon integral.
    pub tangent: [[f32; GROUP]; 4],
    /// [`RiseFloor::scale`](crate::kernel::simd::bitmask::RiseFloor) per lane (bitmask only).
    pub floor_scale: [f32; GROUP],
    /// The largest [`RiseFloor::slack`](crate::kernel::simd::bitmask::RiseFloor) of the active lanes (bitmask only):
    /// one value per group, so that pass 0's bound has a per-sample factor shared by all lanes.
    pub floor_slack: f32,
}

impl Frame<'_> {
    /// The integration radius ([`Frame::radius_at`]) and radius slot of every covered pixel of
    /// one row of linear depths (the other entries are left as they were): eight at a time with
    /// AVX2, with the scalar path's operations in its order, so the same bits.
    pub(crate) fn row_radii(&self, depth: &[f32], out: &mut RowRadii) {
        out.resize(depth.len());
        let mut done = 0;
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
    #[target_feature(enable = "avx2")]
    pub(crate) unsafe fn row_radii_avx2(&self, depth: &[f32], out: &mut RowRadii) -> usize {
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

    /// The groups of one image row `y` for the row paths (this module): the covered
    /// pixels (`split`'s coverage) of each residue class of the columns (mod 4), sixteen at a
    /// time; those with the same radius slot (hence tap table) form a group when there are at
    /// least [`MIN_GROUP_LANES`] of them (near the edges, a bounded one), passed to `group` with
    /// every lane's radius. The columns of the other covered pixels are pushed to `others`.
    pub(crate) fn split_groups(
        &self,
        split: &SplitLayout,
        y: u32,
        mut group: impl FnMut(&Group<'_>, &[Radius; GROUP]),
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
            for first in (0..count).step_by(GROUP) {
                let lanes = (count - first).min(GROUP);
                let column = |lane: usize| 4 * (first + lane) + residue;
                let mut slots = [usize::MAX; GROUP];
                let mut radii = [Radius {
                    pixels: 0.0,
                    world: 0.0,
                }; GROUP];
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
                        &Group {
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
}

/// The lanes of `group` (pixels at `columns`) whose sample at `tap` lies inside the image of
/// `width` x `height` pixels: a bounded group's rays end at their first sample outside.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn lanes_inside(
    group: &Group<'_>,
    columns: std::arch::x86_64::__m512i,
    tap: &RowTap,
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
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn lanes_inside_avx2(
    group: &Group<'_>,
    columns: std::arch::x86_64::__m256i,
    tap: &RowTap,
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

/// One image row of `depth` in the split layout: its [`horizon_key`]s
/// (`Some(perspective)`), written to `keys` (row-major, when given) and to `split` (the row's four
/// sub-rows of `quarter` entries; padding entries get the background key), or the depths
/// themselves (`None`; padding entries infinite), in one pass; `coverage[residue * groups + g]`
/// gets which lanes of group `g` of each sub-row are covered (`groups = quarter.div_ceil(16)`).
///
/// # Safety
/// The CPU must support AVX-512F; `keys`, when given, has `depth.len()` entries,
/// `split.len() == 4 * quarter` with `quarter == depth.len().div_ceil(4)`, and
/// `coverage.len() == 4 * groups`.
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn split_row(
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
        Some(perspective) => horizon_key(f32::INFINITY, perspective),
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
pub(crate) fn split_row_portable(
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
pub(crate) fn split_row_prepare(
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
pub(crate) fn split_background(key_projection: Option<bool>) -> f32 {
    match key_projection {
        Some(perspective) => horizon_key(f32::INFINITY, perspective),
        None => f32::INFINITY,
    }
}

/// [`split_row_portable`]'s work for the columns from `first_column` on (the rest prepared).
#[allow(clippy::too_many_arguments)]
pub(crate) fn split_row_columns(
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
            Some(perspective) => horizon_key(d, perspective),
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
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn split_row_avx2(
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
                        Some(perspective) => horizon_key(d, perspective),
                        None => d,
                    };
                    assert_eq!(portable.1[(x % 4) * quarter + x / 4], expected.to_bits(), "{width} {x}");
                }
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
