//! The visibility bitmask ([`Estimator::VisibilityBitmask`]), sample by sample: the
//! specification that its SIMD paths match bit for bit.
//!
//! Each direction is half a slice cut into [`BITMASK_SECTORS`](crate::kernel::BITMASK_SECTORS)
//! sectors (Therrien et al. 2023). The march is cut into occluders, runs of consecutive samples on
//! one continuous surface ([`RUN_LINK`]); an occluder is taken to reach `depth_ratio` times its
//! extent along the march behind its front surface, and each of its samples hides the sectors of
//! its line of sight from the front surface to that depth ([`segment_sectors`]). The hidden sectors
//! are integrated in closed form ([`occluded_lanes`]) and normalised by the open hemisphere.
//!
//! [`Estimator::VisibilityBitmask`]: crate::params::Estimator::VisibilityBitmask

use crate::directions::set_index;
use crate::kernel::frame::Frame;
use crate::kernel::spec::march::{VisibilityMarch, TANGENT_EPSILON_SQ};
use crate::kernel::spec::slice::{occluded_lanes, sectors_below, HalfSlice};
use crate::kernel::taps::{Tap, LANES};
use crate::kernel::AoStats;
use glam::Vec3;

/// Consecutive samples of a march belong to one occluder when they are at most this many lateral
/// pixel spacings apart in view space (a surface up to about 83 degrees from facing the camera
/// stays one occluder; a depth jump to another surface starts a new one, and so does a plane seen
/// at a more grazing angle). Chosen with
/// [`AoParams::depth_ratio`](crate::params::AoParams::depth_ratio) by measurement (BENCHMARKS.md,
/// "The bitmask's occluder depth").
pub const RUN_LINK: f32 = 8.0;

/// One occluder of [`Frame::sector_mask`] being marched: the offset from the shaded point of
/// its latest sample, the lateral spacing at its first sample, and its samples above the
/// shaded point's tangent plane.
pub(crate) struct Run {
    pub(crate) last: Vec3,
    pub(crate) first_spacing: f32,
    pub(crate) above: Option<Above>,
}

/// The first and latest samples of a [`Run`] above the shaded point's tangent plane: their
/// offsets from the shaded point and their taps (in the direction's taps).
#[derive(Clone, Copy)]
pub(crate) struct Above {
    pub(crate) first: Vec3,
    pub(crate) last: Vec3,
    pub(crate) first_tap: usize,
    pub(crate) last_tap: usize,
}

/// The sectors of `slice` that one sample hides (see [`Frame::sector_mask`]): the segment of the
/// line of sight from its front surface `front` (`offset` from the shaded point, `rise` above its
/// tangent plane: [`TangentPlane::rise`](crate::kernel::spec::march::TangentPlane::rise)) to
/// `thickness` behind it, clipped to the ball of the world radius.
#[inline(always)]
pub(crate) fn segment_sectors(
    march: &VisibilityMarch<'_>,
    slice: &HalfSlice,
    front: Vec3,
    offset: Vec3,
    rise: f32,
    thickness: f32,
    perspective: bool,
) -> u32 {
    // A front surface not above the tangent plane hides nothing: the line of sight behind it
    // only sinks further (for a surface facing the camera). The march's own test (the SIMD
    // marches call this only for the samples it passes).
    if rise <= 0.0 || rise * rise <= TANGENT_EPSILON_SQ * offset.length_squared() {
        return 0;
    }
    // The line of sight through O, away from the eye, unit length.
    let line = if perspective {
        front * (1.0 / front.length())
    } else {
        Vec3::NEG_Z
    };
    // |offset + t line|^2 <= R^2 for t between the roots of
    // t^2 + 2 t (line . offset) + |offset|^2 - R^2.
    let along = line.dot(offset);
    let discriminant = along * along - (offset.length_squared() - march.radius_sq);
    if discriminant < 0.0 {
        return 0;
    }
    let root = discriminant.sqrt();
    let (near, far) = ((-along - root).max(0.0), (-along + root).min(thickness));
    if near >= far {
        return 0;
    }
    // A front surface inside the ball is the segment's first point, already tested above.
    let (first, last) = (offset + line * near, offset + line * far);
    let (first_sq, last_sq) = (first.length_squared(), last.length_squared());
    if near > 0.0 {
        let above = first.dot(march.shaded.normal);
        if above <= 0.0 || above * above <= TANGENT_EPSILON_SQ * first_sq {
            return 0;
        }
    }
    if last_sq <= 0.0 {
        return 0;
    }
    let first_cos = first.dot(march.view) / first_sq.sqrt();
    let last_cos = last.dot(march.view) / last_sq.sqrt();
    let (from, to) = (
        slice.sector(first_cos.max(last_cos)),
        slice.sector(first_cos.min(last_cos)),
    );
    sectors_below(to) & !sectors_below(from)
}

