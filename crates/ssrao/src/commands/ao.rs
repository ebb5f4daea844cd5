//! `ssrao ao`: ambient occlusion from another renderer's depth (and normal) images, on the CPU.
//!
//! The images become a depth-only [`GBuffer`] (positions are reconstructed from depth and the
//! camera given on the command line), and the frame goes through the same kernel and blur as
//! `ssrao render --backend cpu`. Decisions, written down once:
//! - the view is the camera's own space (x right, y up, looking down -z), so only the projection
//!   is needed: `--fov` (vertical, degrees) or `--ortho-half-height`;
//! - depth is linear view depth (`-z`) in EXR files unless `--depth-encoding` says otherwise,
//!   and a normalised 0..1 ramp from `--near` to `--far` in PNG files, or stored units times
//!   `--depth-scale` (a depth camera's millimetre PNG); `--ray-distance` converts a
//!   distance along each pixel's ray (what some renderers store) to view depth;
//! - background: values that are not finite or not positive once decoded, beyond `--far` (linear
//!   depth without `--far`: 1e9 and beyond, the empty-pixel value renderers such as Blender
//!   write), and the far-plane value 1 of normalised and hardware depth;
//! - normals (optional; reconstructed from depth without them) are view-space unit vectors,
//!   stored signed in EXR and as `n * 0.5 + 0.5` in PNG unless `--normal-encoding` says
//!   otherwise, turned to face the camera (negated where the depth shows a back face, bent
//!   where a smooth normal faces away along a silhouette); `--flip-normal-y` / `--flip-normal-z` adapt other
//!   axis conventions; world-space normals (`--normal-space world`) are brought to view space
//!   with the camera's `--camera-to-world` matrix (its 3x3 part `M`, normals by `M^T`);
//! - the scene's bounding sphere (for the default radius, a fraction of it) is the sphere around
//!   the box of the reconstructed points.

use crate::args::{AoArgs, FrameArgs};
use crate::common::{check_frame_memory, ms, CliError};
use crate::output::{check_outputs, write_all, FileFormat, ImageData, OutputImage};
use clap::{Parser, ValueEnum};
use glam::Vec3;
use ssrao_core::{bend_to_eye, blur_ao, compute_ao_with_stats, denoise_depth, face_eye, Camera, GBuffer, Projection};
use ssrao_scene::buffers::read_channels;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Width of `--depth-denoise`'s range kernel, relative to the pixel's depth: a few times the
/// noise of depth cameras (0.1-0.5% of the depth at their working range), a fraction of the
/// jump at a silhouette.
const DENOISE_RELATIVE_SIGMA: f32 = 0.01;

/// Linear depths from here on are background unless `--far` says otherwise.
const BACKGROUND_DEPTH: f32 = 1e9;

