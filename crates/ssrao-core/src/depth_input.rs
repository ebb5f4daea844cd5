//! A G-buffer from another renderer's depth (and normal) images: the conventions of `ssrao ao`
//! and of the Python package's `ssrao.ao`, written down once.
//!
//! - The view is the camera's own space (x right, y up, looking down -z), so only the projection
//!   is needed: a vertical field of view, a vertical focal length in pixels, or the half height
//!   of an orthographic view.
//! - Depth is linear view depth (`-z`) for float data and a normalised 0..1 ramp from `near` to
//!   `far` for integer images (PNG) unless an encoding is given, or stored units times a depth
//!   scale (a depth camera's millimetres); a distance along each pixel's ray (what some
//!   renderers store) is converted to view depth.
//! - Background: values that are not finite or not positive once decoded, beyond `far` (linear
//!   depth without `far`: [`BACKGROUND_DEPTH`] and beyond, the empty-pixel value renderers such as
//!   Blender write), and the far-plane value 1 of normalised and hardware depth.
//! - Normals (optional; reconstructed from depth without them) are view-space unit vectors,
//!   signed for float data and `n * 0.5 + 0.5` for integer images unless an encoding is given,
//!   turned to face the camera (negated where the depth shows a back face, bent where a smooth
//!   normal faces away along a silhouette); y and z flips adapt other axis conventions;
//!   world-space normals are brought to view space with the camera's camera-to-world rotation
//!   `M` (normals by `M^T`).
//! - The scene's bounding sphere (for the default radius, a fraction of it) is the sphere around
//!   the box of the reconstructed points.
//!
//! Errors name the setting at fault as the caller spells it ([`Spelling`]): `--near` on the
//! command line, `near` in Python.

use crate::{bend_to_eye, denoise_depth, face_eye, Camera, GBuffer, Projection};
use glam::{Mat3, Vec3};

/// Width of the depth denoiser's range kernel, relative to the pixel's depth: a few times the
/// noise of depth cameras (0.1-0.5% of the depth at their working range), a fraction of the
/// jump at a silhouette.
pub const DENOISE_RELATIVE_SIGMA: f32 = 0.01;

/// The largest denoiser radius, in pixels.
pub const MAX_DENOISE_RADIUS_PX: u32 = 32;

/// Linear depths from here on are background unless a far plane says otherwise.
pub const BACKGROUND_DEPTH: f32 = 1e9;

/// The vertical field of view taken when no projection is given, in degrees.
pub const DEFAULT_FOV_DEG: f32 = 45.0;

/// What stored depth values are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepthEncoding {
    /// Linear view depth in world units.
    Linear,
    /// 0 at `near`, 1 at `far`, linear in between (1 = background).
    Normalized,
    /// A [0, 1] hardware depth buffer of a perspective projection from `near` to `far` (OpenGL
    /// or wgpu/D3D/Vulkan depth: 0 near, 1 far; 1 = background).
    Ndc,
    /// Reversed-Z hardware depth: 1 near, 0 far (0 = background).
    ReversedNdc,
}

/// How stored normal components map to [-1, 1].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalEncoding {
    /// Components in [-1, 1].
    Signed,
    /// Components in [0, 1]: `n * 0.5 + 0.5`.
    Unsigned,
}

/// How a front end spells its settings in the errors of [`depth_frame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spelling {
    /// Command-line flags: `--near`.
    Flags,
    /// Python keyword arguments: `near`, `depth_kind`.
    Keywords,
}

impl Spelling {
    /// The setting `name` (a command-line flag's name without the dashes) as this front end
    /// spells it.
    pub fn name(self, name: &str) -> String {
        match self {
            Spelling::Flags => format!("--{name}"),
            Spelling::Keywords => match name {
                "depth-encoding" => "depth_kind".into(),
                _ => name.replace('-', "_"),
            },
        }
    }
}

