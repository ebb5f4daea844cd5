//! Camera and the coordinate conventions used everywhere in ssrao.
//!
//! Conventions (written once, used by every crate and every shader):
//! - World and view space are right-handed; the camera looks down **-Z** in view space, **+Y** is up.
//! - *Linear depth* is the distance along the view axis: `depth = -z_view`, positive in front.
//! - Clip-space depth range is `[0, 1]` (wgpu); the standard projection maps near to 0, far to 1.
//! - Image row 0 is the **top** row; pixel `(x, y)` has its centre at `(x + 0.5, y + 0.5)`.
//! - NDC x grows to the right, NDC y grows upwards: `ndc = ((x + 0.5) / w * 2 - 1, 1 - (y + 0.5) / h * 2)`.
//! - G-buffer positions and normals are stored in **view space** (as the author's MRT pass did):
//!   AO depends only on distances and angles, which a rigid view transform preserves.

use glam::{Mat4, Vec2, Vec3};

/// How the camera projects view space onto the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Perspective projection with a vertical field of view in degrees.
    Perspective {
        /// Vertical field of view, degrees.
        fov_y_deg: f32,
    },
    /// Orthographic projection; `half_height` is half the view height in world units.
    Orthographic {
        /// Half the height of the view volume, world units.
        half_height: f32,
    },
}

impl Projection {
    /// The projection whose view is `grow` times as tall (and as wide) about the same axis: the
    /// tangent of the half field of view, or the half height, scaled.
    pub fn grown(self, grow: f32) -> Projection {
        match self {
            Projection::Perspective { fov_y_deg } => Projection::Perspective {
                fov_y_deg: ((fov_y_deg.to_radians() * 0.5).tan() * grow).atan().to_degrees() * 2.0,
            },
            Projection::Orthographic { half_height } => Projection::Orthographic {
                half_height: half_height * grow,
            },
        }
    }
}

/// A pinhole or orthographic camera with its viewport.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, world space.
    pub eye: Vec3,
    /// Point looked at, world space.
    pub target: Vec3,
    /// Approximate up direction, world space.
    pub up: Vec3,
    /// Projection kind and its parameter.
    pub projection: Projection,
    /// Near clip distance (linear depth).
    pub near: f32,
    /// Far clip distance (linear depth).
    pub far: f32,
    /// Viewport width in pixels.
    pub width: u32,
    /// Viewport height in pixels.
    pub height: u32,
}

impl Camera {
    /// Frames a bounding sphere: the camera looks at `center` from direction `view_dir`
    /// (pointing from the target towards the eye) so the whole sphere fits the view.
    pub fn framing(
        center: Vec3,
        radius: f32,
        view_dir: Vec3,
        up: Vec3,
        projection: Projection,
        width: u32,
        height: u32,
    ) -> Camera {
        let radius = radius.max(f32::MIN_POSITIVE);
        let aspect = width as f32 / height.max(1) as f32;
        let dir = view_dir.try_normalize().unwrap_or(Vec3::Z);
        let margin = 1.05;
        let (distance, projection) = match projection {
            Projection::Perspective { fov_y_deg } => {
                let half_y = (fov_y_deg.to_radians() * 0.5).max(1e-3);
                let half_x = (half_y.tan() * aspect).atan();
                let half = half_y.min(half_x);
                (radius * margin / half.sin(), projection)
            }
            Projection::Orthographic { .. } => {
                let half_height = radius * margin / aspect.min(1.0);
                (radius * 3.0, Projection::Orthographic { half_height })
            }
        };
        let near = (distance - radius * 1.5).max(distance * 1e-3);
        let far = distance + radius * 1.5;
        Camera {
            eye: center + dir * distance,
            target: center,
            up,
            projection,
            near,
            far,
            width,
            height,
        }
    }

    /// The same view with `margin` more pixels on every side (a guard band): pixel
    /// `(x + margin, y + margin)` of the result looks along the ray of pixel `(x, y)` of `self`, so
    /// AO computed on the larger image and cropped by [`crate::AoImage::crop`] sees occluders
    /// up to `margin` pixels outside the frame.
    pub fn with_guard_band(&self, margin: u32) -> Camera {
        let grow = (self.height + 2 * margin) as f32 / self.height.max(1) as f32;
        Camera {
            projection: self.projection.grown(grow),
            width: self.width + 2 * margin,
            height: self.height + 2 * margin,
            ..*self
        }
    }

