//! Command-line definitions. Flags that refine a preset are optional: the help text states the
//! `default` preset's value, and a test checks those statements against `Preset::Default`.

use clap::{Parser, Subcommand, ValueEnum};
use glam::{DVec3, Vec3};
use ssrao_core::params::{Domain, Knob, KnobValue, KNOBS};
use ssrao_core::{AoParams, Preset, ShadingMode};
use std::path::PathBuf;

/// Screen-space ray-cast ambient occlusion (Varetto 2009).
#[derive(Debug, Parser)]
#[command(name = "ssrao", version, about, long_about = None)]
pub struct Cli {
    /// What to do; without one, `ssrao` renders the default scene to ssrao.png.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene or file with ambient occlusion to an image (GPU, or CPU without one).
    Render(RenderArgs),
    /// Ray-traced reference AO (Monte Carlo, hard cutoff at the world radius).
    Reference(ReferenceArgs),
    /// Screen-space AO against the reference: MAE, RMSE, bias, SSIM, heat map.
    Eval(EvalArgs),
    /// Time the passes over scenes x presets x sizes x backends: table and JSON.
    Bench(BenchArgs),
    /// The interactive viewer: a window with every parameter in a panel (needs a GPU).
    View(ViewerArgs),
    /// AO from another renderer's depth (and normal) images, on the CPU.
    Ao(crate::buffers::BuffersArgs),
}

/// Arguments of `ssrao view`.
#[derive(Debug, Clone, Parser)]
pub struct ViewerArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub ao: AoArgs,
    /// Window width in pixels.
    #[arg(long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(64..=16384))]
    pub width: u32,
    /// Window height in pixels.
    #[arg(long, default_value_t = 800, value_parser = clap::value_parser!(u32).range(64..=16384))]
    pub height: u32,
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Shading: ao, flat, lambert, sh, sh:PROBE.
    #[arg(long, default_value = "lambert")]
    pub shading: ShadingMode,
    /// Start from a parameter set and camera saved by the viewer (TOML).
    #[arg(long)]
    pub state: Option<PathBuf>,
    /// Buffer shown at start: final (shading x AO), ao, depth, normal.
    #[arg(long, value_enum, default_value = "final")]
    pub show: ShowArg,
    /// The panel at start: auto (shown in a window at least 900 pixels wide), shown, hidden.
    /// H or its button shows and hides it; shown, it docks at the left and the 3D view is the
    /// rest of the window.
    #[arg(long, value_enum, default_value = "auto")]
    pub panel: PanelArg,
    /// The 3D view rendered at this fraction of its size and scaled up to it (0.25-1), for speed;
    /// screenshots are always rendered at full size. Default: 1, or 0.5 on a software adapter
    /// (llvmpipe), where a full-size frame takes about a second.
    #[arg(long, value_parser = parse_render_scale)]
    pub render_scale: Option<f32>,
    /// Test hook: render this many frames of the loaded scene, then exit.
    #[arg(long)]
    pub frames: Option<u32>,
    /// With --frames: write the rendered image (the 3D view's size, no panel) here before exiting.
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// --screenshot at this many times the 3D view's size, with its look (as the panel's
    /// screenshot scale).
    #[arg(long, default_value_t = 1, requires = "screenshot", value_parser = clap::value_parser!(u32).range(1..=8))]
    pub screenshot_scale: u32,
    /// With --frames: write the whole window (panel included) here before exiting.
    #[arg(long, requires = "frames")]
    pub window_screenshot: Option<PathBuf>,
}

/// Which image `render` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Pass {
    /// Ambient accessibility (1 = open, white).
    Ao,
    /// Shaded colour x AO.
    Shaded,
    /// Linear depth: near = white (PNG), or the view depth itself, 0 for background (EXR).
    Depth,
    /// View-space normals: as RGB `n * 0.5 + 0.5` (PNG), or signed (EXR).
    Normal,
    /// All four, as FILE-ao.png, FILE-shaded.png, FILE-depth.png, FILE-normal.png.
    All,
}

