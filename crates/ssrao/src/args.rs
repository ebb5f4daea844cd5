//! The argument groups the commands share: what to render (a file or a built-in scene), the
//! camera and image size, the AO parameters (a preset refined by a flag per knob of the core's
//! knob table), the blur and guard band around the kernel, and where the passes run.

use clap::{Parser, ValueEnum};
use glam::{DVec3, Vec3};
use ssrao_core::params::{Domain, Knob, KnobValue, KNOBS};
use ssrao_core::{AoParams, Preset};
use std::path::PathBuf;

/// A point x,y,z, kept in f64: files far from the origin are recentred on load, and a point in
/// their coordinates is brought to the scene's by subtracting [`Scene::offset`] in f64.
///
/// [`Scene::offset`]: ssrao_scene::Scene::offset
pub(crate) fn parse_point(s: &str) -> Result<DVec3, String> {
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

pub(crate) fn parse_vec3(s: &str) -> Result<Vec3, String> {
    parse_point(s).map(|p| p.as_vec3())
}

/// What to render: a file or a built-in scene, and how to read it.
#[derive(Debug, Clone, clap::Args)]
#[command(next_help_heading = "Input")]
pub struct SceneArgs {
    /// Input file: .pdb .cif .pqr .xyz .gro .sdf .mol .mol2 (molecules), .obj .ply .stl .off .gltf
    /// .glb .vtp .vtu (meshes), .dcm or a DICOM directory, .nii .hdr .nrrd .nhdr .mha .mhd .tif
    /// .vti .inr .raw (volumes), .vtk (either); a .ply or .obj without faces, an .xyz of bare x y z
    /// lines, a .pts or .csv point list or a LAMMPS dump (.lammpstrj .dump) is a point cloud
    /// (spheres); optionally gzipped. Without a file, --scene is rendered.
    pub file: Option<PathBuf>,
    /// Built-in scene (when no file is given): default, sphere-on-plane, room, slabs, lattice.
    #[arg(long, default_value = "default")]
    pub scene: String,
    /// Molecules: draw water molecules, which are left out by default (their oxygens speckle a
    /// protein's surface in red).
    #[arg(long, overrides_with = "no_water")]
    pub water: bool,
    /// Molecules: leave out water (the default).
    #[arg(long, hide = true)]
    pub no_water: bool,
    /// Molecules: leave out hydrogens.
    #[arg(long)]
    pub no_hydrogens: bool,
    /// Molecules: colour atoms by element (CPK), chain (a distinct colour for each of 100+
    /// chains), residue (RasMol's shapely colours; other residues magenta) or b-factor (blue,
    /// white, red over the file's 5th to 95th percentile).
    #[arg(long, value_enum, default_value = "element")]
    pub color_by: ColorBy,
    /// Molecules: as --color-by chain.
    #[arg(long, hide = true, conflicts_with = "color_by")]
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
    /// Volumes: the most memory a volume may take once loaded, in GiB (12 bytes a voxel; default:
    /// half the physical memory). A file that claims more is refused with the size it needs.
    #[arg(long)]
    pub max_memory: Option<f64>,
    /// Let the file read the files it names (NRRD/MetaImage data files, glTF buffers and images,
    /// OBJ materials and textures, PLY textures, VTK pieces) outside its own folder and the
    /// folders below it; without it such a name is refused.
    #[arg(long)]
    pub references_anywhere: bool,
}

/// `--color-by`: how molecules are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ColorBy {
    /// CPK colours by element.
    Element,
    /// A colour per chain.
    Chain,
    /// By residue name.
    Residue,
    /// By B-factor (temperature factor).
    BFactor,
}

impl SceneArgs {
    /// How molecules are coloured (`--color-by`, or the older `--color-by-chain`).
    pub fn molecule_coloring(&self) -> ssrao_scene::load::MoleculeColoring {
        use ssrao_scene::load::MoleculeColoring;
        match (self.color_by_chain, self.color_by) {
            (true, _) | (false, ColorBy::Chain) => MoleculeColoring::Chain,
            (false, ColorBy::Element) => MoleculeColoring::Element,
            (false, ColorBy::Residue) => MoleculeColoring::Residue,
            (false, ColorBy::BFactor) => MoleculeColoring::BFactor,
        }
    }

    /// The file the scene is read from, if any: an input no output may replace.
    pub fn inputs(&self) -> Vec<&std::path::Path> {
        self.file.iter().map(PathBuf::as_path).collect()
    }
}

