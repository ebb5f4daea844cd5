//! The SIMD paths of the CPU kernel (x86-64: AVX2 and AVX-512), one module per estimator beside
//! the row layout they share ([`rows`]) and the lane helpers at the bottom ([`lanes`]). Each
//! path is the bit-for-bit twin of its estimator's specification in
//! [`spec`](crate::kernel::spec), which it falls back on for what it does not take (pixels
//! near the edges, marches longer than its buffers); the dispatcher in [`crate::kernel`] chooses
//! the path once per frame, at the instruction set it records in [`Frame::simd`].
//!
//! The one place of the crate with unsafe code (with the blur's AVX2 rows): the intrinsics take
//! raw pointers and need the instruction set at run time; each `unsafe` says why it holds.
#![allow(unsafe_code)]

pub(crate) mod bitmask;
pub(crate) mod bitmask_rows;
pub(crate) mod horizon;
pub(crate) mod lanes;
pub(crate) mod rows;
pub(crate) mod seed;
pub(crate) mod seed_rows;

use crate::kernel::frame::{map_occlusion, Frame, PositionSource, Radius};
use crate::kernel::spec::horizon::reach_sq;
use crate::kernel::spec::march::TangentPlane;
use crate::kernel::{AoStats, SimdLevel};
use crate::params::Estimator;
use bitmask::RiseFloor;
use glam::{Vec2, Vec3};
use rows::{HorizonLanes, RowRadii, SplitLayout, GROUP, MAX_DIRECTIONS};

/// Accessibility of a shaded point (view-space `position` and `normal`, linear `depth`, horizon
/// `key`) whose samples are taken around pixel `(x, y)`, by the per-pixel SIMD path of the
/// frame's estimator at `frame.simd` (AVX2 at least).
///
/// # Safety
/// `frame.simd` must be AVX2 or AVX-512 and at most what the CPU has.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) unsafe fn shade_point<P: PositionSource>(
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
    // SAFETY (all three): forwarded from the caller.
    match params.estimator {
        Estimator::Seed => unsafe { seed::accessibility(frame, positions, &shaded, table, x, y, stats) },
        Estimator::HorizonIntegral => {
            let march = frame.visibility_march(&shaded, table, x, y, world_radius);
            let visibility = unsafe { horizon::horizon_integral(frame, &march, x as i32, y as i32, stats) };
            map_occlusion(params, 1.0 - visibility)
        }
        Estimator::VisibilityBitmask => {
            let march = frame.visibility_march(&shaded, table, x, y, world_radius);
            let visibility = unsafe { bitmask::bitmask_visibility(frame, &march, x as i32, y as i32, stats) };
            map_occlusion(params, 1.0 - visibility)
        }
    }
}

/// [`shade_point`] of covered pixel `(x, y)`'s own surface point.
///
/// # Safety
/// As [`shade_point`].
#[inline]
pub(crate) unsafe fn pixel<P: PositionSource>(
    frame: &Frame<'_>,
    positions: &P,
    x: u32,
    y: u32,
    stats: &mut AoStats,
) -> f32 {
    let (depth, key, position, normal) = frame.pixel_point(positions, x, y);
    // SAFETY: forwarded from the caller.
    unsafe { shade_point(frame, positions, x, y, depth, key, position, normal, stats) }
}

