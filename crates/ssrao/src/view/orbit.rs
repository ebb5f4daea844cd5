//! The viewer's camera: orbit around a target (drag, pan, zoom, pick) or fly (WASD + mouse).

use glam::Vec3;
use ssrao_core::{Camera, Projection};
use ssrao_scene::Scene;

/// Orbit / first-person camera state; [`OrbitCamera::camera`] turns it into a core [`Camera`]
/// with near and far recomputed from the scene's bounding sphere every frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    /// Point orbited (and looked at).
    pub target: [f32; 3],
    /// Eye distance from the target.
    pub distance: f32,
    /// Angle about the up axis, radians.
    pub yaw: f32,
    /// Elevation above the plane perpendicular to up, radians.
    pub pitch: f32,
    /// Up axis.
    pub up: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Orthographic projection (half height = distance x tan(fov / 2)).
    pub orthographic: bool,
}

fn basis(up: Vec3) -> (Vec3, Vec3) {
    let helper = if up.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
    let a = up.cross(helper).normalize();
    let b = up.cross(a);
    (a, b)
}

impl OrbitCamera {
    /// The scene's default framing, as an orbit.
    pub fn framing(scene: &Scene, width: u32, height: u32) -> OrbitCamera {
        let camera = scene
            .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, width, height)
            .unwrap_or(Camera {
                eye: Vec3::new(0.0, 0.0, 5.0),
                target: Vec3::ZERO,
                up: Vec3::Y,
                projection: Projection::Perspective { fov_y_deg: 45.0 },
                near: 0.1,
                far: 100.0,
                width,
                height,
            });
        OrbitCamera::looking(&camera)
    }

    /// The orbit whose camera is `camera` (its eye, target and up; its field of view, or for an
    /// orthographic camera the angle whose half height at the target is the camera's).
    pub fn looking(camera: &Camera) -> OrbitCamera {
        let offset = camera.eye - camera.target;
        let distance = offset.length().max(f32::MIN_POSITIVE);
        let dir = offset / distance;
        // The orbit's up is the camera's made perpendicular to the view: the same image.
        let up = (camera.up - dir * camera.up.dot(dir)).normalize_or(Vec3::Y);
        let (a, b) = basis(up);
        let (fov_y_deg, orthographic) = match camera.projection {
            Projection::Perspective { fov_y_deg } => (fov_y_deg, false),
            Projection::Orthographic { half_height } => ((half_height / distance).atan().to_degrees() * 2.0, true),
        };
        OrbitCamera {
            target: camera.target.to_array(),
            distance,
            yaw: dir.dot(b).atan2(dir.dot(a)),
            pitch: dir.dot(up).clamp(-1.0, 1.0).asin(),
            up: up.to_array(),
            fov_y_deg,
            orthographic,
        }
    }

    /// The camera of a TOML file: the `[camera]` table of a saved viewer state, or a file that
    /// is that table alone. The error names the file and what is wrong with it.
    pub fn from_file(path: &std::path::Path) -> Result<OrbitCamera, String> {
        let fail = |message: String| format!("{}: {message}", path.display());
        // A camera is a few lines; a file far larger is not one.
        const MOST_BYTES: u64 = 1 << 20;
        let metadata = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
        if !metadata.is_file() {
            return Err(fail("not a regular file".into()));
        }
        if metadata.len() > MOST_BYTES {
            return Err(fail(format!("{} bytes is too large for a camera file", metadata.len())));
        }
        let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
        let table: toml::Table = toml::from_str(&text).map_err(|e| fail(e.to_string()))?;
        let camera = match table.get("camera") {
            Some(camera) => camera.clone(),
            None => toml::Value::Table(table),
        };
        let orbit: OrbitCamera = camera
            .try_into()
            .map_err(|e: toml::de::Error| fail(format!("no camera in it: {}", e.message())))?;
        orbit.check().map_err(fail)?;
        Ok(orbit)
    }

    /// Refuses an orbit no view can be made from: values not finite, a distance not positive, an
    /// up of zero length, a field of view outside (0.5, 179) degrees.
    pub fn check(&self) -> Result<(), String> {
        let finite = self
            .target
            .iter()
            .chain(&self.up)
            .chain(&[self.distance, self.yaw, self.pitch, self.fov_y_deg])
            .all(|v| v.is_finite());
        if !finite {
            return Err("the camera holds a value that is not a finite number".into());
        }
        if self.distance <= 0.0 {
            return Err(format!("the camera's distance must be positive, got {}", self.distance));
        }
        if Vec3::from(self.up).length() < 1e-6 {
            return Err("the camera's up has no length".into());
        }
        if !(self.fov_y_deg > 0.5 && self.fov_y_deg < 179.0) {
            return Err(format!(
                "the camera's fov_y_deg must be in (0.5, 179) degrees, got {}",
                self.fov_y_deg
            ));
        }
        Ok(())
    }

    /// Unit vector from the target to the eye.
    pub fn direction(&self) -> Vec3 {
        let up = Vec3::from(self.up);
        let (a, b) = basis(up);
        (a * self.yaw.cos() + b * self.yaw.sin()) * self.pitch.cos() + up * self.pitch.sin()
    }

    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        Vec3::from(self.target) + self.direction() * self.distance
    }

    /// The core camera for a `width` x `height` view of a scene bounded by `(center, radius)`.
    pub fn camera(&self, width: u32, height: u32, bounds: (Vec3, f32)) -> Camera {
        let (center, radius) = bounds;
        let eye = self.eye();
        let to_center = eye.distance(center);
        // Everything within the bounding sphere stays between near and far from any eye.
        let near = (to_center - radius * 1.05).max(radius * 1e-3).max(self.distance * 1e-3);
        let far = to_center + radius * 1.05;
        let projection = if self.orthographic {
            Projection::Orthographic {
                half_height: self.distance * (self.fov_y_deg.to_radians() * 0.5).tan(),
            }
        } else {
            Projection::Perspective {
                fov_y_deg: self.fov_y_deg,
            }
        };
        Camera {
            // An orthographic eye backs off so nothing in the sphere is behind it.
            eye: if self.orthographic {
                Vec3::from(self.target) + self.direction() * (self.distance + 2.0 * radius)
            } else {
                eye
            },
            target: Vec3::from(self.target),
            up: Vec3::from(self.up),
            projection,
            near: if self.orthographic { radius * 1e-3 } else { near },
            far: if self.orthographic {
                self.distance + 2.0 * radius + to_center + radius * 1.05
            } else {
                far
            },
            width,
            height,
        }
    }

    /// Drag rotation: `dx`, `dy` in pixels. In fly mode the eye stays put and the view turns.
    pub fn rotate(&mut self, dx: f32, dy: f32, fly: bool) {
        let eye = self.eye();
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.55, 1.55);
        if fly {
            self.target = (eye - self.direction() * self.distance).to_array();
        }
    }

    /// Pan by `dx`, `dy` pixels of a view `height` pixels tall.
    pub fn pan(&mut self, dx: f32, dy: f32, height: u32) {
        let forward = -self.direction();
        let up = Vec3::from(self.up);
        let right = forward.cross(up).normalize_or(Vec3::X);
        let true_up = right.cross(forward);
        let scale = 2.0 * self.distance * (self.fov_y_deg.to_radians() * 0.5).tan() / height.max(1) as f32;
        let target = Vec3::from(self.target) + (-right * dx + true_up * dy) * scale;
        self.target = target.to_array();
    }

    /// Zoom by wheel steps (positive = closer).
    pub fn zoom(&mut self, steps: f32) {
        // No absolute floor: a scene may be a nanometre across in its file's units.
        self.distance = (self.distance * 0.88f32.powf(steps)).max(f32::MIN_POSITIVE);
    }

    /// First-person move: `forward`, `right`, `up` in units of `speed` (world units).
    pub fn fly(&mut self, forward: f32, right: f32, up: f32, speed: f32) {
        let f = -self.direction();
        let u = Vec3::from(self.up);
        let r = f.cross(u).normalize_or(Vec3::X);
        let delta = (f * forward + r * right + u * up) * speed;
        self.target = (Vec3::from(self.target) + delta).to_array();
    }

    /// Re-centres the orbit on a world point, keeping the eye where it is.
    pub fn center_on(&mut self, point: Vec3) {
        let eye = self.eye();
        let offset = eye - point;
        let distance = offset.length();
        if distance <= self.distance * 1e-6 {
            return;
        }
        let dir = offset / distance;
        let up = Vec3::from(self.up);
        let (a, b) = basis(up);
        self.target = point.to_array();
        self.distance = distance;
        self.yaw = dir.dot(b).atan2(dir.dot(a));
        self.pitch = dir.dot(up).clamp(-1.0, 1.0).asin();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_round_trips_the_default_camera() {
        let scene = ssrao_scene::builtin::default_scene();
        let reference = scene
            .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, 320, 240)
            .unwrap();
        let orbit = OrbitCamera::framing(&scene, 320, 240);
        assert!(orbit.eye().distance(reference.eye) < 1e-3 * orbit.distance);
        let camera = orbit.camera(320, 240, scene.framing_sphere().unwrap());
        assert!(camera.eye.distance(reference.eye) < 1e-3 * orbit.distance);
        assert!(camera.near > 0.0 && camera.far > camera.near);
    }

    #[test]
    fn center_on_keeps_the_eye() {
        let scene = ssrao_scene::builtin::room();
        let mut orbit = OrbitCamera::framing(&scene, 320, 240);
        let eye = orbit.eye();
        orbit.center_on(Vec3::new(0.3, 0.2, -0.1));
        assert!(orbit.eye().distance(eye) < 1e-4);
        assert_eq!(orbit.target, [0.3, 0.2, -0.1]);
    }
}
