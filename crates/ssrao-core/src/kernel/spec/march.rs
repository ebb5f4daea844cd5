//! What both visibility estimators (the horizon integral and the bitmask) share about one
//! shaded point: its march ([`VisibilityMarch`]: the pixel's view-plane coordinates, the view
//! vector, the radius) and its tangent plane, and how a sample's view-space position is
//! reconstructed from its depth.

use crate::kernel::frame::{Frame, Shaded};
use crate::kernel::taps::TapTable;
use glam::{Vec2, Vec3};

/// The visibility estimators ignore samples less than this (as a sine, about 0.57 degrees)
/// above the tangent plane of the shaded point.
pub const TANGENT_EPSILON: f32 = 0.01;
/// [`TANGENT_EPSILON`] squared.
pub(crate) const TANGENT_EPSILON_SQ: f32 = TANGENT_EPSILON * TANGENT_EPSILON;

/// The tangent plane of a shaded point as the bitmask's marches test it: a sample `(dx, dy)`
/// pixels from the shaded pixel at linear depth `depth` lies [`TangentPlane::rise`] above it.
/// That is `N . (S - P)` for the sample's view-space position `S`, regrouped so that the part
/// that changes per sample is two products and three sums: the row march tests every sample of
/// every direction (BENCHMARKS.md), and every path computes it in this order, so alike.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct TangentPlane {
    /// `N . (plane, -1)` (perspective) or `N.xy . plane - N . P` (orthographic).
    pub(crate) base: f32,
    /// `N.x step.x` and `N.y step.y`: the change of `base` per pixel of offset.
    pub(crate) per_dx: f32,
    pub(crate) per_dy: f32,
    /// `N . P` (perspective) or `N.z` (orthographic).
    pub(crate) other: f32,
}

impl TangentPlane {
    /// The plane of the point `position` with unit normal `normal` at the pixel with
    /// view-plane coordinates `plane`, samples stepped by `step` per pixel.
    pub(crate) fn new(position: Vec3, normal: Vec3, plane: Vec2, step: Vec2, perspective: bool) -> TangentPlane {
        let lateral = normal.x * plane.x + normal.y * plane.y;
        let (base, other) = if perspective {
            (lateral - normal.z, normal.dot(position))
        } else {
            (lateral - normal.dot(position), normal.z)
        };
        TangentPlane {
            base,
            per_dx: normal.x * step.x,
            per_dy: normal.y * step.y,
            other,
        }
    }

    /// `N . (S - P)` for the sample `(dx, dy)` pixels away at linear depth `depth`.
    #[inline(always)]
    pub(crate) fn rise(&self, dx: f32, dy: f32, depth: f32, perspective: bool) -> f32 {
        let along = (self.base + dx * self.per_dx) + dy * self.per_dy;
        if perspective {
            depth * along - self.other
        } else {
            along - self.other * depth
        }
    }
}

/// What the horizon march of one shaded point needs besides the frame.
pub(crate) struct VisibilityMarch<'t> {
    pub(crate) shaded: &'t Shaded,
    pub(crate) table: &'t TapTable,
    /// [`Camera::view_plane_coords`](crate::Camera::view_plane_coords) of the shaded pixel.
    pub(crate) plane: Vec2,
    /// Unit vector from the shaded point towards the eye (perspective) or `+z`.
    pub(crate) view: Vec3,
    /// The world radius squared.
    pub(crate) radius_sq: f32,
    /// [`AoParams::thickness`](crate::params::AoParams::thickness) in world units, squared.
    pub(crate) thickness_sq: f32,
    /// `1 / depth` of the shaded point: scales lines of sight to about unit length.
    pub(crate) line_scale: f32,
    /// The shaded point's tangent plane (the bitmask's test of its samples).
    pub(crate) tangent: TangentPlane,
}

impl VisibilityMarch<'_> {
    /// View-space position of the sample `(dx, dy)` pixels away with linear depth `depth`:
    /// [`Camera::unproject`](crate::Camera::unproject) with the sample's view-plane coordinates stepped from the shaded
    /// pixel's. The SIMD twins compute it with the same operations in the same order.
    #[inline(always)]
    pub(crate) fn sample_position(&self, step: Vec2, dx: f32, dy: f32, depth: f32, perspective: bool) -> Vec3 {
        let coords_x = self.plane.x + dx * step.x;
        let coords_y = self.plane.y + dy * step.y;
        if perspective {
            Vec3::new(coords_x * depth, coords_y * depth, -depth)
        } else {
            Vec3::new(coords_x, coords_y, -depth)
        }
    }
}

impl Frame<'_> {
    /// What the visibility estimators' marches need about shaded point `shaded` of pixel
    /// `(x, y)` with tap table `table` and world radius `world_radius`.
    pub(crate) fn visibility_march<'t>(
        &self,
        shaded: &'t Shaded,
        table: &'t TapTable,
        x: u32,
        y: u32,
        world_radius: f32,
    ) -> VisibilityMarch<'t> {
        let thickness = self.params.thickness * world_radius;
        let plane = self.camera.pixel_center_ndc(x, y) * self.plane_half;
        VisibilityMarch {
            shaded,
            table,
            plane,
            tangent: TangentPlane::new(
                shaded.position,
                shaded.normal,
                plane,
                self.plane_step,
                self.camera.is_perspective(),
            ),
            view: if self.camera.is_perspective() {
                (-shaded.position).normalize_or(Vec3::Z)
            } else {
                Vec3::Z
            },
            radius_sq: world_radius * world_radius,
            thickness_sq: thickness * thickness,
            line_scale: 1.0 / (-shaded.position.z).max(f32::MIN_POSITIVE),
        }
    }
}