/// A point x,y,z, kept in f64: files far from the origin are recentred on load, and a point in
/// their coordinates is brought to the scene's by subtracting [`Scene::offset`] in f64.
///
/// [`Scene::offset`]: ssrao_scene::Scene::offset
fn parse_point(s: &str) -> Result<DVec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated numbers like 1,2.5,-3, got '{s}'"
        ));
    }
    let mut v = [0.0f64; 3];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = part
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("'{part}' is not a finite number"))?;
    }
    Ok(DVec3::from_array(v))
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    parse_point(s).map(|p| p.as_vec3())
}

/// What to render: a file or a built-in scene, and how to read it.
#[derive(Debug, Clone, clap::Args)]
pub struct SceneArgs {
    /// Input file: .pdb .cif .pqr .xyz .gro .sdf .mol .mol2 (molecules), .obj .ply .stl .off .gltf .glb .vtp .vtu (meshes),
    /// .dcm or a DICOM directory, .nii .hdr .nrrd .nhdr .mha .mhd .tif .vti .inr .raw (volumes), .vtk (either); a .ply or .obj without faces, an .xyz of bare x y z lines, a .pts or .csv point list or a LAMMPS dump (.lammpstrj .dump) is a point cloud (spheres); optionally gzipped. Without a file, --scene is rendered.
    pub file: Option<PathBuf>,
    /// Built-in scene (when no file is given): default, sphere-on-plane, room, slabs, lattice.
    #[arg(long, default_value = "default")]
    pub scene: String,
    /// Molecules: leave out water.
    #[arg(long)]
    pub no_water: bool,
    /// Molecules: leave out hydrogens.
    #[arg(long)]
    pub no_hydrogens: bool,
    /// Molecules: colour by chain instead of by element.
    #[arg(long)]
    pub color_by_chain: bool,
    /// Molecules: ball-and-stick (bonds found by distance) instead of space-filling.
    #[arg(long)]
    pub ball_and_stick: bool,
    /// Meshes without normals: crease angle in degrees for smooth normals (0 = flat).
    #[arg(long, default_value_t = 60.0)]
    pub crease_angle: f32,
    /// Meshes: recompute normals even when the file has them.
    #[arg(long)]
    pub recompute_normals: bool,
    /// Point clouds (PLY without faces, .xyz lists of bare x y z): radius of the sphere drawn
    /// per point, in the file's units (default: the file's radius property, else half the
    /// median distance between nearest neighbours).
    #[arg(long)]
    pub point_radius: Option<f32>,
    /// Add a ground slab under the scene (perpendicular to its up axis, touching its lowest point).
    #[arg(long)]
    pub ground: bool,
    /// Volumes: isovalue of the surface shown (default: Otsu threshold of the histogram).
    #[arg(long, allow_hyphen_values = true)]
    pub iso: Option<f32>,
}

/// The camera and image size.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewArgs {
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: u32,
    /// Camera position x,y,z in the file's coordinates (default: frame the scene's bounding
    /// sphere from its preferred side).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub eye: Option<DVec3>,
    /// Point looked at x,y,z in the file's coordinates (default: bounding-sphere centre).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub target: Option<DVec3>,
    /// Up vector x,y,z.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, default_value = "0,1,0")]
    pub up: Vec3,
    /// Vertical field of view in degrees (perspective).
    #[arg(long, default_value_t = 45.0)]
    pub fov: f32,
    /// Orthographic projection instead of perspective.
    #[arg(long)]
    pub ortho: bool,
}