/// How the projection of the camera that rendered the images is given: at most one of the
/// three (none: a [`DEFAULT_FOV_DEG`] perspective).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProjectionInput {
    /// Vertical field of view in degrees.
    pub fov_deg: Option<f32>,
    /// Vertical focal length in pixels (a pinhole camera's fy); the principal point is the image
    /// centre.
    pub focal_px: Option<f32>,
    /// Half the view height of an orthographic camera, in world units.
    pub ortho_half_height: Option<f32>,
}

impl ProjectionInput {
    /// The projection of an image `height` pixels tall.
    pub fn projection(&self, height: u32, spelling: Spelling) -> Result<Projection, String> {
        let name = |n: &str| spelling.name(n);
        let given = [
            self.fov_deg.is_some(),
            self.focal_px.is_some(),
            self.ortho_half_height.is_some(),
        ];
        if given.iter().filter(|&&g| g).count() > 1 {
            return Err(format!(
                "give one of {}, {} and {}",
                name("fov"),
                name("focal-px"),
                name("ortho-half-height")
            ));
        }
        match (self.fov_deg, self.focal_px, self.ortho_half_height) {
            (_, _, Some(h)) if h.is_finite() && h > 0.0 => Ok(Projection::Orthographic { half_height: h }),
            (_, _, Some(h)) => Err(format!("{} must be > 0, got {h}", name("ortho-half-height"))),
            (_, Some(f), _) if f.is_finite() && f > 0.0 => Ok(Projection::Perspective {
                fov_y_deg: (2.0 * (height as f32 / (2.0 * f)).atan()).to_degrees(),
            }),
            (_, Some(f), _) => Err(format!("{} must be > 0, got {f}", name("focal-px"))),
            (fov, None, None) => {
                let fov = fov.unwrap_or(DEFAULT_FOV_DEG);
                if fov.is_finite() && fov > 0.0 && fov < 180.0 {
                    Ok(Projection::Perspective { fov_y_deg: fov })
                } else {
                    Err(format!("{} must be in (0, 180) degrees, got {fov}", name("fov")))
                }
            }
        }
    }
}

/// Everything [`depth_frame`] needs to know about the images besides their values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DepthConventions {
    /// The camera's projection.
    pub projection: ProjectionInput,
    /// What the depth values are (`None`: linear for float data, normalized for integer images).
    pub encoding: Option<DepthEncoding>,
    /// Linear depth in world units per stored unit (0 = no data); implies linear depth.
    pub depth_scale: Option<f32>,
    /// The depth is the distance from the eye along each pixel's ray.
    pub ray_distance: bool,
    /// Near plane (world units), for the normalized and ndc encodings.
    pub near: Option<f32>,
    /// Far plane (world units; infinite allowed for the ndc encodings); linear depth beyond it is
    /// background.
    pub far: Option<f32>,
    /// Edge-preserving smoothing radius of the depth in pixels (0: the depth as given).
    pub denoise_radius_px: u32,
    /// How the normals are stored (`None`: signed for float data, unsigned for integer images).
    pub normal_encoding: Option<NormalEncoding>,
    /// For world-space normals: the 3x3 part of the camera-to-world matrix (its columns the
    /// camera's axes in the world, in `camera_convention`).
    pub camera_to_world: Option<Mat3>,
    /// Which camera axes the columns of `camera_to_world` are.
    pub camera_convention: CameraConvention,
    /// Negate the normals' y after any change of space.
    pub flip_normal_y: bool,
    /// Negate the normals' z after any change of space.
    pub flip_normal_z: bool,
}

/// The axes of a camera-to-world matrix's first three columns, as renderers write them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum CameraConvention {
    /// Right, up, backward: the camera looks down its -z (OpenGL, Blender, three.js, ssrao).
    #[default]
    OpenGl,
    /// Right, down, forward: the camera looks down its +z, image rows downwards (OpenCV, COLMAP,
    /// most depth cameras).
    OpenCv,
    /// Left, up, forward: the camera looks down its +z (Mitsuba 3's `to_world`).
    Mitsuba,
}

impl CameraConvention {
    /// The signs that turn this convention's camera axes into ssrao's (right, up, backward).
    fn to_opengl(self) -> Vec3 {
        match self {
            CameraConvention::OpenGl => Vec3::ONE,
            CameraConvention::OpenCv => Vec3::new(1.0, -1.0, -1.0),
            CameraConvention::Mitsuba => Vec3::new(-1.0, 1.0, -1.0),
        }
    }
}

