//! `ssrao ao`: ambient occlusion from another renderer's depth (and normal) images, on the CPU.
//!
//! The images become a depth-only G-buffer by [`ssrao_core::depth_input`] (which writes down
//! the conventions: view space, depth encodings, background, normals), and the frame goes through
//! the same kernel and blur as `ssrao render --backend cpu`.

use crate::args::{AoArgs, FrameArgs};
use crate::common::{check_frame_memory, ms, CliError};
use crate::output::{check_outputs, report, write_all, FileFormat, ImageData, OutputImage};
use clap::{Parser, ValueEnum};
use glam::Vec3;
use ssrao_core::depth_input::{
    self, depth_frame, DepthConventions, DepthFrame, ProjectionInput, Spelling, StoredImage,
};
use ssrao_core::{blur_ao, compute_ao_with_stats};
use ssrao_scene::buffers::{read_channels, Channels};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `ssrao ao`.
#[derive(Debug, Clone, Parser)]
#[command(next_help_heading = "Buffers, camera and output")]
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
    /// Vertical field of view in degrees of the perspective camera that rendered the images
    /// [default: 45].
    #[arg(long, conflicts_with = "focal_px")]
    pub fov: Option<f32>,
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
    /// Which camera axes the columns of --camera-to-world are: opengl or blender (right, up,
    /// backward), opencv (right, down, forward) or mitsuba (left, up, forward).
    #[arg(long, value_enum, default_value = "opengl")]
    pub camera_convention: CameraConventionArg,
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

impl From<DepthEncoding> for depth_input::DepthEncoding {
    fn from(encoding: DepthEncoding) -> Self {
        match encoding {
            DepthEncoding::Linear => Self::Linear,
            DepthEncoding::Normalized => Self::Normalized,
            DepthEncoding::Ndc => Self::Ndc,
            DepthEncoding::ReversedNdc => Self::ReversedNdc,
        }
    }
}

impl From<NormalEncoding> for depth_input::NormalEncoding {
    fn from(encoding: NormalEncoding) -> Self {
        match encoding {
            NormalEncoding::Signed => Self::Signed,
            NormalEncoding::Unsigned => Self::Unsigned,
        }
    }
}

/// The axes of a camera-to-world matrix's columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CameraConventionArg {
    /// Right, up, backward: the camera looks down its -z (OpenGL, three.js, ssrao).
    Opengl,
    /// As opengl (Blender's camera matrix_world).
    Blender,
    /// Right, down, forward: the camera looks down its +z (OpenCV, COLMAP, depth cameras).
    Opencv,
    /// Left, up, forward: the camera looks down its +z (Mitsuba 3's to_world).
    Mitsuba,
}

impl From<CameraConventionArg> for ssrao_core::depth_input::CameraConvention {
    fn from(arg: CameraConventionArg) -> Self {
        use ssrao_core::depth_input::CameraConvention;
        match arg {
            CameraConventionArg::Opengl | CameraConventionArg::Blender => CameraConvention::OpenGl,
            CameraConventionArg::Opencv => CameraConvention::OpenCv,
            CameraConventionArg::Mitsuba => CameraConvention::Mitsuba,
        }
    }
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
    let camera_to_world = match (args.normal_space, &args.camera_to_world) {
        (NormalSpace::World, Some(matrix)) => Some(parse_camera_to_world(matrix).map_err(CliError::Parameter)?),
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
    if camera_to_world.is_some() && args.normal.is_none() {
        return Err(CliError::Parameter(
            "--normal-space world describes a --normal image, and none is given".into(),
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
    let conventions = DepthConventions {
        projection: ProjectionInput {
            fov_deg: args.fov,
            focal_px: args.focal_px,
            ortho_half_height: args.ortho_half_height,
        },
        encoding: args.depth_encoding.map(Into::into),
        depth_scale: args.depth_scale,
        ray_distance: args.ray_distance,
        near: args.near,
        far: args.far,
        denoise_radius_px: args.depth_denoise.unwrap_or(0),
        normal_encoding: args.normal_encoding.map(Into::into),
        camera_to_world,
        camera_convention: args.camera_convention.into(),
        flip_normal_y: args.flip_normal_y,
        flip_normal_z: args.flip_normal_z,
    };
    let stored = |image: &Channels| (!image.float).then_some(image.integer_max);
    let depth = StoredImage {
        width,
        height,
        planes: [&depth_image.planes[0][..]],
        integer_max: stored(&depth_image),
    };
    let normals = normal_image.as_ref().map(|image| StoredImage {
        width,
        height,
        planes: [&image.planes[0][..], &image.planes[1][..], &image.planes[2][..]],
        integer_max: stored(image),
    });
    let frame = depth_frame(&depth, normals.as_ref(), &conventions, Spelling::Flags)
        .map_err(|e| CliError::Parameter(format!("{}: {e}", args.depth.display())))?;
    if let Some(warning) = frame.facing_warning(Spelling::Flags) {
        eprintln!(
            "warning: {}: {warning}",
            args.normal.as_deref().unwrap_or(&args.depth).display()
        );
    }
    let DepthFrame {
        gbuffer,
        camera,
        bounding_radius,
        encoding,
        covered,
        depth_range: (nearest, farthest),
        ..
    } = frame;
    let projection = camera.projection;
    let t_load = t.elapsed();

    // Without a normal image the G-buffer already holds the normals from depth, so the
    // kernel takes them as they are (`NormalSource::Depth` would compute them again).
    let params = crate::common::honour_world_radius(&args.ao, args.ao.ao_params());
    let blur = args
        .frame
        .blur(params.estimator)
        .map_err(CliError::Parameter)?
        .scaled(params.clamp_scale_for(height));
    report!(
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
    report!(
        "  bounding radius {bounding_radius:.4}; {}",
        crate::common::describe_params(args.ao.preset, &params)
    );
    if let Some(line) = crate::common::world_radius_notice(&args.ao, &gbuffer, &camera, &params) {
        report!("{line}");
    }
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
    report!(
        "  timings: load {:.1} ms, ao {:.1} ms ({} taps), blur {:.1} ms",
        ms(t_load),
        ms(t_ao),
        stats.taps,
        ms(t_blur)
    );
    crate::output::wrote(&args.output);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