/// The camera and image size.
#[derive(Debug, Clone, clap::Args)]
#[command(next_help_heading = "Camera and image size")]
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
    /// Up vector x,y,z (default: the scene's own up, from the file or the view it is framed from;
    /// 0,1,0 with --eye).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees (perspective).
    #[arg(long, default_value_t = 45.0)]
    pub fov: f32,
    /// Orthographic projection instead of perspective.
    #[arg(long)]
    pub ortho: bool,
    /// The camera of a TOML file: a state the viewer saved (its panel's File > Save) or any
    /// file with a `[camera]` table of that form (target, distance, yaw, pitch, up, fov_y_deg,
    /// orthographic), in the scene's coordinates. Replaces --eye, --target, --up, --fov and
    /// --ortho; the image has the viewer's framing at this command's size.
    #[arg(long, conflicts_with_all = ["eye", "target", "up", "fov", "ortho"])]
    pub camera: Option<PathBuf>,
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

impl clap::Args for AoArgs {
    fn augment_args(command: clap::Command) -> clap::Command {
        // The heading ends with these flags, as a derived group's does, so that the command's
        // own flags after them keep theirs.
        let heading = command
            .get_next_help_heading()
            .map(|heading| clap::builder::Str::from(heading.to_owned()));
        command
            .next_help_heading("AO")
            .arg(
                clap::Arg::new("preset")
                    .long("preset")
                    .default_value("default")
                    .value_parser(|text: &str| text.parse::<Preset>())
                    .help("Parameter preset: fast, seed, horizon, default, high, author. The flags below refine it."),
            )
            .args(KNOBS.iter().map(knob_arg))
            .args(
                KNOBS
                    .iter()
                    .filter(|knob| matches!(knob.domain, Domain::Flag))
                    .map(negated_knob_arg),
            )
            .arg(
                clap::Arg::new("depth_only")
                    .long("depth-only")
                    .action(clap::ArgAction::SetTrue)
                    .help("Use the depth-only G-buffer (positions reconstructed from depth)."),
            )
            .next_help_heading(heading.map_or(clap::builder::Resettable::Reset, clap::builder::Resettable::Value))
    }

    fn augment_args_for_update(command: clap::Command) -> clap::Command {
        AoArgs::augment_args(command)
    }
}

impl clap::FromArgMatches for AoArgs {
    fn from_arg_matches(matches: &clap::ArgMatches) -> Result<AoArgs, clap::Error> {
        let given = KNOBS
            .iter()
            .filter_map(|knob| {
                let negated = matches!(knob.domain, Domain::Flag) && matches.get_flag(&negated_id(knob));
                if negated {
                    return Some((knob, KnobValue::Flag(false)));
                }
                Some((knob, *matches.get_one::<KnobValue>(&knob_id(knob))?))
            })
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

/// The clap id of a knob's flag (its name with underscores, as clap's derive names ids).
fn knob_id(knob: &Knob) -> String {
    knob.name.replace('-', "_")
}

/// The clap id of an on/off knob's `--no-` switch.
fn negated_id(knob: &Knob) -> String {
    format!("no_{}", knob_id(knob))
}

/// `--no-name`, which turns the on/off knob `name` off (`--name` alone turns it on).
fn negated_knob_arg(knob: &'static Knob) -> clap::Arg {
    clap::Arg::new(negated_id(knob))
        .long(format!("no-{}", knob.name))
        .action(clap::ArgAction::SetTrue)
        .conflicts_with(knob_id(knob))
        .help(format!("Turn off --{}.", knob.name))
}

/// The flag of a knob: `--name VALUE`, parsed and checked by the knob, its help the knob's
/// summary with the `default` preset's value, its long help the knob's documentation. An on/off
/// knob is a switch: `--name` turns it on, `--no-name` off, and `--name=false` still reads.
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
        Domain::Flag => arg
            .num_args(0..=1)
            .require_equals(true)
            .default_missing_value("true")
            .value_name("BOOL")
            .value_parser(move |text: &str| knob.parse(text)),
        _ => arg
            .allow_hyphen_values(true)
            .value_name(match knob.domain {
                Domain::Count { .. } => "N",
                _ => "X",
            })
            .value_parser(move |text: &str| knob.parse(text)),
    }
}

/// What happens around the AO kernel in every command that renders frames: the blur and the
/// guard band.
#[derive(Debug, Clone, Parser)]
#[command(next_help_heading = "AO")]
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
        ssrao_core::BlurParams::with_overrides(estimator, self.blur_radius, self.blur_depth_sigma)
    }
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

/// `--samples` of the reference: 1 to [`ssrao_trace::MAX_SAMPLES`] rays per pixel.
pub fn reference_rays() -> clap::builder::RangedI64ValueParser<u32> {
    clap::value_parser!(u32).range(1..=ssrao_trace::MAX_SAMPLES as i64)
}
