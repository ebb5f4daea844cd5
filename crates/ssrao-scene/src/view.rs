//! The camera of a view of a scene: the scene's own view ([`ViewHint`]) or an eye, target and up
//! given by a user (in the file's coordinates), framed by the scene's framing sphere.

#[cfg(doc)]
use crate::Volume;
use crate::{Scene, ViewHint};
use glam::{DVec3, Vec3};
use ssrao_core::depth_input::Spelling;
use ssrao_core::{Camera, Projection};

/// How far from the scene's centre, in bounding radii, an eye or a target may be: farther, 32-bit
/// depths cannot tell the scene's surfaces apart.
pub const MAX_CAMERA_DISTANCE: f64 = 1e5;

/// The share of the frame's limiting side that the default view's geometry spans, as the "fit"
/// of Mol* and ChimeraX: the object fills the frame with a small margin.
pub const FRAME_FILL: f32 = 0.88;

/// A view asked for: the image size and, each optional, an eye, a target and an up direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewRequest {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The eye, in the file's coordinates (the scene's own view without it).
    pub eye: Option<DVec3>,
    /// The point looked at, in the file's coordinates (the scene's centre without it).
    pub target: Option<DVec3>,
    /// The up direction (the scene's own, or +y, without it).
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees.
    pub fov_deg: f32,
    /// An orthographic view framing the scene instead of a perspective one.
    pub ortho: bool,
}

impl Scene {
    /// The camera of `view`; errors name the settings as `spelling` spells them (`--eye` or
    /// `eye`).
    pub fn camera_for(&self, view: &ViewRequest, spelling: Spelling) -> Result<Camera, String> {
        let (center, radius) = self
            .framing_sphere()
            .ok_or_else(|| format!("scene '{}' is empty", self.name))?;
        if !(view.fov_deg.is_finite() && view.fov_deg > 0.5 && view.fov_deg < 179.0) {
            return Err(format!(
                "{} must be in (0.5, 179) degrees, got {}",
                spelling.name("fov"),
                view.fov_deg
            ));
        }
        let projection = if view.ortho {
            Projection::Orthographic { half_height: radius }
        } else {
            Projection::Perspective {
                fov_y_deg: view.fov_deg,
            }
        };
        let (w, h) = (view.width, view.height);
        // The points are in the file's coordinates; the scene may have been recentred.
        let in_scene = |name: &str, point: Option<DVec3>| -> Result<Option<Vec3>, String> {
            let Some(point) = point else { return Ok(None) };
            let local = point - self.offset;
            let distance = local.distance(center.as_dvec3());
            if !distance.is_finite() || distance > MAX_CAMERA_DISTANCE * radius as f64 {
                return Err(format!(
                    "{} {},{},{} is {distance:.3e} from the scene's centre, over {MAX_CAMERA_DISTANCE:.0e} \
                        times its bounding radius {radius}: 32-bit depths that far cannot resolve the scene",
                    spelling.name(name),
                    point.x,
                    point.y,
                    point.z
                ));
            }
            Ok(Some(local.as_vec3()))
        };
        let (eye, target) = (in_scene("eye", view.eye)?, in_scene("target", view.target)?);
        // An up given replaces the scene's own up.
        let hint = match (view.up, self.view) {
            (Some(up), ViewHint::Framing { direction, .. }) => ViewHint::Framing { direction, up },
            (Some(up), ViewHint::LookAt { eye, target, .. }) => ViewHint::LookAt { eye, target, up },
            (None, hint) => hint,
        };
        let camera = match (eye, target, hint) {
            (Some(eye), target, _) => {
                let up = view.up.unwrap_or(Vec3::Y);
                look_at(eye, target.unwrap_or(center), up, center, radius, projection, w, h)
            }
            (None, target, ViewHint::LookAt { eye, target: own, up }) => {
                look_at(eye, target.unwrap_or(own), up, center, radius, projection, w, h)
            }
            (None, None, ViewHint::Framing { direction, up }) => {
                let sphere = Camera::framing(center, radius, direction, up, projection, w, h);
                self.fitted(&sphere, (center, radius), FRAME_FILL).unwrap_or(sphere)
            }
            (None, Some(target), ViewHint::Framing { direction, up }) => {
                let mut camera = Camera::framing(target, radius, direction, up, projection, w, h);
                camera.far += center.distance(target);
                camera
            }
        };
        let forward = camera.target - camera.eye;
        // Relative to the scene: a molecule in metres is 1e-9 across.
        if forward.length() <= radius * 1e-6 {
            return Err(format!(
                "{} and {} coincide",
                spelling.name("eye"),
                spelling.name("target")
            ));
        }
        if forward.normalize().cross(camera.up.normalize_or_zero()).length() < 1e-4 {
            return Err(format!("{} is parallel to the view direction", spelling.name("up")));
        }
        Ok(camera)
    }
}