impl Frame<'_> {
    /// The rows of one band (from row `y0`) of the horizon integral ([`horizon::horizon_group`],
    /// [`horizon::slice_visibility_lanes`]) or the visibility bitmask
    /// ([`bitmask_rows::group_visibility`]) by the row-vectorised path ([`Frame::split_groups`]); the
    /// other pixels go through [`pixel`]. Every path gives the same bits.
    pub(crate) fn visibility_rows<P: PositionSource>(
        &self,
        positions: &P,
        split: &SplitLayout,
        y0: u32,
        rows: &mut [f32],
        stats: &mut AoStats,
    ) {
        let gb = self.gbuffer;
        let width = gb.width as usize;
        let perspective = self.camera.is_perspective();
        let thickness = self.params.thickness;
        let mut others = Vec::new();
        let mut row_radii = RowRadii::default();
        let mut horizons = [[0f32; GROUP]; MAX_DIRECTIONS];
        for (band_row, row) in rows.chunks_mut(width).enumerate() {
            let y = y0 + band_row as u32;
            let row_start = y as usize * width;
            let group = |group: &rows::Group<'_>, radii: &[Radius; GROUP]| {
                // What `Frame::horizon_integral` sets up per pixel, lane by lane.
                let mut lanes = HorizonLanes {
                    plane_y: self.camera.pixel_center_ndc(0, y).y * self.plane_half.y,
                    ..Default::default()
                };
                for lane in (0..GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                    let x = group.column as u32 + 4 * lane as u32;
                    let index = row_start + x as usize;
                    let position = positions.at(x, y, index);
                    let normal = self.normals[index];
                    let view = if perspective {
                        (-position).normalize_or(Vec3::Z)
                    } else {
                        Vec3::Z
                    };
                    for axis in 0..3 {
                        lanes.position[axis][lane] = position[axis];
                        lanes.normal[axis][lane] = normal[axis];
                        lanes.view[axis][lane] = view[axis];
                    }
                    lanes.plane_x[lane] = self.camera.pixel_center_ndc(x, y).x * self.plane_half.x;
                    if self.params.estimator == Estimator::VisibilityBitmask {
                        let plane = Vec2::new(lanes.plane_x[lane], lanes.plane_y);
                        let tangent = TangentPlane::new(position, normal, plane, self.plane_step, perspective);
                        let fields = [tangent.base, tangent.per_dx, tangent.per_dy, tangent.other];
                        for (field, value) in fields.into_iter().enumerate() {
                            lanes.tangent[field][lane] = value;
                        }
                        let floor = RiseFloor::new(position, plane, self.plane_extent, perspective);
                        lanes.floor_scale[lane] = floor.scale;
                        lanes.floor_slack = lanes.floor_slack.max(floor.slack);
                    }
                    let world_radius = radii[lane].world;
                    lanes.radius_sq[lane] = world_radius * world_radius;
                    if self.params.estimator != Estimator::VisibilityBitmask {
                        // What only the horizon integral's occluders use.
                        lanes.thickness_sq[lane] = (thickness * world_radius) * (thickness * world_radius);
                        lanes.reach_sq[lane] = reach_sq(lanes.radius_sq[lane], lanes.thickness_sq[lane]);
                        lanes.line_scale[lane] = 1.0 / (-position.z).max(f32::MIN_POSITIVE);
                    }
                }
                let directions = group.table.ranges.len();
                let visibility = if self.params.estimator == Estimator::VisibilityBitmask {
                    if group.table.planned as usize > bitmask::MAX_PLANNED {
                        for lane in (0..GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                            let x = group.column as u32 + 4 * lane as u32;
                            // SAFETY: the frame runs at AVX2 at least (the row paths exist only then).
                            row[x as usize] = unsafe { pixel(self, positions, x, y, stats) };
                        }
                        return;
                    }
                    // SAFETY: AVX2 at least is available (the split depths of the bitmask exist only
                    // then, `split_horizon_applies`), and `group_visibility` takes the path of
                    // `self.simd`; the active lanes are covered pixels of the table, interior unless
                    // `bounded`; the table has at most `MAX_DIRECTIONS` directions and plans at
                    // most `MAX_PLANNED` samples.
                    let (visibility, taps) =
                        unsafe { bitmask_rows::group_visibility(self, &split.values, group, &lanes) };
                    stats.taps += taps;
                    visibility
                } else {
                    // SAFETY: AVX2 at least is available (the split depths exist only then) and the
                    // AVX-512 path is taken only at that level; the active lanes are covered pixels
                    // of the table, interior unless `bounded`; the table has at most
                    // `MAX_DIRECTIONS` directions (`split_horizon_applies`).
                    unsafe {
                        let horizons = &mut horizons[..directions];
                        stats.taps += if self.simd == SimdLevel::Avx512 {
                            horizon::horizon_group(self, &split.values, group, &lanes, horizons)
                        } else {
                            horizon::horizon_group_avx2(self, &split.values, group, &lanes, horizons)
                        };
                        horizon::slice_visibility_lanes(
                            &self.table_set.direction_sets[group.set],
                            horizons,
                            &lanes,
                            self.simd,
                        )
                    }
                };
                for lane in (0..GROUP).filter(|lane| group.active & (1 << lane) != 0) {
                    row[group.column as usize + 4 * lane] = map_occlusion(self.params, 1.0 - visibility[lane]);
                }
            };
            others.clear();
            self.split_groups(split, y, group, &mut others, &mut row_radii);
            for &x in &others {
                // SAFETY: as above.
                row[x] = unsafe { pixel(self, positions, x as u32, y, stats) };
            }
        }
    }
}