impl Frame<'_> {
    /// The visibility bitmask of the shaded point of `march`, pixel `(x, y)`: per direction,
    /// the [`BITMASK_SECTORS`](crate::kernel::BITMASK_SECTORS) sectors of the half-slice that its samples occlude
    /// ([`Frame::sector_mask`]), integrated by [`occluded_lanes`]; normalised by the
    /// open-hemisphere sum as the horizon integral is, so an open surface is exactly 1.
    pub(crate) fn bitmask_visibility(&self, march: &VisibilityMarch<'_>, x: i32, y: i32, stats: &mut AoStats) -> f32 {
        self.bitmask_visibility_with(march, x, y, stats, |chunk, slices, scales, _bounded, stats| {
            let mut masks = [0u32; LANES];
            for l in 0..LANES {
                if scales[l] > 0.0 {
                    masks[l] = self.sector_mask(march, &slices[l], chunk * LANES + l, x, y, stats);
                }
            }
            masks
        })
    }

    /// [`Frame::bitmask_visibility`], eight directions at a time, with the sector masks of each
    /// chunk of eight from `masks(chunk, slices, scales, bounded, stats)`: the lanes to march
    /// have a positive `scales` entry (the sectors per unit of cosine), `bounded` says whether
    /// some sample of the table around `(x, y)` lies outside the image. The specification
    /// marches one direction at a time; the SIMD paths pass their lane march.
    #[inline(always)]
    pub(crate) fn bitmask_visibility_with(
        &self,
        march: &VisibilityMarch<'_>,
        x: i32,
        y: i32,
        stats: &mut AoStats,
        mut masks_of: impl FnMut(usize, &[HalfSlice; LANES], &[f32; LANES], bool, &mut AoStats) -> [u32; LANES],
    ) -> f32 {
        let (shaded, view, table) = (march.shaded, march.view, march.table);
        let set = set_index(self.table_set.direction_sets.len(), x as u32, y as u32);
        let dirs = &self.table_set.direction_sets[set];
        let bounded = !self.is_interior(table, x as u32, y as u32);
        let (mut visible_total, mut open_total) = (0.0f32, 0.0f32);
        for (chunk, dirs) in dirs.chunks(LANES).enumerate() {
            let (mut dir_x, mut dir_y) = ([0f32; LANES], [0f32; LANES]);
            for (l, dir) in dirs.iter().enumerate() {
                (dir_x[l], dir_y[l]) = (dir.x, dir.y);
            }
            let (mut weighted, mut slices) = ([false; LANES], [HalfSlice::default(); LANES]);
            for l in 0..LANES {
                (weighted[l], slices[l]) = HalfSlice::lane(dir_x[l], dir_y[l], view, shaded.normal);
            }
            // Padding lanes, slices without weight and sides too thin for sectors (infinite
            // scale: open, with nothing to march) are not marched.
            let mut scales = [0f32; LANES];
            for l in 0..dirs.len() {
                if weighted[l] && slices[l].sector_scale.is_finite() {
                    scales[l] = slices[l].sector_scale;
                }
            }
            let masks = masks_of(chunk, &slices, &scales, bounded, stats);
            let occluded = occluded_lanes(&slices, masks);
            for l in 0..dirs.len() {
                if weighted[l] {
                    visible_total += slices[l].open - occluded[l];
                    open_total += slices[l].open;
                }
            }
        }
        if open_total > 0.0 {
            (visible_total / open_total).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// The sectors of direction `d`'s half-slice hidden by its samples. The march is cut into
    /// occluders, runs of consecutive covered samples on one continuous surface: each sample within
    /// [`RUN_LINK`] lateral pixel spacings (at its depth) of the previous one. An occluder whose
    /// samples above the shaded point's tangent plane span `extent` (at least one spacing; the part
    /// of a run below that plane is the surface it stands on, not the occluder) is taken to reach
    /// `depth_ratio x extent` behind its front surface, and each of its samples hides the segment
    /// of its line of sight from the front surface to that depth ([`segment_sectors`]). A run's
    /// depth is known only at its end, so its samples above the tangent plane are visited twice
    /// (the second time from cache; [`AoStats::taps`] counts each tap once).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn sector_mask(
        &self,
        march: &VisibilityMarch<'_>,
        slice: &HalfSlice,
        d: usize,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> u32 {
        let (width, height) = (self.gbuffer.width, self.gbuffer.height);
        let shaded = march.shaded;
        let (start, end) = march.table.ranges[d];
        let taps = &march.table.taps[start..end];
        let perspective = self.camera.is_perspective();
        let front_of = |tap: &Tap| -> Option<Vec3> {
            let depth = self.gbuffer.depth[(shaded.index as isize + tap.delta) as usize];
            depth
                .is_finite()
                .then(|| march.sample_position(self.plane_step, tap.dx as f32, tap.dy as f32, depth, perspective))
        };
        let mut mask = 0u32;
        // Only the samples above the tangent plane can hide anything (`segment_sectors` tests
        // the same), so the second visit covers the run's taps from its first such sample to
        // its last, and a run with none is not visited again.
        let mut emit = |run: &Run| {
            let Some(above) = run.above else { return };
            let thickness = self.params.depth_ratio * (above.last - above.first).length().max(run.first_spacing);
            for tap in &taps[above.first_tap..=above.last_tap] {
                if let Some(front) = front_of(tap) {
                    let rise = march.tangent.rise(tap.dx as f32, tap.dy as f32, -front.z, perspective);
                    let offset = front - shaded.position;
                    mask |= segment_sectors(march, slice, front, offset, rise, thickness, perspective);
                }
            }
        };
        let mut run: Option<Run> = None;
        let units_per_pixel = 1.0 / self.pixel_scale;
        for (k, tap) in taps.iter().enumerate() {
            let (qx, qy) = (x + tap.dx, y + tap.dy);
            if qx as u32 >= width || qy as u32 >= height {
                break;
            }
            stats.taps += 1;
            let Some(front) = front_of(tap) else {
                if let Some(open) = run.take() {
                    emit(&open);
                }
                continue;
            };
            let offset = front - shaded.position;
            // The lateral length of one pixel step at the sample's depth.
            let lateral = if perspective { -front.z } else { 1.0 };
            let spacing = (tap.step_px * lateral) * units_per_pixel;
            let link = RUN_LINK * spacing;
            match &mut run {
                Some(open) if (offset - open.last).length_squared() <= link * link => open.last = offset,
                _ => {
                    if let Some(open) = run.take() {
                        emit(&open);
                    }
                    run = Some(Run {
                        last: offset,
                        first_spacing: spacing,
                        above: None,
                    });
                }
            }
            let rise = march.tangent.rise(tap.dx as f32, tap.dy as f32, -front.z, perspective);
            if let Some(open) = &mut run {
                if rise > 0.0 && rise * rise > TANGENT_EPSILON_SQ * offset.length_squared() {
                    open.above = Some(match open.above {
                        Some(above) => Above {
                            last: offset,
                            last_tap: k,
                            ..above
                        },
                        None => Above {
                            first: offset,
                            last: offset,
                            first_tap: k,
                            last_tap: k,
                        },
                    });
                }
            }
        }
        if let Some(open) = run.take() {
            emit(&open);
        }
        mask
    }
}
