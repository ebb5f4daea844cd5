//! The horizon integral ([`Estimator::HorizonIntegral`]), sample by sample: the specification
//! that its SIMD paths match bit for bit.
//!
//! Each direction is half a slice (Jimenez et al. 2016): its horizon is the highest sample
//! within the world radius R above the shaded point's tangent plane, as the largest cosine to
//! the view vector; beyond R, a sample still counts where its occluder, assumed `thickness R`
//! deep behind its front surface, reaches into the radius ([`VisibilityMarch::occluder`]).
//! The visible arcs are integrated in closed form ([`slice_visibility`]).
//!
//! [`Estimator::HorizonIntegral`]: crate::params::Estimator::HorizonIntegral

use crate::directions::set_index;
use crate::kernel::frame::Frame;
use crate::kernel::spec::march::{VisibilityMarch, TANGENT_EPSILON_SQ};
use crate::kernel::spec::slice::slice_visibility;
use crate::kernel::taps::LANES;
use crate::kernel::AoStats;
use glam::Vec3;

impl VisibilityMarch<'_> {
    /// A bound on the squared distance of the samples whose line of sight can enter the radius
    /// behind their front surface: a point within the radius R of P at most T beyond the front
    /// point O along the line has `|O - P| <= R + T`. With 2% to spare, so that rounding in
    /// [`VisibilityMarch::occluder`] cannot pass a sample beyond it: the SIMD paths skip the line of
    /// sight for vectors with no sample within it, which then gives the same bits.
    pub(crate) fn reach_sq(&self) -> f32 {
        reach_sq(self.radius_sq, self.thickness_sq)
    }

    /// The highest occluding point of a sample, as an offset from the shaded point (scaled, see
    /// below) and its squared length, or `None` when the sample cannot occlude: the front surface
    /// `front` itself (offset `offset`) within the radius; beyond it, the first point of the
    /// line of sight behind the front surface, `front + t dir` with `0 <= t <= thickness`, that
    /// lies within the radius (seen from P, the angle of a point moves monotonically along a
    /// line, so the first such point is the highest).
    ///
    /// The line is `offset + s l` with `l = front / depth_P` (perspective) or `-z`, entered at
    /// `s = e / |l|^2`, `e = -(l . o) - sqrt((l . o)^2 - |l|^2 (|o|^2 - R^2))`; the thickness test
    /// is `e^2 <= T^2 |l|^2`. Instead of the point itself this returns `|l|^2` times its offset,
    /// `|l|^2 o + e l`, with squared length `|l|^4 R^2`: the same direction, so the same
    /// tangent-plane test and horizon key, without the division (and without normalising `l`).
    #[inline(always)]
    pub(crate) fn occluder(&self, front: Vec3, offset: Vec3, perspective: bool) -> Option<(Vec3, f32)> {
        let distance_sq = (offset.x * offset.x + offset.y * offset.y) + offset.z * offset.z;
        if distance_sq <= self.radius_sq {
            return Some((offset, distance_sq));
        }
        if self.thickness_sq <= 0.0 {
            return None;
        }
        let line = if perspective {
            Vec3::new(
                front.x * self.line_scale,
                front.y * self.line_scale,
                front.z * self.line_scale,
            )
        } else {
            Vec3::NEG_Z
        };
        let line_sq = (line.x * line.x + line.y * line.y) + line.z * line.z;
        let along = (line.x * offset.x + line.y * offset.y) + line.z * offset.z;
        let discriminant = along * along - line_sq * (distance_sq - self.radius_sq);
        let entry = -along - discriminant.max(0.0).sqrt();
        if along < 0.0 && discriminant >= 0.0 && entry * entry <= self.thickness_sq * line_sq {
            let scaled = Vec3::new(
                offset.x * line_sq + line.x * entry,
                offset.y * line_sq + line.y * entry,
                offset.z * line_sq + line.z * entry,
            );
            Some((scaled, (line_sq * line_sq) * self.radius_sq))
        } else {
            None
        }
    }

    /// A sample's horizon key `c |c|` for its cosine `c = toward_view / |O-P|` to the view
    /// vector, from `toward_view = (O-P) . view` and `distance_sq = |O-P|^2`: it grows with `c`,
    /// and costs a division but no square root. `+ 0.0` turns `-0` into `+0`, so that every
    /// maximum instruction picks the same bits.
    #[inline(always)]
    pub(crate) fn key(toward_view: f32, distance_sq: f32) -> f32 {
        toward_view * toward_view.abs() / distance_sq + 0.0
    }

    /// The cosine of a horizon key ([`VisibilityMarch::key`]); the empty horizon, key -1, is -1.
    #[inline(always)]
    pub(crate) fn cosine(key: f32) -> f32 {
        if key < 0.0 {
            -(-key).sqrt()
        } else {
            key.sqrt()
        }
    }
}