/// Every parameter of the AO estimator: a preset, refined by a flag per knob of the core's knob
/// table ([`ssrao_core::params::KNOBS`]), from which the flags, their help (with the `default`
/// preset's value) and their parsing are derived.
#[derive(Debug, Clone)]
pub struct AoArgs {
    /// Parameter preset: fast, seed, horizon, default, high, author. The knob flags refine it.
    pub preset: Preset,
    /// The knobs given on the command line, in the table's order.
    pub given: Vec<(&'static Knob, KnobValue)>,
    /// Use the depth-only G-buffer (positions reconstructed from depth).
    pub depth_only: bool,
}

/// The clap id of a knob's flag (its name with underscores, as clap's derive names ids).
fn knob_id(knob: &Knob) -> String {
    knob.name.replace('-', "_")
}

/// The flag of a knob: `--name VALUE`, parsed and checked by the knob, its help the knob's
/// summary with the `default` preset's value, its long help the knob's documentation.
fn knob_arg(knob: &'static Knob) -> clap::Arg {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    let default = knob
        .get(&Preset::Default.params())
        .map(|value| format!(" [default preset: {}]", knob.format(value)))
        .unwrap_or_default();
    let arg = clap::Arg::new(knob_id(knob))
        .long(knob.name)
        .action(clap::ArgAction::Set)
        .help(format!("{}{default}", knob.summary))
        .long_help(format!("{}{default}\n\n{}", knob.summary, knob.doc));
    match knob.domain {
        Domain::Choice(options) => {
            let values = options
                .iter()
                .map(|option| PossibleValue::new(option.name).help(option.doc));
            arg.value_name(knob.name.to_uppercase().replace('-', "_")).value_parser(
                PossibleValuesParser::new(values)
                    .map(move |name: String| knob.parse(&name).expect("one of the possible values")),
            )
        }
        _ => arg
            .allow_hyphen_values(true)
            .value_name(match knob.domain {
                Domain::Count { .. } => "N",
                Domain::Flag => "BOOL",
                _ => "X",
            })
            .value_parser(move |text: &str| knob.parse(text)),
    }
}

impl clap::Args for AoArgs {
    fn augment_args(command: clap::Command) -> clap::Command {
        command
            .arg(
                clap::Arg::new("preset")
                    .long("preset")
                    .default_value("default")
                    .value_parser(|text: &str| text.parse::<Preset>())
                    .help("Parameter preset: fast, seed, horizon, default, high, author. The flags below refine it."),
            )
            .args(KNOBS.iter().map(knob_arg))
            .arg(
                clap::Arg::new("depth_only")
                    .long("depth-only")
                    .action(clap::ArgAction::SetTrue)
                    .help("Use the depth-only G-buffer (positions reconstructed from depth)."),
            )
    }

    fn augment_args_for_update(command: clap::Command) -> clap::Command {
        AoArgs::augment_args(command)
    }
}

impl clap::FromArgMatches for AoArgs {
    fn from_arg_matches(matches: &clap::ArgMatches) -> Result<AoArgs, clap::Error> {
        let given = KNOBS
            .iter()
            .filter_map(|knob| Some((knob, *matches.get_one::<KnobValue>(&knob_id(knob))?)))
            .collect();
        Ok(AoArgs {
            preset: *matches.get_one::<Preset>("preset").expect("--preset has a default"),
            given,
            depth_only: matches.get_flag("depth_only"),
        })
    }