/// Arguments of `ssrao ao`.
#[derive(Debug, Clone, Parser)]
pub struct BuffersArgs {
    /// Depth image: OpenEXR (the channel Z, depth, R, Y or V, else the first), NumPy .npy
    /// ((height, width) of any integer or float type), PFM, or PNG (8- or 16-bit grey; the first
    /// channel of colour images).
    #[arg(long)]
    pub depth: PathBuf,
    /// Normal image, same size: OpenEXR (channels X, Y, Z or R, G, B), NumPy .npy ((height,
    /// width, 3) or (3, height, width)), PFM, or PNG (RGB). Without it, normals are
    /// reconstructed from depth.
    #[arg(long)]
    pub normal: Option<PathBuf>,
    /// What the depth values are [default: linear for EXR, NumPy and PFM, normalized for PNG].
    #[arg(long, value_enum)]
    pub depth_encoding: Option<DepthEncoding>,
    /// Linear depth in world units per stored unit: the integers of an 8- or 16-bit PNG (depth
    /// cameras and RGB-D datasets store millimetres: 0.001; TUM RGB-D 1/5000 m: 0.0002) or the
    /// values of a float image; 0 is no data (background). Means --depth-encoding linear.
    #[arg(long)]
    pub depth_scale: Option<f32>,
    /// Smooth the depth before the AO with an edge-preserving (bilateral) filter of this radius
    /// in pixels, for the noisy depth of depth cameras and stereo, whose noise the march takes
    /// for occluders (a uniform darkening); depth jumps of a few percent (silhouettes) stay
    /// sharp. 0 (the default): the depth as given.
    #[arg(long)]
    pub depth_denoise: Option<u32>,
    /// The depth is the distance from the eye along each pixel's ray, not along the view axis.
    #[arg(long)]
    pub ray_distance: bool,
    /// Near plane (world units): needed by the normalized and ndc encodings.
    #[arg(long)]
    pub near: Option<f32>,
    /// Far plane (world units): needed by the normalized and ndc encodings (`inf` for an
    /// infinite far plane, as reversed-Z engines use); linear depth beyond it is background
    /// (without it, from 1e9 on).
    #[arg(long)]
    pub far: Option<f32>,
    /// Vertical field of view in degrees of the perspective camera that rendered the images.
    #[arg(long, default_value_t = 45.0, conflicts_with = "focal_px")]
    pub fov: f32,
    /// The camera's vertical focal length in pixels instead of --fov (a pinhole camera's fy, as
    /// OpenCV, COLMAP and NeRF data give it): fov = 2 atan(height / (2 fy)). The principal point is
    /// taken at the image centre.
    #[arg(long)]
    pub focal_px: Option<f32>,
    /// Orthographic camera instead: half the view height in world units.
    #[arg(long, conflicts_with_all = ["fov", "focal_px"])]
    pub ortho_half_height: Option<f32>,
    /// How the normal values are stored [default: signed for EXR, NumPy and PFM, unsigned for PNG].
    #[arg(long, value_enum)]
    pub normal_encoding: Option<NormalEncoding>,
    /// The space the normals are in: the camera's (view) or the scene's (world; as Blender's
    /// Normal pass and most engines' G-buffers store them), which needs --camera-to-world.
    #[arg(long, value_enum, default_value = "view")]
    pub normal_space: NormalSpace,
    /// The camera-to-world matrix of the camera that rendered the images, row by row: 16
    /// numbers (or 12, or the 9 of its rotation), separated by commas or spaces; brackets and
    /// Blender's `Matrix(...)` printout are accepted. Its columns are the camera's right, up
    /// and backward axes in the world (the camera looks down its -z). Used to bring world-space
    /// normals into view space.
    #[arg(long, allow_hyphen_values = true)]
    pub camera_to_world: Option<String>,
    /// Negate the normals' y (image-down conventions), after any change of space.
    #[arg(long)]
    pub flip_normal_y: bool,
    /// Negate the normals' z (left-handed view spaces, +z into the screen).
    #[arg(long)]
    pub flip_normal_z: bool,
    #[command(flatten)]
    pub ao: AoArgs,
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Output AO image: ambient accessibility, 1 = open. PNG; 32-bit float OpenEXR with --exr or
    /// an .exr name; a float32 NumPy array with an .npy name.
    #[arg(long, short, default_value = "ao.png")]
    pub output: PathBuf,
    /// Write 32-bit float OpenEXR instead of 8-bit PNG.
    #[arg(long)]
    pub exr: bool,
}

/// Depth encodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DepthEncoding {
    /// Linear view depth in world units.
    Linear,
    /// 0 at --near, 1 at --far, linear in between (1 = background).
    Normalized,
    /// A [0, 1] hardware depth buffer of a perspective projection from --near to --far (OpenGL
    /// or wgpu/D3D/Vulkan depth: 0 near, 1 far; 1 = background).
    Ndc,
    /// Reversed-Z hardware depth: 1 near, 0 far (0 = background).
    ReversedNdc,
}

/// Normal encodings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NormalEncoding {
    /// Components in [-1, 1].
    Signed,
    /// Components in [0, 1]: `n * 0.5 + 0.5`.
    Unsigned,
}

/// Normal spaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NormalSpace {
    /// The camera's space: x right, y up, z toward the viewer.
    View,
    /// The scene's space, brought to the camera's by --camera-to-world.
    World,
}