/// One image plane or three, as decoded: row-major, row 0 at the top.
#[derive(Debug, Clone, Copy)]
pub struct StoredImage<'a, const CHANNELS: usize> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One plane of `width * height` values per channel.
    pub planes: [&'a [f32]; CHANNELS],
    /// For an integer image (PNG) read as 0..1, the stored value that reads as 1 (255, 65535);
    /// `None` for float data, taken as stored.
    pub integer_max: Option<f32>,
}

/// A depth-only G-buffer built from images, with the camera and scene size the kernel needs.
#[derive(Debug, Clone)]
pub struct DepthFrame {
    /// Linear depth and eye-facing view-space normals; background is infinitely deep.
    pub gbuffer: GBuffer,
    /// The camera at the origin looking down -z, its clip planes around the depth range.
    pub camera: Camera,
    /// Half the diagonal of the box of the reconstructed points.
    pub bounding_radius: f32,
    /// The depth encoding the values were read in.
    pub encoding: DepthEncoding,
    /// Pixels with a depth in range.
    pub covered: usize,
    /// The nearest and farthest linear depth covered.
    pub depth_range: (f32, f32),
    /// Covered pixels whose given normal faces away from the camera before it is turned to face
    /// it: most of them is the sign of a wrong space, convention or flipped axis.
    pub normals_facing_away: usize,
}

impl DepthFrame {
    /// A warning where most given normals face away from the camera (`None` otherwise).
    pub fn facing_warning(&self, spelling: Spelling) -> Option<String> {
        (self.normals_facing_away * 2 > self.covered).then(|| {
            format!(
                "{} of {} normals face away from the camera: check {}, {} and {}/{}",
                self.normals_facing_away,
                self.covered,
                spelling.name("normal-space"),
                spelling.name("camera-convention"),
                spelling.name("flip-normal-y"),
                spelling.name("flip-normal-z")
            )
        })
    }
}

/// The linear view depth of a stored depth value `v` in `encoding` (clip planes `near`,
/// `far`; `far` may be infinite for the ndc encodings), `None` for background.
pub fn linear_depth(encoding: DepthEncoding, near: f32, far: f32, v: f32) -> Option<f32> {
    let (near, far, v) = (near as f64, far as f64, v as f64);
    let (inside, depth) = match encoding {
        // Without a far plane, 1e9 and beyond is the "nothing here" marker renderers write for
        // empty pixels (Blender: 1e10) rather than geometry.
        DepthEncoding::Linear => (v > 0.0 && v < far, v),
        DepthEncoding::Normalized => ((0.0..1.0).contains(&v), near + v * (far - near)),
        // Perspective [0, 1] window depth (wgpu, Vulkan, D3D, and OpenGL's after its depth
        // range): d = f (z - n) / (z (f - n)), so z = n f / (f - d (f - n)); n / (1 - d) for an
        // infinite far plane.
        DepthEncoding::Ndc => (
            (0.0..1.0).contains(&v),
            if far.is_infinite() {
                near / (1.0 - v)
            } else {
                near * far / (far - v * (far - near))
            },
        ),
        // Reversed Z: d = n (f - z) / (z (f - n)), so z = n f / (n + d (f - n)); n / d for an
        // infinite far plane.
        DepthEncoding::ReversedNdc => (
            v > 0.0 && v <= 1.0,
            if far.is_infinite() {
                near / v
            } else {
                near * far / (near + v * (far - near))
            },
        ),
    };
    (inside && depth.is_finite()).then_some(depth as f32)
}