    fn update_from_arg_matches(&mut self, matches: &clap::ArgMatches) -> Result<(), clap::Error> {
        *self = AoArgs::from_arg_matches(matches)?;
        Ok(())
    }
}

/// What happens around the AO kernel in every command that renders frames: the blur and the
/// guard band.
#[derive(Debug, Clone, Parser)]
pub struct FrameArgs {
    /// Edge-aware blur radius in pixels of a --clamp-reference-height frame (scaled like the
    /// clamp in taller frames), 0 = off [default: 1 for the visibility estimators (bitmask,
    /// horizon), 2 for the note's estimator].
    #[arg(long)]
    pub blur_radius: Option<u32>,
    /// Blur depth tolerance as a fraction of the centre depth [default: 0.01 for the visibility
    /// estimators, 0.02 for the note's estimator].
    #[arg(long)]
    pub blur_depth_sigma: Option<f32>,
    /// Guard band in pixels: the G-buffer and AO are rendered this much larger on every side
    /// (same pixel rays) and cropped back, so occluders just outside the frame darken its edges
    /// as they should. Default: the pixel-radius clamp (--max-radius-px), at most a quarter of
    /// the smaller image side; 0 = off.
    #[arg(long)]
    pub guard_band: Option<u32>,
}

impl FrameArgs {
    /// The blur for `estimator`: its own ([`ssrao_core::BlurParams::for_estimator`]) with the
    /// flags given.
    pub fn blur(&self, estimator: ssrao_core::Estimator) -> Result<ssrao_core::BlurParams, String> {
        let base = ssrao_core::BlurParams::for_estimator(estimator);
        let depth_sigma = self.blur_depth_sigma.unwrap_or(base.depth_sigma);
        if !(depth_sigma.is_finite() && depth_sigma > 0.0) {
            return Err(format!(
                "blur-depth-sigma must be a finite number > 0, got {depth_sigma}"
            ));
        }
        Ok(ssrao_core::BlurParams {
            radius: self.blur_radius.unwrap_or(base.radius),
            depth_sigma,
            ..base
        })
    }
}

/// Arguments of `ssrao render`.
#[derive(Debug, Clone, Parser)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub ao: AoArgs,
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Shading: ao, flat, lambert, sh, sh:PROBE (grace-cathedral, st-peters, galileos-tomb,
    /// vine-street-kitchen, campus-sunset, funston-beach-sunset).
    #[arg(long, default_value = "lambert")]
    pub shading: ShadingMode,
    /// Output image: PNG; 32-bit float OpenEXR with --exr or an .exr name; float32 NumPy arrays
    /// with an .npy name (float files hold the buffers: linear colour, linear view depth, signed
    /// view-space normals).
    #[arg(long, short, default_value = "ssrao.png")]
    pub output: PathBuf,
    /// Which pass to write.
    #[arg(long, value_enum, default_value = "shaded")]
    pub pass: Pass,
    /// Write 32-bit float OpenEXR instead of 8-bit PNG.
    #[arg(long)]
    pub exr: bool,
    /// Where the passes run: gpu (wgpu: rasterised / impostor G-buffer, compute-shader AO), cpu
    /// (ray-cast G-buffer, the reference kernel), auto (a hardware GPU when one exists).
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: Backend,
    /// Antialiasing for figures: render N x N samples per pixel and average them (AO and
    /// shading; depth and normal passes take the centre sample). Radii, clamp and steps scale
    /// with the frame, so the AO looks as at N = 1. The frame's sides must stay <= 16384.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub supersample: u32,
    /// Background of the shaded image: white, black, an sRGB colour as #rrggbb, or transparent
    /// (a PNG or EXR with alpha: 0 off the scene, partial at supersampled edges).
    #[arg(long, default_value = "white", value_parser = parse_background)]
    pub background: Background,
    /// Print per-pass GPU times (median of 5 frames, from timestamp queries).
    #[arg(long)]
    pub timings: bool,
    /// The author's per-vertex variant: AO evaluated at mesh vertices and interpolated (GPU
    /// backend; impostors and volumes keep per-pixel AO).
    #[arg(long)]
    pub per_vertex: bool,
}

/// Buffers the viewer can show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShowArg {
    /// Shading x AO.
    Final,
    /// AO alone.
    Ao,
    /// Linear depth.
    Depth,
    /// Normals.
    Normal,
}

/// The background of `render`'s shaded image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Background {
    /// This colour, linear RGB.
    Color([f32; 3]),
    /// None: the image gets an alpha channel.
    Transparent,
}

impl Background {
    /// The colour the composite is given: black for a transparent background, whose colour then
    /// counts for nothing (the alpha divides it out).
    pub fn color(self) -> [f32; 3] {
        match self {
            Background::Color(color) => color,
            Background::Transparent => [0.0; 3],
        }
    }
}

