//! Lane helpers shared by the SIMD paths: broadcasts, dot products and selections of
//! three-component vectors in 8 (AVX2) or 16 (AVX-512) lanes, the gathers by scalar loads, and
//! lane masks from bits. Every helper keeps glam's scalar order of operations, so that the paths
//! built on them compute the specification's bits.

use crate::kernel::taps::LANES;
use glam::Vec3;
use std::arch::x86_64::*;

/// `v` broadcast to all lanes, one vector per component.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn splat3(v: Vec3) -> [std::arch::x86_64::__m256; 3] {
    use std::arch::x86_64::_mm256_set1_ps;
    [_mm256_set1_ps(v.x), _mm256_set1_ps(v.y), _mm256_set1_ps(v.z)]
}

/// Lane-wise `(a.x b.x + a.y b.y) + a.z b.z`: glam's scalar `Vec3::dot`, in its order.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn dot3(a: [std::arch::x86_64::__m256; 3], b: [std::arch::x86_64::__m256; 3]) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::{_mm256_add_ps, _mm256_mul_ps};
    _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(a[0], b[0]), _mm256_mul_ps(a[1], b[1])),
        _mm256_mul_ps(a[2], b[2]),
    )
}

/// `base[index[l]]` for the eight lanes: what `_mm256_i32gather_ps` does, by eight scalar loads,
/// which are faster than the gather instruction on every CPU the project measured (BENCHMARKS.md,
/// "What bounds each estimator"; the gather is slow on many x86 CPUs).
///
/// # Safety
/// Every `base + index[l]` must be readable.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn load_lanes(base: *const f32, index: __m256i) -> __m256 {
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
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn load_points(base: *const f32, index: __m256i) -> [__m256; 3] {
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
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn sub3(a: [__m256; 3], b: [__m256; 3]) -> [__m256; 3] {
    [
        _mm256_sub_ps(a[0], b[0]),
        _mm256_sub_ps(a[1], b[1]),
        _mm256_sub_ps(a[2], b[2]),
    ]
}

/// Lane-wise `a + b * s` (glam's `a + b * s`, unfused).
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn add_scaled3(a: [__m256; 3], b: [__m256; 3], s: __m256) -> [__m256; 3] {
    [
        _mm256_add_ps(a[0], _mm256_mul_ps(b[0], s)),
        _mm256_add_ps(a[1], _mm256_mul_ps(b[1], s)),
        _mm256_add_ps(a[2], _mm256_mul_ps(b[2], s)),
    ]
}

/// `a` where `mask` is set, `b` elsewhere, per component.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn select3(mask: __m256, a: [__m256; 3], b: [__m256; 3]) -> [__m256; 3] {
    [
        _mm256_blendv_ps(b[0], a[0], mask),
        _mm256_blendv_ps(b[1], a[1], mask),
        _mm256_blendv_ps(b[2], a[2], mask),
    ]
}

/// The lanes whose bit is set in `bits` (bit `l` for lane `l`), as a mask.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn lanes_of(bits: u8) -> __m256 {
    // SAFETY: each entry of the table is one 256-bit vector.
    unsafe { _mm256_loadu_ps(LANE_MASKS[bits as usize].as_ptr() as *const f32) }
}

/// [`lanes_of`] for every byte: one load instead of a broadcast, an and and a compare (8 KB).
pub(crate) static LANE_MASKS: [[i32; LANES]; 256] = {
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

/// The sum of the eight lanes of `values`.
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) fn lane_sum(values: __m256i) -> i32 {
    let quad = _mm_add_epi32(_mm256_castsi256_si128(values), _mm256_extracti128_si256::<1>(values));
    let pair = _mm_add_epi32(quad, _mm_unpackhi_epi64(quad, quad));
    _mm_cvtsi128_si32(_mm_add_epi32(pair, _mm_shuffle_epi32::<0b01>(pair)))
}

/// Lane-wise `(a.x b.x + a.y b.y) + a.z b.z`, 16 lanes.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn dot3_16(a: [__m512; 3], b: [__m512; 3]) -> __m512 {
    _mm512_add_ps(
        _mm512_add_ps(_mm512_mul_ps(a[0], b[0]), _mm512_mul_ps(a[1], b[1])),
        _mm512_mul_ps(a[2], b[2]),
    )
}

/// Lane-wise `a - b`, 16 lanes.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn sub3_16(a: [__m512; 3], b: [__m512; 3]) -> [__m512; 3] {
    [
        _mm512_sub_ps(a[0], b[0]),
        _mm512_sub_ps(a[1], b[1]),
        _mm512_sub_ps(a[2], b[2]),
    ]
}

/// Lane-wise `a + b * s` (unfused), 16 lanes.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn add_scaled3_16(a: [__m512; 3], b: [__m512; 3], s: __m512) -> [__m512; 3] {
    [
        _mm512_add_ps(a[0], _mm512_mul_ps(b[0], s)),
        _mm512_add_ps(a[1], _mm512_mul_ps(b[1], s)),
        _mm512_add_ps(a[2], _mm512_mul_ps(b[2], s)),
    ]
}

/// `a` in the lanes of `mask`, `b` elsewhere, per component, 16 lanes.
#[target_feature(enable = "avx512f")]
#[inline]
pub(crate) fn select3_16(mask: __mmask16, a: [__m512; 3], b: [__m512; 3]) -> [__m512; 3] {
    [
        _mm512_mask_mov_ps(b[0], mask, a[0]),
        _mm512_mask_mov_ps(b[1], mask, a[1]),
        _mm512_mask_mov_ps(b[2], mask, a[2]),
    ]
}