/// The rotation (with any scale) of a camera-to-world matrix written row by row: 16, 12 or 9
/// numbers; brackets, parentheses, separators (commas, spaces) and the words of Blender's
/// printouts (`Matrix(((..)))`, `<Matrix 4x4 (..) ..>`) are ignored.
fn parse_camera_to_world(text: &str) -> Result<glam::Mat3, String> {
    let cleaned: String = text
        .replace("Matrix", " ")
        .chars()
        .map(|c| if "()[]{}<>,;".contains(c) { ' ' } else { c })
        .collect();
    let is_size = |token: &str| {
        token
            .split_once('x')
            .is_some_and(|(rows, columns)| rows.parse::<u8>().is_ok() && columns.parse::<u8>().is_ok())
    };
    let numbers = cleaned
        .split_whitespace()
        .filter(|token| !is_size(token))
        .map(|token| token.parse::<f32>().ok().filter(|v| v.is_finite()).ok_or(token))
        .collect::<Result<Vec<f32>, &str>>()
        .map_err(|token| format!("--camera-to-world: '{token}' is not a finite number"))?;
    let row_length = match numbers.len() {
        16 | 12 => 4,
        9 => 3,
        n => {
            return Err(format!(
                "--camera-to-world needs 16, 12 or 9 numbers (row by row), got {n}"
            ))
        }
    };
    let at = |row: usize, column: usize| numbers[row * row_length + column];
    let rotation = glam::Mat3::from_cols(
        Vec3::new(at(0, 0), at(1, 0), at(2, 0)),
        Vec3::new(at(0, 1), at(1, 1), at(2, 1)),
        Vec3::new(at(0, 2), at(1, 2), at(2, 2)),
    );
    let determinant = rotation.determinant();
    if !(determinant.is_finite() && determinant.abs() > 1e-12) {
        return Err("--camera-to-world: the matrix's 3x3 part is singular".into());
    }
    Ok(rotation)
}