/// `--background`: white, black, transparent or #rrggbb (sRGB).
fn parse_background(text: &str) -> Result<Background, String> {
    match text.to_ascii_lowercase().as_str() {
        "white" => return Ok(Background::Color([1.0; 3])),
        "black" => return Ok(Background::Color([0.0; 3])),
        "transparent" | "none" => return Ok(Background::Transparent),
        _ => {}
    }
    let hex = text.strip_prefix('#').filter(|hex| hex.len() == 6 && hex.is_ascii());
    let channel = |i: usize| hex.and_then(|hex| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok());
    match (channel(0), channel(1), channel(2)) {
        (Some(r), Some(g), Some(b)) => Ok(Background::Color(
            [r, g, b].map(|c| ssrao_core::shading::srgb_to_linear(c as f32 / 255.0)),
        )),
        _ => Err(format!("'{text}' is not white, black, transparent or #rrggbb")),
    }
}

/// `--render-scale`: a fraction in 0.25..=1.
fn parse_render_scale(text: &str) -> Result<f32, String> {
    let scale: f32 = text.parse().map_err(|_| format!("'{text}' is not a number"))?;
    if (0.25..=1.0).contains(&scale) {
        Ok(scale)
    } else {
        Err(format!("{scale} is outside 0.25..=1"))
    }
}

/// Whether the viewer's panel is shown at start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PanelArg {
    /// Shown in a window at least 900 pixels wide (three panel widths), else hidden.
    Auto,
    /// Shown.
    Shown,
    /// Hidden.
    Hidden,
}

/// Where a command's passes run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// A hardware GPU when one exists, else the CPU (with a one-line notice); a software
    /// adapter (llvmpipe) only for what needs a GPU (--per-vertex).
    Auto,
    /// wgpu; fails if there is no adapter.
    Gpu,
    /// The CPU reference.
    Cpu,
}

impl RenderArgs {
    /// The arguments of a bare `ssrao`.
    pub fn defaults() -> RenderArgs {
        RenderArgs::parse_from(["render"])
    }
}

/// Arguments of `ssrao reference`.
#[derive(Debug, Clone, Parser)]
pub struct ReferenceArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    /// World radius R of the reference AO (default: 0.1 x the bounding-sphere radius, the world
    /// radius of the default preset).
    #[arg(long, allow_hyphen_values = true)]
    pub radius_world: Option<f32>,
    /// Rays per pixel (rounded up to a square for stratification).
    #[arg(long, default_value_t = 256)]
    pub samples: u32,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output image: PNG; 32-bit float OpenEXR with --exr or an .exr name; float32 NumPy arrays
    /// with an .npy name (float files hold the buffers: linear colour, linear view depth, signed
    /// view-space normals).
    #[arg(long, short, default_value = "reference.png")]
    pub output: PathBuf,
    /// Write 32-bit float OpenEXR instead of 8-bit PNG.
    #[arg(long)]
    pub exr: bool,
}