/// The encoding and clip planes of `conventions` for depth stored as float data or not, checked.
fn clip_planes(
    conventions: &DepthConventions,
    float: bool,
    spelling: Spelling,
) -> Result<(DepthEncoding, f32, f32), String> {
    let name = |n: &str| spelling.name(n);
    let linear_scaled = conventions.depth_scale.is_some();
    if linear_scaled && conventions.encoding.is_some_and(|e| e != DepthEncoding::Linear) {
        return Err(format!(
            "{} gives linear depth: it does not go with another {}",
            name("depth-scale"),
            name("depth-encoding")
        ));
    }
    let encoding = conventions.encoding.unwrap_or(if float || linear_scaled {
        DepthEncoding::Linear
    } else {
        DepthEncoding::Normalized
    });
    match (encoding, conventions.near, conventions.far) {
        (DepthEncoding::Linear, _, far) => Ok((encoding, 0.0, far.unwrap_or(BACKGROUND_DEPTH))),
        // An infinite far plane: the reversed-Z projection most engines use.
        (DepthEncoding::Ndc | DepthEncoding::ReversedNdc, Some(n), Some(f))
            if n.is_finite() && n > 0.0 && f == f32::INFINITY =>
        {
            Ok((encoding, n, f))
        }
        (_, Some(n), Some(f)) if n.is_finite() && f.is_finite() && n > 0.0 && f > n => Ok((encoding, n, f)),
        (_, Some(n), Some(f)) => Err(format!(
            "need 0 < {} < {}, got {n} and {f} (an infinite far plane only with the ndc encodings)",
            name("near"),
            name("far")
        )),
        _ => Err(format!(
            "the {encoding:?} depth encoding needs {} and {} (integer depth is read as normalized \
             unless {} says otherwise)",
            name("near"),
            name("far"),
            name("depth-encoding")
        )),
    }
}