/// A camera at `eye` looking at `target`, with clip planes and (orthographic) extent chosen from
/// the bounding sphere `(center, radius)` so the whole scene is inside the view volume.
#[allow(clippy::too_many_arguments)]
pub fn look_at(
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    center: Vec3,
    radius: f32,
    projection: Projection,
    width: u32,
    height: u32,
) -> Camera {
    let distance = eye.distance(center);
    let aspect = width as f32 / height.max(1) as f32;
    let projection = match projection {
        Projection::Orthographic { .. } => Projection::Orthographic {
            half_height: radius * 1.05 / aspect.min(1.0),
        },
        p => p,
    };
    Camera {
        eye,
        target,
        up,
        projection,
        near: (distance - radius * 1.5).max(radius * 1e-3),
        far: distance + radius * 1.5,
        width,
        height,
    }
}

impl Scene {
    /// Calls `visit(point, pad)` for the geometry that framing must keep in view: every sphere
    /// (its centre, padded by its radius), cylinder end, box corner, mesh vertex, and each
    /// volume's isosurface ([`Volume::visit_surface_points`], not the volume's box);
    /// the ground of [`Scene::add_ground`] is left out, and with a [`Scene::bulk`] the points far
    /// outside it too.
    fn visit_framed(&self, mut visit: impl FnMut(Vec3, f32)) {
        let keep = |p: Vec3, pad: f32| match self.bulk {
            Some((center, radius)) => p.distance(center) - pad <= radius * 1.01,
            None => true,
        };
        let mut visit = |p: Vec3, pad: f32| {
            if keep(p, pad) {
                visit(p, pad)
            }
        };
        for s in &self.spheres {
            visit(s.center, s.radius);
        }
        for c in &self.cylinders {
            visit(c.a, c.radius);
            visit(c.b, c.radius);
        }
        for (index, b) in self.boxes.iter().enumerate() {
            if Some(index) == self.ground {
                continue;
            }
            for corner in 0..8 {
                visit(box_corner(b.min, b.max, corner), 0.0);
            }
        }
        for m in &self.meshes {
            for &p in &m.positions {
                visit(p, 0.0);
            }
        }
        for v in &self.volumes {
            v.visit_surface_points(|p| visit(p, 0.0));
        }
    }

    /// `camera` (a framing of the scene's sphere) turned into a fit of the geometry itself: the
    /// same direction and up, the target moved to the middle of the geometry as seen, and the
    /// eye brought in (or the orthographic extent shrunk) until the geometry spans `fill` of the
    /// frame's limiting side. Near and far still hold the whole `sphere`. `None` for a scene
    /// with nothing to frame.
    pub(crate) fn fitted(&self, camera: &Camera, sphere: (Vec3, f32), fill: f32) -> Option<Camera> {
        let forward = (camera.target - camera.eye).try_normalize()?;
        let right = forward.cross(camera.up).try_normalize()?;
        let up = right.cross(forward);
        let center = camera.target;
        // Extents across the view, about the current target.
        let (mut lo, mut hi) = (glam::Vec2::splat(f32::INFINITY), glam::Vec2::splat(f32::NEG_INFINITY));
        self.visit_framed(|p, pad| {
            let q = p - center;
            let across = glam::Vec2::new(q.dot(right), q.dot(up));
            lo = lo.min(across - pad);
            hi = hi.max(across + pad);
        });
        if !(lo.x <= hi.x && lo.y <= hi.y) {
            return None;
        }
        let middle = (lo + hi) * 0.5;
        let target = center + right * middle.x + up * middle.y;
        let aspect = camera.width as f32 / camera.height.max(1) as f32;
        let (sphere_center, sphere_radius) = sphere;
        let mut fitted = *camera;
        fitted.target = target;
        match camera.projection {
            Projection::Perspective { fov_y_deg } => {
                let tan_y = (fov_y_deg.to_radians() * 0.5).tan() * fill;
                let tan_x = tan_y * aspect;
                // The eye's distance from the target that keeps each point inside the frame:
                // its offset across over the tangent, plus how far it stands towards the eye.
                let mut distance: f32 = 0.0;
                self.visit_framed(|p, pad| {
                    let q = p - target;
                    let toward_eye = -q.dot(forward);
                    let x = (q.dot(right).abs() + pad) / tan_x;
                    let y = (q.dot(up).abs() + pad) / tan_y;
                    distance = distance.max(x.max(y) + toward_eye);
                });
                if !(distance.is_finite() && distance > 0.0) {
                    return None;
                }
                fitted.eye = target - forward * distance;
                let to_center = fitted.eye.distance(sphere_center);
                fitted.near = (to_center - sphere_radius * 1.5).max(to_center * 1e-3);
                fitted.far = to_center + sphere_radius * 1.5;
            }
            Projection::Orthographic { .. } => {
                let half = (hi - lo) * 0.5;
                let half_height = (half.y.max(half.x / aspect) / fill).max(f32::MIN_POSITIVE);
                fitted.projection = Projection::Orthographic { half_height };
                fitted.eye = target - forward * camera.eye.distance(camera.target);
            }
        }
        Some(fitted)
    }
}

/// Corner `index` (0-7, a bit per axis) of the box from `min` to `max`.
fn box_corner(min: Vec3, max: Vec3, index: usize) -> Vec3 {
    Vec3::new(
        if index & 1 == 0 { min.x } else { max.x },
        if index & 2 == 0 { min.y } else { max.y },
        if index & 4 == 0 { min.z } else { max.z },
    )
}