    /// Width over height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height.max(1) as f32
    }

    /// World-to-view matrix (right-handed, looking down -Z).
    pub fn view_matrix(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up)
    }

    /// View-to-clip matrix with wgpu's `[0, 1]` depth range.
    pub fn projection_matrix(&self) -> Mat4 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => {
                // wgpu's NDC (depth in [0, 1], y up) is glam's "directx" convention.
                glam::camera::rh::proj::directx::perspective(fov_y_deg.to_radians(), self.aspect(), self.near, self.far)
            }
            Projection::Orthographic { half_height } => {
                let half_width = half_height * self.aspect();
                glam::camera::rh::proj::directx::orthographic(
                    -half_width,
                    half_width,
                    -half_height,
                    half_height,
                    self.near,
                    self.far,
                )
            }
        }
    }

    /// True for a perspective camera.
    pub fn is_perspective(&self) -> bool {
        matches!(self.projection, Projection::Perspective { .. })
    }

    /// NDC coordinates of a (possibly fractional) pixel position; pixel centres sit at `+0.5`.
    pub fn pixel_to_ndc(&self, px: f32, py: f32) -> Vec2 {
        Vec2::new(px / self.width as f32 * 2.0 - 1.0, 1.0 - py / self.height as f32 * 2.0)
    }

    /// NDC of the centre of integer pixel `(x, y)`. Computed as `(2x + 1 - w) / w`, which is exact
    /// in the numerator, so pixels mirrored about the image centre get exactly negated NDC and a
    /// mirror-symmetric scene renders bit-for-bit symmetric.
    pub fn pixel_center_ndc(&self, x: u32, y: u32) -> Vec2 {
        pixel_center_ndc(self.width as f32, self.height as f32, x, y)
    }

    /// Half extents of the view plane at linear depth 1 (perspective) or of the view volume
    /// (orthographic), in view-space units.
    fn half_extents(&self) -> Vec2 {
        match self.projection {
            Projection::Perspective { fov_y_deg } => {
                let half_y = (fov_y_deg.to_radians() * 0.5).tan();
                Vec2::new(half_y * self.aspect(), half_y)
            }
            Projection::Orthographic { half_height } => Vec2::new(half_height * self.aspect(), half_height),
        }
    }

    /// View-plane coordinates `c` of the centre of pixel `(x, y)`: the point there at linear depth
    /// `d` is `(c.x d, c.y d, -d)` (perspective) or `(c.x, c.y, -d)` (orthographic), exactly as
    /// [`Camera::unproject`] computes it.
    pub fn view_plane_coords(&self, x: u32, y: u32) -> Vec2 {
        self.pixel_center_ndc(x, y) * self.half_extents()
    }

    /// The factor of [`Camera::view_plane_coords`]: [`Camera::pixel_center_ndc`] times this.
    pub fn view_plane_coords_scale(&self) -> Vec2 {
        self.half_extents()
    }

    /// Change of [`Camera::view_plane_coords`] per pixel to the right (`x`) and down (`y`).
    pub fn view_plane_pixel_step(&self) -> Vec2 {
        let half = self.half_extents();
        Vec2::new(2.0 * half.x / self.width as f32, -2.0 * half.y / self.height as f32)
    }

    /// View-space position of the point at pixel `(x, y)` (integer pixel, centre sampled) and
    /// linear depth `depth`: the note's depth-only reconstruction (inverse projection).
    pub fn unproject(&self, x: u32, y: u32, depth: f32) -> Vec3 {
        let coords = self.view_plane_coords(x, y);
        if self.is_perspective() {
            Vec3::new(coords.x * depth, coords.y * depth, -depth)
        } else {
            Vec3::new(coords.x, coords.y, -depth)
        }
    }

    /// Primary ray through the centre of pixel `(x, y)`, in **view space**: origin and unit
    /// direction. A hit at parameter `t` has linear depth `-(origin + t * dir).z`.
    pub fn view_ray(&self, x: u32, y: u32) -> (Vec3, Vec3) {
        self.primary_rays().ray(x, y)
    }

    /// [`Camera::view_ray`] for many pixels: the per-camera terms (a tangent of the field of
    /// view) computed once.
    pub fn primary_rays(&self) -> PrimaryRays {
        PrimaryRays {
            width: self.width as f32,
            height: self.height as f32,
            half: self.half_extents(),
            perspective: self.is_perspective(),
        }
    }

    /// Pixels per world unit for a length lying in the view plane at linear depth `depth`.
    /// This is how the note projects the bounding-sphere fraction into screen space.
    pub fn pixels_per_unit(&self, depth: f32) -> f32 {
        let half = self.half_extents();
        let focal = self.height as f32 * 0.5 / half.y;
        if self.is_perspective() {
            focal / depth.max(1e-12)
        } else {
            focal
        }
    }

    /// Length of the viewport diagonal in pixels.
    pub fn viewport_diagonal(&self) -> f32 {
        ((self.width as f32).powi(2) + (self.height as f32).powi(2)).sqrt()
    }

    /// Transforms a world-space point to view space.
    pub fn world_to_view(&self, point: Vec3) -> Vec3 {
        self.view_matrix().transform_point3(point)
    }
}

/// [`Camera::pixel_center_ndc`] of a `w` x `h` image.
#[inline]
fn pixel_center_ndc(w: f32, h: f32, x: u32, y: u32) -> Vec2 {
    Vec2::new((2.0 * x as f32 + 1.0 - w) / w, (h - 2.0 * y as f32 - 1.0) / h)
}

/// The primary rays of a camera ([`Camera::primary_rays`]).
#[derive(Debug, Clone, Copy)]
pub struct PrimaryRays {
    width: f32,
    height: f32,
    half: Vec2,
    perspective: bool,
}

