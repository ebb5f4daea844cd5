//! Depth-aware silhouette outlines, drawn by the composite (pass 4) over shading x AO: the look of
//! QuteMol and of ChimeraX's silhouettes, where a line marks each place the surface in front
//! steps away from the one behind it.
//!
//! A covered pixel is darkened by its *line weight*: the largest step in view depth to a pixel of
//! the square [`Outline::width_px`] pixels around it, mapped linearly from 0 at half the
//! [`Outline::depth_jump`] to 1 at the jump; a background neighbour is a step past any jump.
//! Lines fall on the near side of the step, so an outline never spills onto the background and a
//! line is `width_px` wide whatever lies behind it. Neighbours outside the image do not count:
//! the frame's edge is not a silhouette (the renderers composite a guard band where they have one).
//!
//! The square's largest depth is a separable maximum: [`Outline::row_maxima`] along each row,
//! then down each column in [`Outline::weights`], `2 width + 1` reads a pixel each (the GPU runs
//! the two halves as two passes).

/// Outlines of the composite: off when [`Outline::width_px`] is 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outline {
    /// The line's width in pixels of the frame composited (0: no outlines).
    pub width_px: u32,
    /// The smallest step in view depth that draws a line, in the scene's units (the line is
    /// full at twice this).
    pub depth_jump: f32,
}

/// The depth [`Outline::row_maxima`] gives the background: deeper than any scene, so a step to
/// it is past any jump (finite, which a GPU texture keeps everywhere).
pub const BACKGROUND_DEPTH: f32 = 1e30;

/// The widest line [`Outline::weights`] draws, in pixels (a bound on its cost per pixel).
pub const MAX_OUTLINE_WIDTH_PX: u32 = 64;

/// The default depth jump as a share of the scene's bounding-sphere diameter: ChimeraX's
/// silhouette depth jump (0.03 of the scene's depth).
pub const DEFAULT_OUTLINE_JUMP: f32 = 0.03;

impl Outline {
    /// No outlines.
    pub const NONE: Outline = Outline {
        width_px: 0,
        depth_jump: 0.0,
    };

    /// True when lines are drawn.
    pub fn is_on(&self) -> bool {
        self.width_px > 0
    }

    /// The default outline of a frame `height` pixels high of a scene whose bounding sphere has
    /// `radius`: a line 1 pixel wide per 540 rows (2 at 1080p), at least 1, and a jump of
    /// [`DEFAULT_OUTLINE_JUMP`] of the sphere's diameter.
    pub fn default_for(height: u32, radius: f32) -> Outline {
        Outline {
            width_px: (height as f32 / 540.0).round().clamp(1.0, MAX_OUTLINE_WIDTH_PX as f32) as u32,
            depth_jump: DEFAULT_OUTLINE_JUMP * 2.0 * radius,
        }
    }

    /// The same outline for a frame `factor` times larger on each side (supersampling).
    pub fn scaled(&self, factor: u32) -> Outline {
        Outline {
            width_px: (self.width_px * factor).min(MAX_OUTLINE_WIDTH_PX),
            ..*self
        }
    }

    /// The largest depth of each pixel's row within `width_px` either side, in the image, of a
    /// `width` x `height` linear view depth (`depth[i]` not finite or not positive: background,
    /// counted as [`BACKGROUND_DEPTH`]): the first half of [`Outline::weights`].
    pub fn row_maxima(&self, depth: &[f32], width: u32, height: u32) -> Vec<f32> {
        let (w, reach) = (width as usize, self.reach());
        let mut maxima = vec![0.0; w * height as usize];
        for (row, out) in depth.chunks_exact(w).zip(maxima.chunks_exact_mut(w)) {
            for (x, slot) in out.iter_mut().enumerate() {
                let span = &row[x.saturating_sub(reach)..(x + reach + 1).min(w)];
                *slot = span.iter().fold(0.0f32, |m, &d| m.max(depth_or_background(d)));
            }
        }
        maxima
    }

    /// The line weight of every pixel of a `width` x `height` linear view depth, in `[0, 1]`; 0
    /// on the background and everywhere when the outline is off.
    pub fn weights(&self, depth: &[f32], width: u32, height: u32) -> Vec<f32> {
        let (w, h) = (width as usize, height as usize);
        if !self.is_on() {
            return vec![0.0; w * h];
        }
        let rows = self.row_maxima(depth, width, height);
        let reach = self.reach();
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                let here = depth[i];
                if !covered(here) {
                    return 0.0;
                }
                let deepest =
                    (y.saturating_sub(reach)..(y + reach + 1).min(h)).fold(0.0f32, |m, ny| m.max(rows[ny * w + x]));
                line_weight(deepest - here, self.depth_jump)
            })
            .collect()
    }

    /// How many pixels either side the square reaches.
    fn reach(&self) -> usize {
        self.width_px.min(MAX_OUTLINE_WIDTH_PX) as usize
    }
}

