//! The camera of a view of a scene: the scene's own view ([`ViewHint`]) or an eye, target and up
//! given by a user (in the file's coordinates), framed by the scene's framing sphere.

use crate::{Scene, ViewHint};
use glam::{DVec3, Vec3};
use ssrao_core::depth_input::Spelling;
use ssrao_core::{Camera, Projection};

/// How far from the scene's centre, in bounding radii, an eye or a target may be: farther, 32-bit
/// depths cannot tell the scene's surfaces apart.
pub const MAX_CAMERA_DISTANCE: f64 = 1e5;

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
            (None, target, ViewHint::Framing { direction, up }) => {
                let target = target.unwrap_or(center);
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
