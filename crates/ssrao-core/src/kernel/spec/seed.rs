//! The note's estimator (Section 3), sample by sample: the specification that its SIMD paths
//! match bit for bit.
//!
//! Per direction of Eq. 1 a ray marches its samples ([`TapTable`], nearest first). A sample's
//! angular coefficient `c = (key_o - key_p) / |o - p|` (the horizon key of the module docs of
//! [`crate::kernel`] over the pixel distance) is compared with the running horizon, which
//! starts at 0: only a sample that rises above it is visible from the shaded point, and adds
//! Eq. 3 with Eq. 4's falloff, `max(0, N . (O - P) / |O - P|) / (B |O - P|^2 + 1)`, where its
//! cosine exceeds `min_cos_angle`. Each ray's sum is normalised (Eq. 2, or the author's hit
//! count), the rays are averaged (Eq. 1) and the mean is mapped to accessibility.

use crate::kernel::frame::{map_occlusion, Frame, PositionSource, Shaded};
use crate::kernel::taps::TapTable;
use crate::kernel::AoStats;
use crate::params::{ComputeSpace, Normalization, OcclusionTerm};
use glam::IVec2;

/// Per-ray running state of Eq. 2: the horizon so far, the sum of the visible samples'
/// contributions and how many contributed.
#[derive(Clone, Copy, Default)]

pub(crate) struct RayState {
    pub(crate) horizon: f32,
    pub(crate) sum: f32,
    pub(crate) hits: u32,
}

impl Frame<'_> {
    /// Eq. 1: the accessibility of a set-up shaded point (its pixel `(x, y)`), the mean of its
    /// rays' values.
    pub(crate) fn seed_accessibility<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        x: u32,
        y: u32,
        stats: &mut AoStats,
    ) -> f32 {
        let total = self.seed_rays(positions, shaded, table, x as i32, y as i32, stats);
        map_occlusion(self.params, total / table.ranges.len() as f32)
    }

    /// Sum over directions of the per-ray values, one sample at a time: the horizon test, then
    /// Eq. 3-4 for the samples that rise.
    pub(crate) fn seed_rays<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        table: &TapTable,
        x: i32,
        y: i32,
        stats: &mut AoStats,
    ) -> f32 {
        let (width, height) = (self.gbuffer.width, self.gbuffer.height);
        let mut total = 0.0f32;
        for &(start, end) in &table.ranges {
            let mut ray = RayState::default();
            for tap in &table.taps[start..end] {
                let (qx, qy) = (x + tap.dx, y + tap.dy);
                // Offsets grow along the ray, so the first sample outside the image ends it.
                if qx as u32 >= width || qy as u32 >= height {
                    break;
                }
                stats.taps += 1;
                let q_index = (shaded.index as isize + tap.delta) as usize;
                let coefficient = (self.keys[q_index] - shaded.key) * tap.inv_distance;
                if coefficient > ray.horizon {
                    ray.horizon = coefficient;
                    self.visible_sample(positions, shaded, q_index, &mut ray, stats);
                }
            }
            total += self.ray_value(&ray, table);
        }
        total
    }

    /// Eq. 2 for one finished ray.
    #[inline]
    pub(crate) fn ray_value(&self, ray: &RayState, table: &TapTable) -> f32 {
        match self.params.normalization {
            Normalization::Hits => ray.sum / ray.hits.max(1) as f32,
            Normalization::Steps => ray.sum / table.planned,
        }
    }

    /// Eq. 3 and 4 for a sample that rose above the horizon.
    #[inline]
    pub(crate) fn visible_sample<P: PositionSource>(
        &self,
        positions: &P,
        shaded: &Shaded,
        q_index: usize,
        ray: &mut RayState,
        stats: &mut AoStats,
    ) {
        stats.visible_samples += 1;
        let params = self.params;
        let width = self.gbuffer.width as usize;
        let (qx, qy) = ((q_index % width) as u32, (q_index / width) as u32);
        // Eq. 3 as `dot = N . (O - P)` against `min_cos * |O - P|`, so that only a counted sample
        // pays for a division: `dot / (|O - P| (B d^2 + 1))`.
        let (dot, length, distance_sq) = match params.space {
            ComputeSpace::World => {
                let to_occluder = positions.at(qx, qy, q_index) - shaded.position;
                let distance_sq = to_occluder.length_squared();
                let dot = match params.term {
                    OcclusionTerm::Direction => shaded.normal.dot(to_occluder),
                    OcclusionTerm::OccluderNormal => -self.normals[q_index].dot(to_occluder),
                };
                (dot, distance_sq.sqrt(), distance_sq)
            }
            ComputeSpace::Screen => {
                let offset = IVec2::new(qx as i32, qy as i32)
                    - IVec2::new((shaded.index % width) as i32, (shaded.index / width) as i32);
                let to_occluder = shaded.screen.offset(offset, self.keys[q_index] - shaded.key);
                let length_sq = to_occluder.length_squared();
                let dot = match params.term {
                    OcclusionTerm::Direction => shaded.screen.normal.dot(to_occluder),
                    OcclusionTerm::OccluderNormal => {
                        let o = positions.at(qx, qy, q_index);
                        -shaded.screen.normal_of(self.normals[q_index], o).dot(to_occluder)
                    }
                };
                (
                    dot,
                    length_sq.sqrt(),
                    length_sq / (shaded.pixels_per_unit * shaded.pixels_per_unit),
                )
            }
        };
        if length > 0.0 && dot > params.min_cos_angle * length {
            ray.sum += dot / (length * (shaded.falloff_b * distance_sq + 1.0));
            ray.hits += 1;
        }
    }
}
