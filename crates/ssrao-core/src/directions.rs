//! Screen-space direction layouts (Eq. 1).
//!
//! Directions are unit vectors in pixel space with x to the right and y **down** the rows.

use crate::params::{AoParams, DirectionLayout};
use glam::Vec2;

/// The 4x4 interleaved (Bayer) pattern used for the per-pixel rotation; values 0..16 spread so
/// that any 2x2 block covers four well-separated rotations.
pub const ROTATION_PATTERN: [[u32; 4]; 4] = [[0, 8, 2, 10], [12, 4, 14, 6], [3, 11, 1, 9], [15, 7, 13, 5]];

/// Number of distinct rotations of the per-pixel pattern.
pub const ROTATION_COUNT: usize = 16;

/// Half-width of the author's square: `hw = max(1, num_samples / 8)`.
pub fn square_half_width(num_samples: u32) -> i32 {
    (num_samples / 8).max(1) as i32
}

/// The author's square-perimeter layout: every integer point `(i, j)` with `max(|i|, |j|) = hw`
/// except the horizontal-axis pair `(+-hw, 0)`, normalised. That is `8 hw - 2` rays, the count the
/// author's shader divides by; the set is symmetric under both mirror axes.
pub fn square_perimeter(num_samples: u32) -> Vec<Vec2> {
    let hw = square_half_width(num_samples);
    let mut out = Vec::with_capacity(8 * hw as usize);
    for j in -hw..=hw {
        for i in -hw..=hw {
            let on_perimeter = i.abs() == hw || j.abs() == hw;
            let horizontal_axis = j == 0;
            if on_perimeter && !horizontal_axis {
                out.push(Vec2::new(i as f32, j as f32).normalize());
            }
        }
    }
    out
}

/// `count` directions at angles `offset + 2 pi k / count`. For a zero offset and an even count the
/// set is built mirror-exact (`(x, y)` and `(-x, y)` both present bit for bit), so a symmetric scene
/// gives a symmetric image.
pub fn even(count: u32, offset: f64) -> Vec<Vec2> {
    let n = count as usize;
    let step = std::f64::consts::TAU / count as f64;
    let snap = |v: f64| if v.abs() < 1e-12 { 0.0 } else { v as f32 };
    let mut dirs: Vec<Vec2> = (0..n)
        .map(|k| {
            let (s, c) = (offset + step * k as f64).sin_cos();
            Vec2::new(snap(c), snap(s))
        })
        .collect();
    if offset == 0.0 && n.is_multiple_of(2) {
        // Angle pi - theta_k is index n/2 - k (mod n): copy the mirror exactly.
        for k in 0..n {
            let mirror = (n + n / 2 - k) % n;
            if k < mirror {
                dirs[mirror] = Vec2::new(-dirs[k].x, dirs[k].y);
            }
        }
    }
    dirs
}

/// The direction sets a frame needs: one set, or [`ROTATION_COUNT`] sets when rotating per pixel
/// (set `r` is rotated by `r / 16` of the angular spacing).
pub fn direction_sets(params: &AoParams) -> Vec<Vec<Vec2>> {
    match params.layout {
        DirectionLayout::SquarePerimeter => vec![square_perimeter(params.directions)],
        DirectionLayout::Even if params.rotate_per_pixel => {
            let spacing = std::f64::consts::TAU / params.directions as f64;
            (0..ROTATION_COUNT)
                .map(|r| even(params.directions, spacing * r as f64 / ROTATION_COUNT as f64))
                .collect()
        }
        DirectionLayout::Even => vec![even(params.directions, 0.0)],
    }
}

/// Per direction set, its rank (in sixteenths) among the step offsets: set `r` moves each sample
/// by `0.5 - (STEP_JITTER_RANK[r] + 0.5) / 16` of its step ([`step_jitter`]). Seen in the image
/// the ranks form a second 4x4 pattern, `Q[y & 3][x & 3]` with
/// `Q = [[0, 7, 9, 14], [13, 10, 4, 3], [6, 1, 15, 8], [11, 12, 2, 5]]`: `4 A + B` for two
/// orthogonal Latin squares `A`, `B` whose aligned 2x2 blocks also hold every symbol, so each row,
/// column and aligned 2x2 block holds one rank of each quarter (a [1 2 1] / 4 blur in both axes averages it to
/// exactly its mean), and uncorrelated with the rotations' `ROTATION_PATTERN`, so that
/// neighbouring pixels sample both different directions and different distances.
pub const STEP_JITTER_RANK: [u32; ROTATION_COUNT] = [0, 15, 9, 6, 10, 5, 3, 12, 7, 8, 14, 1, 13, 2, 4, 11];

/// The step offset of direction set `set` (of `sets`), as a fraction `f` in `(0, 1)`: each
/// sample moves by `(0.5 - f)` of its step ([`crate::tap_distances_jittered`]). 0 for a single
/// set (no per-pixel rotation: every pixel samples the same distances, as the author's shader
/// does), else `(STEP_JITTER_RANK[set] + 0.5) / 16`.
///
/// Without it every pixel samples the same distances, so the occlusion of an occluder edge
/// changes by a step wherever the edge crosses a sample distance: bands parallel to the edge,
/// one step apart (6 pixels at 4K). Offsetting the samples by a 4x4 pattern stratifies each step
/// over 16 neighbouring pixels (the offsets average to 0), and the blur averages the bands away.
#[inline]
pub fn step_jitter(sets: usize, set: usize) -> f32 {
    if sets == 1 {
        0.0
    } else {
        (STEP_JITTER_RANK[set] as f32 + 0.5) / ROTATION_COUNT as f32
    }
}

