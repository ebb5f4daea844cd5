//! The specification of every estimator: scalar code, one sample at a time, that calls no SIMD.
//! The note's estimator is [`seed`]; the two truth-matched estimators share [`march`] and the
//! closed-form slice integrals of [`slice`](mod@slice), the horizon integral is [`horizon`] and the
//! visibility bitmask [`bitmask`]; [`vertex`] places the author's per-vertex variant. Every SIMD
//! path of [`crate::kernel`] computes the same bits (tests compare them on real scenes).

pub(crate) mod bitmask;
pub(crate) mod horizon;
pub(crate) mod march;
pub(crate) mod seed;
pub(crate) mod slice;
pub(crate) mod vertex;

use crate::kernel::frame::{map_occlusion, Frame, PositionSource};
use crate::kernel::AoStats;
use crate::params::Estimator;
use glam::Vec3;

/// Accessibility of a shaded point (view-space `position` and `normal`, linear `depth`, horizon
/// `key`) whose samples are taken around pixel `(x, y)`: the pixel's own surface point, or a mesh
/// vertex projected there (the per-vertex variant), by the frame's estimator.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn shade_point<P: PositionSource>(
    frame: &Frame<'_>,
    positions: &P,
    x: u32,
    y: u32,
    depth: f32,
    key: f32,
    position: Vec3,
    normal: Vec3,
    stats: &mut AoStats,
) -> f32 {
    let (shaded, table, world_radius) = frame.setup(x, y, depth, key, position, normal);
    let params = frame.params;
    match params.estimator {
        Estimator::Seed => frame.seed_accessibility(positions, &shaded, table, x, y, stats),
        Estimator::HorizonIntegral => {
            let march = frame.visibility_march(&shaded, table, x, y, world_radius);
            map_occlusion(params, 1.0 - frame.horizon_integral(&march, x as i32, y as i32, stats))
        }
        Estimator::VisibilityBitmask => {
            let march = frame.visibility_march(&shaded, table, x, y, world_radius);
            map_occlusion(
                params,
                1.0 - frame.bitmask_visibility(&march, x as i32, y as i32, stats),
            )
        }
    }
}

/// [`shade_point`] of covered pixel `(x, y)`'s own surface point.
#[inline]
pub(crate) fn pixel<P: PositionSource>(frame: &Frame<'_>, positions: &P, x: u32, y: u32, stats: &mut AoStats) -> f32 {
    let (depth, key, position, normal) = frame.pixel_point(positions, x, y);
    shade_point(frame, positions, x, y, depth, key, position, normal, stats)
}