impl PrimaryRays {
    /// [`Camera::view_ray`] of pixel `(x, y)`, bit for bit.
    #[inline]
    pub fn ray(&self, x: u32, y: u32) -> (Vec3, Vec3) {
        let ndc = pixel_center_ndc(self.width, self.height, x, y);
        if self.perspective {
            let dir = Vec3::new(ndc.x * self.half.x, ndc.y * self.half.y, -1.0).normalize();
            (Vec3::ZERO, dir)
        } else {
            (Vec3::new(ndc.x * self.half.x, ndc.y * self.half.y, 0.0), Vec3::NEG_Z)
        }
    }
}

/// The guard band used unless one is given: the preset's pixel-radius clamp (how far outside
/// the frame an occluder can matter), at most a quarter of the smaller image side, in whole
/// multiples of 4 pixels so that the per-pixel rotation pattern (4 x 4) stays where it is and
/// pixels far from the edges get exactly the values they get without a guard band.
pub fn default_guard_band(max_radius_px: f32, width: u32, height: u32) -> u32 {
    let wanted = (max_radius_px.ceil().max(0.0) as u32).div_ceil(4) * 4;
    wanted.min(width.min(height) / 16 * 4)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(projection: Projection) -> Camera {
        Camera {
            eye: Vec3::new(1.0, 2.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            projection,
            near: 0.1,
            far: 100.0,
            width: 64,
            height: 48,
        }
    }

    #[test]
    fn unproject_lies_on_view_ray_and_matches_projection() {
        for projection in [
            Projection::Perspective { fov_y_deg: 50.0 },
            Projection::Orthographic { half_height: 3.0 },
        ] {
            let camera = cam(projection);
            let proj = camera.projection_matrix();
            for (x, y) in [(0, 0), (63, 47), (10, 30)] {
                let p = camera.unproject(x, y, 7.5);
                assert!((p.z + 7.5).abs() < 1e-5);
                let (origin, dir) = camera.view_ray(x, y);
                let t = (p - origin).length();
                assert!((origin + dir * t - p).length() < 1e-4);
                // The projection matrix puts the point back at the pixel centre.
                let clip = proj * p.extend(1.0);
                let ndc = clip.truncate() / clip.w;
                let expect = camera.pixel_to_ndc(x as f32 + 0.5, y as f32 + 0.5);
                assert!((ndc.x - expect.x).abs() < 1e-5 && (ndc.y - expect.y).abs() < 1e-5);
                assert!((0.0..=1.0).contains(&ndc.z));
            }
        }
    }

    #[test]
    fn view_plane_coords_step_by_pixel_and_unproject() {
        for projection in [
            Projection::Perspective { fov_y_deg: 50.0 },
            Projection::Orthographic { half_height: 3.0 },
        ] {
            let camera = cam(projection);
            let step = camera.view_plane_pixel_step();
            let origin = camera.view_plane_coords(10, 20);
            for (x, y) in [(11, 20), (10, 21), (40, 3)] {
                let coords = camera.view_plane_coords(x, y);
                let stepped = origin + step * Vec2::new(x as f32 - 10.0, y as f32 - 20.0);
                assert!((coords - stepped).abs().max_element() < 1e-5, "{coords} vs {stepped}");
                let p = camera.unproject(x, y, 7.5);
                let expect = if camera.is_perspective() { coords * 7.5 } else { coords };
                assert_eq!((p.x, p.y), (expect.x, expect.y));
            }
        }
    }

    #[test]
    fn guard_band_keeps_every_pixel_ray() {
        for projection in [
            Projection::Perspective { fov_y_deg: 50.0 },
            Projection::Orthographic { half_height: 3.0 },
        ] {
            let camera = cam(projection);
            let guarded = camera.with_guard_band(7);
            assert_eq!((guarded.width, guarded.height), (camera.width + 14, camera.height + 14));
            for (x, y) in [(0, 0), (63, 47), (10, 30)] {
                let (o1, d1) = camera.view_ray(x, y);
                let (o2, d2) = guarded.view_ray(x + 7, y + 7);
                assert!((o1 - o2).length() < 1e-5 && (d1 - d2).length() < 1e-5, "{x},{y}");
            }
        }
    }

    #[test]
    fn row_zero_is_top() {
        let camera = cam(Projection::Perspective { fov_y_deg: 60.0 });
        assert!(camera.unproject(32, 0, 1.0).y > 0.0);
        assert!(camera.unproject(32, 47, 1.0).y < 0.0);
        assert!(camera.unproject(0, 24, 1.0).x < 0.0);
    }

    #[test]
    fn framing_contains_sphere() {
        let camera = Camera::framing(
            Vec3::new(1.0, 0.0, 0.0),
            2.0,
            Vec3::new(0.0, 0.3, 1.0),
            Vec3::Y,
            Projection::Perspective { fov_y_deg: 45.0 },
            200,
            100,
        );
        let view = camera.view_matrix();
        let proj = camera.projection_matrix();
        for offset in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z] {
            let clip = proj * (view * (Vec3::new(1.0, 0.0, 0.0) + offset * 2.0).extend(1.0));
            let ndc = clip.truncate() / clip.w;
            assert!(ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z));
        }
    }
}