/// Index into [`direction_sets`] for pixel `(x, y)`.
#[inline]
pub fn set_index(sets: usize, x: u32, y: u32) -> usize {
    if sets == 1 {
        0
    } else {
        ROTATION_PATTERN[(y & 3) as usize][(x & 3) as usize] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_perimeter_has_8hw_minus_2_distinct_directions() {
        for hw in 1..=8u32 {
            let dirs = square_perimeter(hw * 8);
            assert_eq!(dirs.len() as u32, 8 * hw - 2, "hw = {hw}");
            for (a, da) in dirs.iter().enumerate() {
                assert!((da.length() - 1.0).abs() < 1e-6);
                for db in &dirs[a + 1..] {
                    assert!((*da - *db).length() > 1e-4, "duplicate direction for hw = {hw}");
                }
            }
        }
        // num_samples below 8 still gives hw = 1.
        assert_eq!(square_perimeter(3).len(), 6);
    }

    #[test]
    fn even_layout_is_mirror_exact_and_unit() {
        for count in [2u32, 4, 6, 8, 12, 16, 32] {
            let dirs = even(count, 0.0);
            assert_eq!(dirs.len() as u32, count);
            for d in &dirs {
                assert!((d.length() - 1.0).abs() < 1e-6);
                let mirrored = Vec2::new(-d.x, d.y);
                assert!(dirs.contains(&mirrored), "count {count}: {d:?} has no exact mirror");
            }
        }
    }

    #[test]
    fn step_offsets_form_a_balanced_pattern_uncorrelated_with_the_rotations() {
        assert_eq!(step_jitter(1, 0), 0.0);
        // The rank seen at each pixel of the 4x4 block.
        let rank = |x: usize, y: usize| STEP_JITTER_RANK[ROTATION_PATTERN[y][x] as usize] as i32;
        let mut seen = [false; ROTATION_COUNT];
        for set in 0..ROTATION_COUNT {
            let jitter = step_jitter(ROTATION_COUNT, set);
            assert!(jitter > 0.0 && jitter < 1.0);
            seen[STEP_JITTER_RANK[set] as usize] = true;
        }
        assert!(seen.iter().all(|&s| s), "the ranks are a permutation of 0..16");
        assert_eq!(
            (0..ROTATION_COUNT)
                .map(|set| step_jitter(ROTATION_COUNT, set))
                .sum::<f32>(),
            8.0,
            "the offsets 0.5 - jitter average to 0"
        );
        // Every row, column and aligned 2x2 block holds one rank of each quarter.
        let quarters = |cells: &mut dyn Iterator<Item = (usize, usize)>| {
            let mut found = [0; 4];
            cells.for_each(|(x, y)| found[rank(x % 4, y % 4) as usize / 4] += 1);
            found
        };
        for i in 0..4 {
            assert_eq!(quarters(&mut (0..4).map(|x| (x, i))), [1; 4], "row {i}");
            assert_eq!(quarters(&mut (0..4).map(|y| (i, y))), [1; 4], "column {i}");
            for j in 0..4 {
                if i % 2 == 1 || j % 2 == 1 {
                    continue;
                }
                let block = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)];
                assert_eq!(quarters(&mut block.into_iter()), [1; 4], "block at ({i}, {j})");
            }
        }
        // A [1 2 1] / 4 blur in both axes averages the tiled pattern to its mean exactly.
        for y in 0..4 {
            for x in 0..4 {
                let mut sum = 0;
                for (dy, wy) in [(3, 1), (0, 2), (1, 1)] {
                    for (dx, wx) in [(3, 1), (0, 2), (1, 1)] {
                        sum += wx * wy * rank((x + dx) % 4, (y + dy) % 4);
                    }
                }
                assert_eq!(sum, 16 * 15 / 2, "at ({x}, {y})");
            }
        }
        // No correlation with the rotation index at the same pixel.
        let covariance: i32 = (0..16)
            .map(|cell| {
                let (x, y) = (cell % 4, cell / 4);
                (2 * rank(x, y) - 15) * (2 * ROTATION_PATTERN[y][x] as i32 - 15)
            })
            .sum();
        assert_eq!(covariance, 0);
    }

    #[test]
    fn rotation_sets_cover_one_spacing() {
        let params = AoParams {
            directions: 4,
            rotate_per_pixel: true,
            ..AoParams::default()
        };
        let sets = direction_sets(&params);
        assert_eq!(sets.len(), ROTATION_COUNT);
        let first = sets[1][0].y.atan2(sets[1][0].x);
        let spacing = std::f32::consts::TAU / 4.0;
        assert!((first - spacing / 16.0).abs() < 1e-5);
        let mut seen = [false; 16];
        for row in ROTATION_PATTERN {
            for v in row {
                seen[v as usize] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
    }
}