/// A covered pixel's depth: finite and positive.
fn covered(depth: f32) -> bool {
    depth.is_finite() && depth > 0.0
}

/// A pixel's depth in the rows' maxima.
fn depth_or_background(depth: f32) -> f32 {
    if covered(depth) {
        depth.min(BACKGROUND_DEPTH)
    } else {
        BACKGROUND_DEPTH
    }
}

/// A depth step's line weight: 0 up to half the `jump`, rising linearly to 1 at the jump (a
/// line wherever the step passes the jump, as ChimeraX's silhouettes, with a ramp below it
/// that keeps the line's ends from flickering).
#[inline]
pub fn line_weight(step: f32, jump: f32) -> f32 {
    if jump <= 0.0 {
        return if step > 0.0 { 1.0 } else { 0.0 };
    }
    (2.0 * step / jump - 1.0).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9 x 5 depth image: a near plate at depth 1 over columns 0..=3, a far one at depth 2 over
    /// 4..=7, background in column 8.
    fn steps() -> (Vec<f32>, u32, u32) {
        let (w, h) = (9u32, 5u32);
        let depth = (0..w * h)
            .map(|i| match i % w {
                0..=3 => 1.0,
                4..=7 => 2.0,
                _ => f32::INFINITY,
            })
            .collect();
        (depth, w, h)
    }

    /// Every pixel's weight of `outline` over `steps()`, row by row.
    fn rows_of(outline: &Outline, depth: &[f32], w: u32, h: u32) -> Vec<Vec<f32>> {
        outline
            .weights(depth, w, h)
            .chunks(w as usize)
            .map(<[f32]>::to_vec)
            .collect()
    }

    #[test]
    fn lines_fall_on_the_near_side_of_a_step_and_are_as_wide_as_asked() {
        let (depth, w, h) = steps();
        let outline = Outline {
            width_px: 2,
            depth_jump: 0.25,
        };
        // The step of 1 is four jumps: full lines on the two near columns before each step, none
        // on the far side; the background column itself is never drawn. Every row alike.
        for row in rows_of(&outline, &depth, w, h) {
            assert_eq!(row, [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0]);
        }
    }

    #[test]
    fn a_hole_is_ringed_by_a_square_of_the_lines_width() {
        // One background pixel in a plate: every pixel of the 5 x 5 square around it is drawn
        // (a knight's move away included), nothing beyond.
        let (w, h) = (9u32, 9u32);
        let mut depth = vec![1.0; 81];
        depth[4 * 9 + 4] = 0.0;
        let outline = Outline {
            width_px: 2,
            depth_jump: 0.1,
        };
        let weights = outline.weights(&depth, w, h);
        for (i, &weight) in weights.iter().enumerate() {
            let (dx, dy) = ((i % 9) as i32 - 4, (i / 9) as i32 - 4);
            let expected = if (dx, dy) == (0, 0) || dx.abs() > 2 || dy.abs() > 2 {
                0.0
            } else {
                1.0
            };
            assert_eq!(weight, expected, "({dx}, {dy})");
        }
    }

    #[test]
    fn small_steps_draw_nothing_and_the_weight_rises_between_half_a_jump_and_one() {
        let (depth, w, h) = steps();
        for (jump, expected) in [(1.0, 1.0), (1.6, 0.25), (0.5, 1.0), (2.0, 0.0), (4.0, 0.0)] {
            let outline = Outline {
                width_px: 1,
                depth_jump: jump,
            };
            let weight = rows_of(&outline, &depth, w, h)[2][3];
            assert!((weight - expected).abs() < 1e-6, "jump {jump}: {weight}");
        }
        assert_eq!(line_weight(3.0, 1.0), 1.0);
        assert_eq!(line_weight(0.75, 1.0), 0.5);
        assert_eq!(line_weight(0.5, 1.0), 0.0);
    }

    #[test]
    fn the_frames_edge_is_not_a_silhouette_and_no_width_draws_nothing() {
        let depth = vec![1.0; 16];
        let outline = Outline {
            width_px: 3,
            depth_jump: 0.01,
        };
        assert!(outline.weights(&depth, 4, 4).iter().all(|&weight| weight == 0.0));
        let (depth, w, h) = steps();
        assert!(Outline::NONE.weights(&depth, w, h).iter().all(|&weight| weight == 0.0));
    }

    #[test]
    fn the_default_line_grows_with_the_frame() {
        assert_eq!(Outline::default_for(160, 1.0).width_px, 1);
        assert_eq!(Outline::default_for(1080, 1.0).width_px, 2);
        assert_eq!(Outline::default_for(2160, 1.0).width_px, 4);
        assert_eq!(Outline::default_for(1080, 1.0).scaled(3).width_px, 6);
        assert!((Outline::default_for(720, 10.0).depth_jump - 0.6).abs() < 1e-6);
    }
}