/// The G-buffer, camera and scene size of a depth image (and a normal image of the same size),
/// stored as `conventions` describe; errors name the setting at fault as `spelling` spells it.
pub fn depth_frame(
    depth: &StoredImage<'_, 1>,
    normals: Option<&StoredImage<'_, 3>>,
    conventions: &DepthConventions,
    spelling: Spelling,
) -> Result<DepthFrame, String> {
    let name = |n: &str| spelling.name(n);
    let (width, height) = (depth.width, depth.height);
    let pixels = width as usize * height as usize;
    if pixels == 0 {
        return Err("the depth image is empty".into());
    }
    if depth.planes[0].len() != pixels {
        return Err(format!(
            "the depth holds {} values for {width}x{height} pixels",
            depth.planes[0].len()
        ));
    }
    if let Some(normals) = normals {
        if (normals.width, normals.height) != (width, height) {
            return Err(format!(
                "the normals are {}x{} pixels, the depth {width}x{height}",
                normals.width, normals.height
            ));
        }
        if normals.planes.iter().any(|plane| plane.len() != pixels) {
            return Err(format!(
                "the normals do not hold 3 values for each of {width}x{height} pixels"
            ));
        }
    }
    let projection = conventions.projection.projection(height, spelling)?;
    let per_value = match conventions.depth_scale {
        Some(scale) if scale.is_finite() && scale > 0.0 => Some(scale * depth.integer_max.unwrap_or(1.0)),
        Some(scale) => {
            return Err(format!(
                "{} must be a finite number > 0, got {scale}",
                name("depth-scale")
            ))
        }
        None => None,
    };
    let (encoding, near, far) = clip_planes(conventions, depth.integer_max.is_none(), spelling)?;
    if conventions.denoise_radius_px > MAX_DENOISE_RADIUS_PX {
        return Err(format!(
            "{} is a radius in pixels, at most {MAX_DENOISE_RADIUS_PX}: got {}",
            name("depth-denoise"),
            conventions.denoise_radius_px
        ));
    }
    let world_to_view = match conventions.camera_to_world {
        Some(matrix) => {
            let determinant = matrix.determinant();
            if !(matrix.is_finite() && determinant.abs() > 1e-12) {
                return Err(format!(
                    "{}: the matrix's 3x3 part is singular",
                    name("camera-to-world")
                ));
            }
            if normals.is_none() {
                return Err(format!(
                    "{} brings world-space normals to the view, and no normals are given",
                    name("camera-to-world")
                ));
            }
            // The columns as ssrao's camera axes; positions go view -> world by M, so normals
            // go back by M^T (the inverse transpose of M^-1), scale or not.
            let matrix = matrix * Mat3::from_diagonal(conventions.camera_convention.to_opengl());
            Some(matrix.transpose())
        }
        None => None,
    };

    // The camera's own space is the world: eye at the origin looking down -z.
    let mut camera = Camera {
        eye: Vec3::ZERO,
        target: Vec3::NEG_Z,
        up: Vec3::Y,
        projection,
        near: 1e-6,
        far: f32::MAX,
        width,
        height,
    };
    let mut gbuffer = GBuffer::new(width, height).without_positions();
    for (i, &stored) in depth.planes[0].iter().enumerate() {
        let value = per_value.map_or(stored, |per_value| stored * per_value);
        let mut linear = linear_depth(encoding, near, far, value).unwrap_or(f32::INFINITY);
        if conventions.ray_distance && linear.is_finite() && camera.is_perspective() {
            // The pixel's ray at unit view depth has length |(ndc * half extents, 1)|.
            let (x, y) = ((i % width as usize) as u32, (i / width as usize) as u32);
            linear /= camera.unproject(x, y, 1.0).length();
        }
        gbuffer.depth[i] = if linear.is_finite() { linear } else { f32::INFINITY };
    }
    if conventions.denoise_radius_px > 0 {
        gbuffer.depth = denoise_depth(
            &gbuffer.depth,
            width,
            conventions.denoise_radius_px,
            DENOISE_RELATIVE_SIGMA,
        );
    }
    let covered = gbuffer.covered_count();
    if covered == 0 {
        return Err(format!(
            "no pixel has a depth in range ({encoding:?} encoding): nothing to shade"
        ));
    }
    let (mut low, mut high) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    let (mut nearest, mut farthest) = (f32::MAX, 0.0f32);
    for y in 0..height {
        for x in 0..width {
            let i = gbuffer.index(x, y);
            if gbuffer.is_covered(i) {
                let p = gbuffer.position_at(&camera, x, y);
                (low, high) = (low.min(p), high.max(p));
                (nearest, farthest) = (nearest.min(gbuffer.depth[i]), farthest.max(gbuffer.depth[i]));
            }
        }
    }
    // No absolute floors: depth may be in any unit.
    camera.near = (nearest * 0.5).max(f32::MIN_POSITIVE);
    camera.far = farthest * 2.0;
    let bounding_radius = (0.5 * (high - low).length()).max(f32::MIN_POSITIVE);
    if !bounding_radius.is_finite() {
        return Err(format!(
            "the points of this depth image span more than a 32-bit float holds: check the camera \
             ({} or {}) and the depth's scale",
            name("fov"),
            name("ortho-half-height")
        ));
    }

    let from_depth = gbuffer.normals_from_depth(&camera);
    let mut normals_facing_away = 0;
    let signed = conventions
        .normal_encoding
        .map_or(normals.is_some_and(|n| n.integer_max.is_none()), |e| {
            e == NormalEncoding::Signed
        });
    for y in 0..height {
        for x in 0..width {
            let i = gbuffer.index(x, y);
            if !gbuffer.is_covered(i) {
                continue;
            }
            let mut normal = from_depth[i];
            if let Some(image) = normals {
                let mut n = Vec3::new(image.planes[0][i], image.planes[1][i], image.planes[2][i]);
                if !signed {
                    n = n * 2.0 - Vec3::ONE;
                }
                if let Some(world_to_view) = world_to_view {
                    n = world_to_view * n;
                }
                if conventions.flip_normal_y {
                    n.y = -n.y;
                }
                if conventions.flip_normal_z {
                    n.z = -n.z;
                }
                // A normal that does not decode to a direction falls back to the depth's.
                if let Some(n) = n.try_normalize() {
                    normal = n;
                }
            }
            // Facing the camera, as every G-buffer of ssrao holds them. A normal facing away is
            // put on the eye's side of the surface the depth shows: negated where it is a back
            // face's, bent where a smooth normal faces away along a silhouette (negating that
            // one would turn it into the surface). The depth's normals are too rough to overrule
            // a normal that faces the eye.
            let ray = if camera.is_perspective() {
                gbuffer.position_at(&camera, x, y).normalize_or(Vec3::NEG_Z)
            } else {
                Vec3::NEG_Z
            };
            if normals.is_some() && normal.dot(ray) > 0.0 {
                normals_facing_away += 1;
            }
            gbuffer.normal[i] = if normal.dot(ray) < 0.0 {
                bend_to_eye(normal, ray)
            } else {
                face_eye(normal, from_depth[i], ray)
            };
        }
    }
    Ok(DepthFrame {
        gbuffer,
        camera,
        bounding_radius,
        encoding,
        covered,
        depth_range: (nearest, farthest),
        normals_facing_away,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ndc encodings invert the projection matrices renderers use (glam's, as wgpu and
    /// Vulkan take them, and OpenGL's through its depth range), with finite and infinite far
    /// planes, standard and reversed Z.
    #[test]
    fn hardware_depth_is_linearised_for_every_projection() {
        use glam::camera::rh::proj::{directx, opengl};
        use glam::{Mat4, Vec4};
        let (near, far) = (0.1f32, 500.0f32);
        let fov = 50f32.to_radians();
        let gl_window = |m: Mat4| {
            move |z: f32| {
                let clip = m * Vec4::new(0.0, 0.0, -z, 1.0);
                (clip.z / clip.w) * 0.5 + 0.5
            }
        };
        let zero_one = |m: Mat4| {
            move |z: f32| {
                let clip = m * Vec4::new(0.0, 0.0, -z, 1.0);
                clip.z / clip.w
            }
        };
        // The stored depth of view depth z.
        type Projector = Box<dyn Fn(f32) -> f32>;
        let cases: [(&str, DepthEncoding, f32, Projector); 5] = [
            (
                "perspective_rh",
                DepthEncoding::Ndc,
                far,
                Box::new(zero_one(directx::perspective(fov, 1.5, near, far))),
            ),
            (
                "perspective_rh_gl",
                DepthEncoding::Ndc,
                far,
                Box::new(gl_window(opengl::perspective(fov, 1.5, near, far))),
            ),
            (
                "perspective_infinite_rh",
                DepthEncoding::Ndc,
                f32::INFINITY,
                Box::new(zero_one(directx::perspective_infinite(fov, 1.5, near))),
            ),
            (
                "reversed, finite",
                DepthEncoding::ReversedNdc,
                far,
                Box::new(zero_one(directx::perspective(fov, 1.5, far, near))),
            ),
            (
                "directx::perspective_infinite_reverse",
                DepthEncoding::ReversedNdc,
                f32::INFINITY,
                Box::new(zero_one(directx::perspective_infinite_reverse(fov, 1.5, near))),
            ),
        ];
        for (name, encoding, far_plane, project) in cases {
            for z in [0.2f32, 1.0, 3.7, 42.0, 300.0] {
                let depth = linear_depth(encoding, near, far_plane, project(z));
                assert!(
                    depth.is_some_and(|d| (d - z).abs() <= 2e-3 * z),
                    "{name}: z {z} -> {depth:?}"
                );
            }
        }
        // Background: the far plane's value (1, or 0 reversed).
        assert_eq!(linear_depth(DepthEncoding::Ndc, near, far, 1.0), None);
        assert_eq!(linear_depth(DepthEncoding::ReversedNdc, near, f32::INFINITY, 0.0), None);
    }

    /// A plane facing the camera at depth 2, 8x6 pixels: covered everywhere, its normals +z,
    /// its box a flat rectangle whose half diagonal is the bounding radius.
    #[test]
    fn a_flat_depth_image_is_a_plane_facing_the_camera() {
        let values = [2.0f32; 48];
        let depth = StoredImage {
            width: 8,
            height: 6,
            planes: [&values[..]],
            integer_max: None,
        };
        let conventions = DepthConventions {
            projection: ProjectionInput {
                ortho_half_height: Some(3.0),
                ..Default::default()
            },
            ..Default::default()
        };
        let frame = depth_frame(&depth, None, &conventions, Spelling::Keywords).unwrap();
        assert_eq!((frame.covered, frame.depth_range), (48, (2.0, 2.0)));
        assert!(frame.gbuffer.normal.iter().all(|n| (*n - Vec3::Z).length() < 1e-5));
        // Pixel centres span 7/8 of the 8x6 view (half height 3, half width 4).
        let expected = 0.5 * Vec3::new(8.0 * 7.0 / 8.0, 6.0 * 5.0 / 6.0, 0.0).length();
        assert!(
            (frame.bounding_radius - expected).abs() < 1e-4,
            "{}",
            frame.bounding_radius
        );
    }

    /// World-space normals through a camera-to-world matrix in each convention: the identity
    /// matrix in OpenCV's axes (right, down, forward) and Mitsuba's (left, up, forward) turns a
    /// view normal into a known world one and back; read in the wrong convention most normals
    /// face away, and the frame says so.
    #[test]
    fn camera_conventions_bring_world_normals_to_the_view() {
        let values = [2.0f32; 48];
        let depth = StoredImage {
            width: 8,
            height: 6,
            planes: [&values[..]],
            integer_max: None,
        };
        let view_normal = Vec3::new(0.6, 0.0, 0.8);
        for (convention, world) in [
            (CameraConvention::OpenGl, view_normal),
            (CameraConvention::OpenCv, Vec3::new(0.6, 0.0, -0.8)),
            (CameraConvention::Mitsuba, Vec3::new(-0.6, 0.0, -0.8)),
        ] {
            let (x, y, z) = ([world.x; 48], [world.y; 48], [world.z; 48]);
            let normals = StoredImage {
                width: 8,
                height: 6,
                planes: [&x[..], &y[..], &z[..]],
                integer_max: None,
            };
            let conventions = |camera_convention| DepthConventions {
                projection: ProjectionInput {
                    ortho_half_height: Some(3.0),
                    ..Default::default()
                },
                camera_to_world: Some(Mat3::IDENTITY),
                camera_convention,
                ..Default::default()
            };
            let frame = depth_frame(&depth, Some(&normals), &conventions(convention), Spelling::Flags).unwrap();
            assert!(
                frame.gbuffer.normal.iter().all(|n| (*n - view_normal).length() < 1e-5),
                "{convention:?}: {}",
                frame.gbuffer.normal[0]
            );
            assert_eq!(frame.normals_facing_away, 0);
            assert_eq!(frame.facing_warning(Spelling::Flags), None);
            if convention != CameraConvention::OpenGl {
                let wrong = depth_frame(
                    &depth,
                    Some(&normals),
                    &conventions(CameraConvention::OpenGl),
                    Spelling::Flags,
                )
                .unwrap();
                assert_eq!(wrong.normals_facing_away, 48, "{convention:?}");
                let warning = wrong.facing_warning(Spelling::Flags).unwrap();
                assert!(
                    warning.contains("48 of 48") && warning.contains("--camera-convention"),
                    "{warning}"
                );
            }
        }
    }

    /// Errors name the setting as each front end spells it.
    #[test]
    fn errors_name_the_setting_as_the_caller_spells_it() {
        let values = [0.5f32; 4];
        let depth = StoredImage {
            width: 2,
            height: 2,
            planes: [&values[..]],
            integer_max: Some(255.0),
        };
        let conventions = DepthConventions::default();
        let flags = depth_frame(&depth, None, &conventions, Spelling::Flags).unwrap_err();
        assert!(
            flags.contains("needs --near and --far") && flags.contains("--depth-encoding"),
            "{flags}"
        );
        let keywords = depth_frame(&depth, None, &conventions, Spelling::Keywords).unwrap_err();
        assert!(
            keywords.contains("needs near and far") && keywords.contains("depth_kind"),
            "{keywords}"
        );
        let both = DepthConventions {
            projection: ProjectionInput {
                fov_deg: Some(40.0),
                focal_px: Some(500.0),
                ..Default::default()
            },
            ..Default::default()
        };
        let error = depth_frame(&depth, None, &both, Spelling::Keywords).unwrap_err();
        assert_eq!(error, "give one of fov, focal_px and ortho_half_height");
    }
}