/// Arguments of `ssrao eval`.
#[derive(Debug, Clone, Parser)]
pub struct EvalArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub ao: AoArgs,
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Reference rays per pixel.
    #[arg(long, default_value_t = 256)]
    pub samples: u32,
    /// Random seed of the reference.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Prefix of the images written: PREFIX-heatmap.png and PREFIX-side.png.
    #[arg(long, short, default_value = "ssrao-eval")]
    pub output: PathBuf,
    /// Also write the metrics as JSON to this file ("-" for standard output, the report then going
    /// to standard error).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Quality sweep instead of one estimate: estimator {seed, horizon, bitmask} x directions {4, 8, 16} x
    /// steps {8, 16, 32} against one reference, with the Pareto front of error against cost.
    #[arg(long)]
    pub sweep: bool,
    /// Where the screen-space AO and blur run (on the same ray-cast G-buffer either way; the
    /// reference is always the CPU ray tracer). The sweep's cost axis is then GPU time.
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// With --sweep: plot MAE against milliseconds to this SVG file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Arguments of `ssrao bench`.
#[derive(Debug, Clone, Parser)]
pub struct BenchArgs {
    /// Loader options for file scenes (the positional file and --scene are ignored: see --scenes).
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Scenes: built-in names or files.
    #[arg(long, value_delimiter = ',', default_values_t = ["default".to_string(), "sphere-on-plane".to_string(), "room".to_string()])]
    pub scenes: Vec<String>,
    /// Presets.
    #[arg(long, value_delimiter = ',', default_values_t = ["fast".to_string(), "seed".to_string(), "default".to_string(), "high".to_string()])]
    pub presets: Vec<String>,
    /// Image sizes, WIDTHxHEIGHT.
    #[arg(long, value_delimiter = ',', default_values_t = ["1280x720".to_string(), "1920x1080".to_string()])]
    pub sizes: Vec<String>,
    /// Runs per configuration (median and spread reported).
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Backends: cpu (the reference kernel, AO pass only) and gpu (every pass, GPU timestamps).
    /// Without an adapter the gpu rows are skipped with a notice.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [Backend::Cpu, Backend::Gpu])]
    pub backends: Vec<Backend>,
    /// A matrix that runs in seconds (CI): default and room, fast and default, 160x90, one run.
    #[arg(long)]
    pub tiny: bool,
    /// Write the records as JSON to this file ("-" for standard output, the report then going to
    /// standard error).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

impl AoArgs {
    /// The preset refined by the knobs given, in the table's order (a radius mode, then a
    /// fraction, then a world radius, which overrides both).
    pub fn ao_params(&self) -> AoParams {
        let mut params = self.preset.params();
        for (knob, value) in &self.given {
            // The value was checked when the flag was parsed.
            let _ = knob.set(&mut params, *value);
        }
        params
    }

    /// The value given for the knob `name`, if any.
    pub fn given(&self, name: &str) -> Option<KnobValue> {
        self.given
            .iter()
            .find(|(knob, _)| knob.name == name)
            .map(|(_, value)| *value)
    }

    /// The world radius given (`--radius-world`), if any.
    pub fn radius_world(&self) -> Option<f32> {
        match self.given("radius-world") {
            Some(KnobValue::Real(radius)) => Some(radius),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ssrao_core::params::RadiusMode;

    use clap::CommandFactory;

    /// The help text's "[default preset: X]" claims must match `Preset::Default`.
    #[test]
    fn help_defaults_match_the_default_preset() {
        let p = Preset::Default.params();
        let expect: &[(&str, String)] = &[
            ("directions", p.directions.to_string()),
            ("rotate", p.rotate_per_pixel.to_string()),
            ("steps", p.steps.to_string()),
            ("step_px", p.step_px.to_string()),
            ("step_growth", p.step_growth.to_string()),
            (
                "radius_fraction",
                match p.radius {
                    RadiusMode::ObjectFraction(f) => f.to_string(),
                    other => panic!("default radius mode changed: {other:?}"),
                },
            ),
            ("max_radius_px", p.max_radius_px.to_string()),
            ("clamp_reference_height", p.clamp_reference_height.to_string()),
            ("falloff_target", p.falloff_target.to_string()),
            ("min_cos_angle", p.min_cos_angle.to_string()),
            ("thickness", p.thickness.to_string()),
            ("depth_ratio", p.depth_ratio.to_string()),
            ("occlusion_factor", p.occlusion_factor.to_string()),
        ];
        let command = Cli::command();
        let render = command.find_subcommand("render").unwrap();
        for (id, value) in expect {
            let arg = render.get_arguments().find(|a| a.get_id() == *id).unwrap();
            let help = arg.get_help().unwrap().to_string();
            assert!(
                help.contains(&format!("[default preset: {value}]")),
                "--{id}: help '{help}' should state {value}"
            );
        }
        assert_eq!(RenderArgs::defaults().ao.ao_params(), p);
    }
}