/// Runs `ssrao ao`.
pub fn run(args: &BuffersArgs) -> Result<(), CliError> {
    let t = Instant::now();
    let format = FileFormat::of(&args.output, args.exr).map_err(CliError::Parameter)?;
    let inputs: Vec<&Path> = std::iter::once(args.depth.as_path())
        .chain(args.normal.as_deref())
        .collect();
    check_outputs(&[&args.output], &inputs)?;
    if args.frame.guard_band.is_some_and(|g| g > 0) {
        return Err(CliError::Parameter(
            "--guard-band needs the scene beyond the frame, which depth images do not hold".into(),
        ));
    }
    let depth_image = read_channels(&args.depth, &[&["depth.Z", "depth", "Z", "R", "Y", "V"]])?;
    let (width, height) = (depth_image.width, depth_image.height);
    if width == 0 || height == 0 {
        return Err(CliError::Parameter(format!(
            "{}: the image is empty",
            args.depth.display()
        )));
    }
    check_frame_memory(width as u64 * height as u64)?;
    let projection = match (args.ortho_half_height, args.focal_px) {
        (Some(h), _) if h.is_finite() && h > 0.0 => Projection::Orthographic { half_height: h },
        (Some(h), _) => return Err(CliError::Parameter(format!("--ortho-half-height must be > 0, got {h}"))),
        (None, Some(f)) if f.is_finite() && f > 0.0 => Projection::Perspective {
            fov_y_deg: (2.0 * (height as f32 / (2.0 * f)).atan()).to_degrees(),
        },
        (None, Some(f)) => return Err(CliError::Parameter(format!("--focal-px must be > 0, got {f}"))),
        (None, None) if args.fov.is_finite() && args.fov > 0.0 && args.fov < 180.0 => {
            Projection::Perspective { fov_y_deg: args.fov }
        }
        (None, None) => {
            return Err(CliError::Parameter(format!(
                "--fov must be in (0, 180) degrees, got {}",
                args.fov
            )))
        }
    };
    // A depth scale turns stored units (a PNG's integers, a float image's values) into linear
    // depth; 0 stays 0, no data.
    let mut depth_image = depth_image;
    if let Some(scale) = args.depth_scale {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(CliError::Parameter(format!(
                "--depth-scale must be a finite number > 0, got {scale}"
            )));
        }
        if args.depth_encoding.is_some_and(|e| e != DepthEncoding::Linear) {
            return Err(CliError::Parameter(
                "--depth-scale gives linear depth: it does not go with another --depth-encoding".into(),
            ));
        }
        let per_value = scale
            * if depth_image.float {
                1.0
            } else {
                depth_image.integer_max
            };
        for value in &mut depth_image.planes[0] {
            *value *= per_value;
        }
        depth_image.float = true;
    }
    let encoding = args.depth_encoding.unwrap_or(if depth_image.float {
        DepthEncoding::Linear
    } else {
        DepthEncoding::Normalized
    });
    let (near, far) = match (encoding, args.near, args.far) {
        (DepthEncoding::Linear, _, far) => (0.0, far.unwrap_or(BACKGROUND_DEPTH)),
        // An infinite far plane (`--far inf`): the reversed-Z projection most engines use.
        (DepthEncoding::Ndc | DepthEncoding::ReversedNdc, Some(n), Some(f))
            if n.is_finite() && n > 0.0 && f == f32::INFINITY =>
        {
            (n, f)
        }
        (_, Some(n), Some(f)) if n.is_finite() && f.is_finite() && n > 0.0 && f > n => (n, f),
        (_, Some(n), Some(f)) => {
            return Err(CliError::Parameter(format!(
                "need 0 < --near < --far, got {n} and {f} (--far inf only with the ndc encodings)"
            )))
        }
        _ => {
            return Err(CliError::Parameter(format!(
                "the {encoding:?} depth encoding needs --near and --far (PNG depth is read as \
                normalized unless --depth-encoding says otherwise)"
            )))
        }
    };
    let decode = |v: f32| linear_depth(encoding, near, far, v).unwrap_or(f32::INFINITY);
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
    for (i, &value) in depth_image.planes[0].iter().enumerate() {
        let mut depth = decode(value);
        if args.ray_distance && depth.is_finite() && camera.is_perspective() {
            // The pixel's ray at unit view depth has length |(ndc * half extents, 1)|.
            let (x, y) = ((i % width as usize) as u32, (i / width as usize) as u32);
            depth /= camera.unproject(x, y, 1.0).length();
        }
        gbuffer.depth[i] = if depth.is_finite() { depth } else { f32::INFINITY };
    }
    if let Some(radius_px) = args.depth_denoise.filter(|&r| r > 0) {
        if radius_px > 32 {
            return Err(CliError::Parameter(format!(
                "--depth-denoise is a radius in pixels, at most 32: got {radius_px}"
            )));
        }
        gbuffer.depth = denoise_depth(&gbuffer.depth, width, radius_px, DENOISE_RELATIVE_SIGMA);
    }
    let covered = gbuffer.covered_count();
    if covered == 0 {
        return Err(CliError::Parameter(format!(
            "{}: no pixel has a depth in range ({encoding:?} encoding): nothing to shade",
            args.depth.display()
        )));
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
        return Err(CliError::Parameter(format!(
            "{}: the points of this depth image span more than a 32-bit float holds: check the \
             camera (--fov or --ortho-half-height) and the depth's scale",
            args.depth.display()
        )));
    }
    // World to view for normals: positions go view -> world by M, so normals go back by M^T
    // (the inverse transpose of M^-1), scale or not.
    let world_to_view = match (args.normal_space, &args.camera_to_world) {
        (NormalSpace::World, Some(matrix)) => {
            Some(parse_camera_to_world(matrix).map_err(CliError::Parameter)?.transpose())
        }
        (NormalSpace::World, None) => {
            return Err(CliError::Parameter(
                "--normal-space world needs --camera-to-world (the camera that rendered the images)".into(),
            ))
        }
        (NormalSpace::View, Some(_)) => {
            return Err(CliError::Parameter(
                "--camera-to-world is for world-space normals: add --normal-space world".into(),
            ))
        }
        (NormalSpace::View, None) => None,
    };
    if world_to_view.is_some() && args.normal.is_none() {
        return Err(CliError::Parameter(
            "--normal-space world describes a --normal image, and none is given".into(),
        ));
    }
    let from_depth = gbuffer.normals_from_depth(&camera);
    let normal_image = match &args.normal {
        Some(path) => {
            let image = read_channels(
                path,
                &[
                    &["normal.X", "X", "R"],
                    &["normal.Y", "Y", "G"],
                    &["normal.Z", "Z", "B"],
                ],
            )?;
            if (image.width, image.height) != (width, height) {
                return Err(CliError::Parameter(format!(
                    "{}: {}x{} pixels, the depth image has {width}x{height}",
                    path.display(),
                    image.width,
                    image.height
                )));
            }
            Some(image)
        }
        None => None,
    };
    let signed = args
        .normal_encoding
        .map_or(normal_image.as_ref().is_some_and(|n| n.float), |e| {
            e == NormalEncoding::Signed
        });
    for y in 0..height {
        for x in 0..width {
            let i = gbuffer.index(x, y);
            if !gbuffer.is_covered(i) {
                continue;
            }
            let mut normal = from_depth[i];
            if let Some(image) = &normal_image {
                let mut n = Vec3::new(image.planes[0][i], image.planes[1][i], image.planes[2][i]);
                if !signed {
                    n = n * 2.0 - Vec3::ONE;
                }
                if let Some(world_to_view) = world_to_view {
                    n = world_to_view * n;
                }
                if args.flip_normal_y {
                    n.y = -n.y;
                }
                if args.flip_normal_z {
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
            gbuffer.normal[i] = if normal.dot(ray) < 0.0 {
                bend_to_eye(normal, ray)
            } else {
                face_eye(normal, from_depth[i], ray)
            };
        }
    }
    let t_load = t.elapsed();

    // Without a normal image the G-buffer already holds the normals from depth, so the
    // kernel takes them as they are (`NormalSource::Depth` would compute them again).
    let params = args.ao.ao_params();
    let blur = args
        .frame
        .blur(params.estimator)
        .map_err(CliError::Parameter)?
        .scaled(params.clamp_scale_for(height));
    println!(
        "ssrao ao: {} ({width}x{height}, {covered} covered pixels, {encoding:?} depth {:.4}..{:.4}, normals {}), {:?}",
        args.depth.display(),
        nearest,
        farthest,
        match &args.normal {
            Some(path) => path.display().to_string(),
            None => "from depth".into(),
        },
        projection
    );
    println!("  bounding radius {bounding_radius:.4}; {params:?}");
    let t = Instant::now();
    let (ao, stats) = compute_ao_with_stats(&gbuffer, &camera, bounding_radius, &params)?;
    let t_ao = t.elapsed();
    let t = Instant::now();
    let ao = blur_ao(&ao, &gbuffer, &blur);
    let t_blur = t.elapsed();
    write_all(
        &[OutputImage {
            path: args.output.clone(),
            width,
            height,
            data: ImageData::Grey(ao.data),
        }],
        format,
    )?;
    println!(
        "  timings: load {:.1} ms, ao {:.1} ms ({} taps), blur {:.1} ms",
        ms(t_load),
        ms(t_ao),
        stats.taps,
        ms(t_blur)
    );
    println!("  wrote {}", args.output.display());
    Ok(())
}

/// The linear view depth of a stored depth value `v` in `encoding` (clip planes `near`,
/// `far`; `far` may be infinite for the ndc encodings), `None` for background.
fn linear_depth(encoding: DepthEncoding, near: f32, far: f32, v: f32) -> Option<f32> {
    let (near, far, v) = (near as f64, far as f64, v as f64);
    let (inside, depth) = match encoding {
        // Without --far, 1e9 and beyond is the "nothing here" marker renderers write for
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

    /// The forms a camera matrix is copied in: Blender's `repr` and `print`, a JSON array of
    /// rows, a plain list; translation and the last row are not used.
    #[test]
    fn camera_matrices_are_read_as_blender_and_json_write_them() {
        let expected = glam::Mat3::from_cols(Vec3::new(0.0, 1.0, 0.0), Vec3::new(-1.0, 0.0, 0.0), Vec3::Z);
        for text in [
            "Matrix(((0.0, -1.0, 0.0, 4.0), (1.0, 0.0, 0.0, -2.5), (0.0, 0.0, 1.0, 7.0), (0.0, 0.0, 0.0, 1.0)))",
            "<Matrix 4x4 (0.0000, -1.0000, 0.0000,  4.0000)\n (1.0000,  0.0000, 0.0000, -2.5000)\n \
             (0.0000,  0.0000, 1.0000,  7.0000)\n (0.0000,  0.0000, 0.0000,  1.0000)>",
            "[[0,-1,0,4],[1,0,0,-2.5],[0,0,1,7]]",
            "0 -1 0 1 0 0 0 0 1",
        ] {
            assert_eq!(parse_camera_to_world(text), Ok(expected), "{text}");
        }
        assert!(parse_camera_to_world("1 0 0 0 1 0 0 0").unwrap_err().contains("got 8"));
    }
}