/// [`VisibilityMarch::reach_sq`] from the squared radius and thickness.
#[inline]
pub(crate) fn reach_sq(radius_sq: f32, thickness_sq: f32) -> f32 {
    let reach = radius_sq.sqrt() + thickness_sq.sqrt();
    reach * reach * 1.02
}

impl Frame<'_> {
    /// The horizon integral of the shaded point of `march`, pixel `(x, y)`: cosine-weighted
    /// visibility, hard cutoff at the world radius. Each direction's horizon is the largest
    /// cosine to the view vector of its samples ([`Frame::scalar_horizon`]), and
    /// [`slice_visibility`] integrates the visible arcs.
    ///
    /// The samples' positions are reconstructed from their depth (one fetch per tap rather than
    /// three, stored positions or not); the shaded point keeps its own position (stored,
    /// reconstructed, or a projected vertex).
    pub(crate) fn horizon_integral(&self, march: &VisibilityMarch<'_>, x: i32, y: i32, stats: &mut AoStats) -> f32 {
        self.horizon_visibility_with(march, x, y, |horizons| {
            for (d, horizon) in horizons.iter_mut().enumerate() {
                *horizon = self.scalar_horizon(march, d, x, y, stats);
            }
        })
    }

    /// [`slice_visibility`] of the horizons (cosines, -1 where nothing rises above the tangent
    /// plane within the radius) that `horizons` writes, one per direction of pixel `(x, y)`'s
    /// set: the shape of [`Frame::horizon_integral`], which the SIMD paths fill with their own
    /// marches.
    #[inline(always)]
    pub(crate) fn horizon_visibility_with(
        &self,
        march: &VisibilityMarch<'_>,
        x: i32,
        y: i32,
        horizons: impl FnOnce(&mut [f32]),
    ) -> f32 {
        let directions = march.table.ranges.len();
        let (mut few, mut many) = ([-1.0f32; 2 * LANES], Vec::new());
        let buffer = if directions <= few.len() {
            &mut few[..]
        } else {
            many.resize(directions, -1.0f32);
            &mut many[..]
        };
        horizons(&mut buffer[..directions]);
        let set = set_index(self.table_set.direction_sets.len(), x as u32, y as u32);
        let dirs = &self.table_set.direction_sets[set];
        slice_visibility(dirs, &buffer[..directions], march.view, march.shaded.normal)
    }

    /// The horizon of direction `d` (largest cosine to the view vector of the samples within
    /// the radius and above the tangent plane), one sample at a time, as the largest
    /// [`VisibilityMarch::key`]. The maximum does not depend on the order of the samples, so the SIMD
    /// twins, which run the same operations per sample, give the same bits.
    pub(crate) fn scalar_horizon(
        &self,
        march: &VisibilityMarch<'_>,
        d: usize,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> f32 {
        let (width, height) = (self.gbuffer.width, self.gbuffer.height);
        let shaded = march.shaded;
        let (start, end) = march.table.ranges[d];
        let perspective = self.camera.is_perspective();
        let mut horizon_key = -1.0f32;
        for tap in &march.table.taps[start..end] {
            let (qx, qy) = (x + tap.dx, y + tap.dy);
            if qx as u32 >= width || qy as u32 >= height {
                break;
            }
            stats.taps += 1;
            let q_index = (shaded.index as isize + tap.delta) as usize;
            let depth = self.gbuffer.depth[q_index];
            if !depth.is_finite() {
                continue;
            }
            let front = march.sample_position(self.plane_step, tap.dx as f32, tap.dy as f32, depth, perspective);
            let Some((offset, distance_sq)) = march.occluder(front, front - shaded.position, perspective) else {
                continue;
            };
            if distance_sq <= 0.0 {
                continue;
            }
            // Samples at or below the tangent plane cannot occlude the hemisphere; skipping them
            // also keeps snapped (slightly off-slice) samples of a flat surface, and
            // depth-precision noise on it, from raising the horizon. `above > eps |offset|`:
            let above = offset.dot(shaded.normal);
            if above <= 0.0 || above * above <= TANGENT_EPSILON_SQ * distance_sq {
                continue;
            }
            horizon_key = horizon_key.max(VisibilityMarch::key(offset.dot(march.view), distance_sq));
        }
        VisibilityMarch::cosine(horizon_key)
    }
}
