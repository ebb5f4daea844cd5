//! `ssrao bake`: AO baked into a mesh's vertices or a molecule's atoms from many views
//! ([`ssrao_trace::bake`]), written as PLY, OBJ or glTF binary with vertex colours, or as a PDB
//! or mmCIF with AO in the B-factor column and a CSV; and what `ssrao reference --per-vertex` and
//! `ssrao eval --per-vertex` share with it (the points, their truth, the files).

use crate::args::{AoArgs, SceneArgs};
use crate::bake_files::{
    atoms_csv, mesh_bytes, mmcif_csv, mmcif_with_ao, pdb_csv, pdb_with_ao, AtomFormat, AtomIndex, BakeFormat, BakedMesh,
};
use crate::commands::reference::reference_radius;
use crate::common::{load_scene, ms, CliError};
use crate::output::{check_outputs, report, write_bytes};
use clap::Parser;
use glam::{DVec3, Vec3};
use indicatif::{ProgressBar, ProgressStyle};
use ssrao_core::{AoError, RadiusMode};
use ssrao_scene::load::Format;
use ssrao_scene::Scene;
use ssrao_trace::bake::{sphere_samples, MAX_RESOLUTION, MAX_VIEWS, MIN_RESOLUTION, MIN_VIEWS};
use ssrao_trace::{bake_points, BakeMode, BakeParams, Tracer};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a bake reads each vertex's value from (`--mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// AO within the world radius (the quantity `ssrao render` estimates and the reference
    /// traces), the views' directions as its rays.
    Local,
    /// The screen-space estimate of `ssrao render` at each vertex, averaged over the views.
    Screen,
    /// The cosine-weighted fraction of directions from which the vertex is seen, no radius
    /// (MeshLab's ambient occlusion filter).
    Visibility,
}

impl ModeArg {
    fn mode(self) -> BakeMode {
        match self {
            ModeArg::Screen => BakeMode::Screen,
            ModeArg::Visibility => BakeMode::Visibility,
            ModeArg::Local => BakeMode::Local,
        }
    }
}

/// The views of a bake and the points of a molecule.
#[derive(Debug, Clone, clap::Args)]
#[command(next_help_heading = "Bake")]
pub struct BakeViewArgs {
    /// View directions spread evenly over the sphere (a Fibonacci lattice), 1 to 16384.
    #[arg(long, default_value_t = 256)]
    pub views: u32,
    /// Pixels on each side of each view's orthographic G-buffer, 16 to 2896.
    #[arg(long, default_value_t = 512)]
    pub view_size: u32,
    /// local: AO within the world radius (what `ssrao render` estimates and the reference
    /// traces), each view's direction open or closed within it; screen: `render`'s screen-space
    /// estimate at each vertex averaged over the views that see it; visibility: the
    /// cosine-weighted fraction of directions from which a vertex is seen, no radius (MeshLab's).
    #[arg(long, value_enum, default_value = "local")]
    pub mode: ModeArg,
    #[command(flatten)]
    pub atoms: AtomSampleArgs,
}

/// How an atom is sampled for per-atom AO.
#[derive(Debug, Clone, clap::Args)]
pub struct AtomSampleArgs {
    /// Molecules: points on each atom's sphere, 1 to 1024; an atom's AO is their mean (points
    /// buried in neighbouring atoms count 0, so buried atoms are dark).
    #[arg(long, default_value_t = 32)]
    pub atom_samples: u32,
}

/// Arguments of `ssrao bake`.
#[derive(Debug, Clone, Parser)]
pub struct BakeArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub ao: AoArgs,
    #[command(flatten)]
    pub bake: BakeViewArgs,
    /// Output: .ply (binary, `red green blue` and a float `ao` per vertex), .obj (`v x y z r g b`)
    /// or .glb (`COLOR_0` and `_AO`) for meshes; .pdb or .cif (the input PDB or mmCIF with 100 x
    /// AO as B-factor, every other byte kept) or .csv (one line per atom) for molecules.
    #[arg(help_heading = "Output", long, short)]
    pub output: PathBuf,
}

/// What is baked: the points and what they stand for.
pub struct Target {
    /// World-space points with their normals.
    pub points: Vec<(Vec3, Vec3)>,
    /// Mesh vertices or atoms' surface samples.
    pub kind: TargetKind,
}

/// The things a bake gives values to.
pub enum TargetKind {
    /// Every vertex of the scene's meshes, merged.
    Vertices {
        /// Triangles of the merged mesh.
        triangles: Vec<[u32; 3]>,
        /// The normals as loaded (the files keep them; the bake may use the other side).
        normals: Vec<Vec3>,
        /// Vertices whose normals faced into the solid and were turned
        /// ([`ssrao_trace::orient_points`]).
        turned: usize,
    },
    /// The scene's spheres (atoms), `samples` points each.
    Atoms {
        /// Points per atom.
        samples: u32,
    },
}

impl Target {
    /// The points of `scene` to bake: its meshes' vertices, or else samples of its spheres'
    /// surfaces (`atom_samples` each).
    pub fn of(tracer: &Tracer<'_>, atom_samples: u32, what: &str) -> Result<Target, CliError> {
        let scene = tracer.scene();
        if !(1..=1024).contains(&atom_samples) {
            return Err(CliError::Parameter(format!(
                "--atom-samples must be 1 to 1024, got {atom_samples}"
            )));
        }
        if !scene.meshes.is_empty() {
            // The loaders give each triangle corner its own vertex where normals are computed;
            // corners with the same position and normal are one vertex of the file written (and
            // are baked once).
            let mut points = Vec::new();
            let mut triangles = Vec::with_capacity(scene.meshes.iter().map(|m| m.triangles.len()).sum());
            let mut index: std::collections::HashMap<[u32; 6], u32> = std::collections::HashMap::new();
            for mesh in &scene.meshes {
                let welded: Vec<u32> = mesh
                    .positions
                    .iter()
                    .zip(&mesh.normals)
                    .map(|(&p, &n)| {
                        let key = [p.x, p.y, p.z, n.x, n.y, n.z].map(f32::to_bits);
                        *index.entry(key).or_insert_with(|| {
                            points.push((p, n));
                            points.len() as u32 - 1
                        })
                    })
                    .collect();
                triangles.extend(mesh.triangles.iter().map(|t| t.map(|i| welded[i as usize])));
            }
            let normals = points.iter().map(|&(_, n)| n).collect();
            let (points, turned) = ssrao_trace::orient_points(tracer, &points);
            return Ok(Target {
                points,
                kind: TargetKind::Vertices {
                    triangles,
                    normals,
                    turned,
                },
            });
        }
        if !scene.spheres.is_empty() {
            let points = scene
                .spheres
                .iter()
                .flat_map(|s| sphere_samples(s.center, s.radius, atom_samples))
                .collect();
            return Ok(Target {
                points,
                kind: TargetKind::Atoms { samples: atom_samples },
            });
        }
        Err(CliError::Parameter(format!(
            "{what}: nothing to bake: per-vertex AO needs a mesh or atoms (spheres); this scene has neither"
        )))
    }

    /// Vertices or atoms.
    pub fn count(&self) -> usize {
        match self.kind {
            TargetKind::Vertices { .. } => self.points.len(),
            TargetKind::Atoms { samples } => self.points.len() / samples as usize,
        }
    }

    /// What the values are given to, in words.
    pub fn describe(&self) -> String {
        match &self.kind {
            TargetKind::Vertices { triangles, turned, .. } => {
                let turned = if *turned > 0 {
                    format!(" ({turned} open only behind their normal, an inside-out surface: baked on that side)")
                } else {
                    String::new()
                };
                format!("{} vertices, {} triangles{turned}", self.points.len(), triangles.len())
            }
            TargetKind::Atoms { samples } => format!("{} atoms x {samples} surface points", self.count()),
        }
    }

    /// Per vertex, or per atom the mean of its points.
    pub fn per_item(&self, values: &[f32]) -> Vec<f32> {
        match self.kind {
            TargetKind::Vertices { .. } => values.to_vec(),
            TargetKind::Atoms { samples } => values
                .chunks(samples as usize)
                .map(|points| points.iter().sum::<f32>() / points.len() as f32)
                .collect(),
        }
    }

    /// Checks that `format` fits this target and its input, before any work.
    pub fn check_format(&self, format: BakeFormat, input: Option<&Path>, output: &Path) -> Result<(), CliError> {
        match (&self.kind, format) {
            (TargetKind::Vertices { .. }, BakeFormat::Mesh(_)) => Ok(()),
            (TargetKind::Atoms { .. }, BakeFormat::Atoms(AtomFormat::Csv)) => Ok(()),
            (TargetKind::Atoms { .. }, BakeFormat::Atoms(AtomFormat::Pdb)) => {
                if input.and_then(molecule_format) == Some(Format::Pdb) {
                    Ok(())
                } else {
                    Err(CliError::Parameter(format!(
                        "{}: a baked PDB is the input PDB with AO as B-factor; this input is not a PDB file (write .csv)",
                        output.display()
                    )))
                }
            }
            (TargetKind::Atoms { .. }, BakeFormat::Atoms(AtomFormat::Mmcif)) => {
                if input.and_then(molecule_format) == Some(Format::Mmcif) {
                    Ok(())
                } else {
                    Err(CliError::Parameter(format!(
                        "{}: a baked mmCIF is the input mmCIF with AO as B_iso_or_equiv; this input is not an mmCIF file (write .csv)",
                        output.display()
                    )))
                }
            }
            (TargetKind::Vertices { .. }, BakeFormat::Atoms(_)) => Err(CliError::Parameter(format!(
                "{}: the input is a mesh: write .ply, .obj or .glb",
                output.display()
            ))),
            (TargetKind::Atoms { .. }, BakeFormat::Mesh(_)) => Err(CliError::Parameter(format!(
                "{}: the input is spheres (a molecule's atoms, a point cloud), baked per sphere: write .csv (or .pdb, .cif for a PDB, mmCIF input)",
                output.display()
            ))),
        }
    }

    /// Writes `values` (per vertex or per atom) to `output` in `format`.
    pub fn write(
        &self,
        scene: &Scene,
        input: Option<&Path>,
        values: &[f32],
        format: BakeFormat,
        output: &Path,
        comment: &str,
    ) -> Result<(), CliError> {
        let to_file = |p: Vec3| (p.as_dvec3() + scene.offset).as_vec3();
        let bytes = match (&self.kind, format) {
            (TargetKind::Vertices { triangles, normals, .. }, BakeFormat::Mesh(mesh_format)) => {
                let mesh = BakedMesh {
                    positions: self.points.iter().map(|&(p, _)| to_file(p)).collect(),
                    normals: normals.iter().map(|n| n.normalize_or_zero()).collect(),
                    triangles: triangles.clone(),
                    ao: values.to_vec(),
                };
                mesh_bytes(&mesh, mesh_format, comment)
            }
            (TargetKind::Atoms { .. }, BakeFormat::Atoms(atom_format)) => {
                let centres: Vec<DVec3> = scene
                    .spheres
                    .iter()
                    .map(|s| s.center.as_dvec3() + scene.offset)
                    .collect();
                // The input is read once here, for its format and its text alike.
                let source = input.and_then(|path| {
                    let bytes = ssrao_scene::load::read_bytes(path).ok()?;
                    let format = ssrao_scene::load::detect_format(path, &bytes)?;
                    Some((path, format, bytes))
                });
                let not_drawn = |unmatched: usize| {
                    if unmatched > 0 {
                        report!("  {unmatched} atom records not drawn (water, hydrogens left out, alternative locations, later models): B-factor 0.00");
                    }
                };
                let refused = |path: &Path, e: String| CliError::Parameter(format!("{}: {e}", path.display()));
                match (atom_format, source) {
                    (AtomFormat::Pdb | AtomFormat::Csv, Some((path, Format::Pdb, bytes))) => {
                        let text = molecule_text(path, bytes)?;
                        let atoms = AtomIndex::new(centres);
                        if atom_format == AtomFormat::Pdb {
                            let (text, unmatched) = pdb_with_ao(&text, &atoms, values);
                            not_drawn(unmatched);
                            text.into_bytes()
                        } else {
                            pdb_csv(&text, &atoms, values).into_bytes()
                        }
                    }
                    (AtomFormat::Mmcif | AtomFormat::Csv, Some((path, Format::Mmcif, bytes))) => {
                        let text = molecule_text(path, bytes)?;
                        let atoms = AtomIndex::new(centres);
                        if atom_format == AtomFormat::Mmcif {
                            let (text, unmatched) =
                                mmcif_with_ao(&text, &atoms, values).map_err(|e| refused(path, e))?;
                            not_drawn(unmatched);
                            text.into_bytes()
                        } else {
                            mmcif_csv(&text, &atoms, values)
                                .map_err(|e| refused(path, e))?
                                .into_bytes()
                        }
                    }
                    (AtomFormat::Csv, _) => {
                        let radii: Vec<f32> = scene.spheres.iter().map(|s| s.radius).collect();
                        atoms_csv(&centres, &radii, values).into_bytes()
                    }
                    _ => unreachable!("checked by check_format"),
                }
            }
            _ => unreachable!("checked by check_format"),
        };
        write_bytes(output, &bytes)?;
        Ok(())
    }
}

/// The format `path` is read as, where it is a PDB or mmCIF file (whose own text a bake rewrites).
fn molecule_format(path: &Path) -> Option<Format> {
    let bytes = ssrao_scene::load::read_bytes(path).ok()?;
    ssrao_scene::load::detect_format(path, &bytes).filter(|f| matches!(f, Format::Pdb | Format::Mmcif))
}

fn molecule_text(path: &Path, bytes: Vec<u8>) -> Result<String, CliError> {
    String::from_utf8(bytes).map_err(|_| {
        CliError::Parameter(format!(
            "{}: not UTF-8 text: cannot rewrite its B-factors (write .csv)",
            path.display()
        ))
    })
}

/// The bake's settings from the flags: the views, the mode and the AO parameters with the world
/// radius (the preset's radius as a fraction of the object's framing sphere, or
/// `--radius-world`) and the clamp lifted unless `--max-radius-px` is given (each view frames the
/// whole object, so the radius is a fixed share of the frame).
pub fn bake_params(ao: &AoArgs, bake: &BakeViewArgs, scene: &Scene) -> Result<(BakeParams, f32), CliError> {
    if !(MIN_VIEWS..=MAX_VIEWS).contains(&bake.views) {
        return Err(CliError::Parameter(format!(
            "--views must be {MIN_VIEWS} to {MAX_VIEWS}, got {}",
            bake.views
        )));
    }
    if !(MIN_RESOLUTION..=MAX_RESOLUTION).contains(&bake.view_size) {
        return Err(CliError::Parameter(format!(
            "--view-size must be {MIN_RESOLUTION} to {MAX_RESOLUTION}, got {}",
            bake.view_size
        )));
    }
    let (_, framing_radius) = scene.framing_sphere().unwrap_or_default();
    let mut params = ao.ao_params();
    // A radius in pixels has no meaning across views; the reference's default stands in for it.
    let radius = ao.radius_world().unwrap_or(match params.radius {
        RadiusMode::ObjectFraction(fraction) => fraction * framing_radius,
        RadiusMode::World(radius) => radius,
        RadiusMode::ViewFraction(_) => 0.1 * framing_radius,
    });
    let radius = reference_radius(Some(radius), framing_radius)?;
    params.radius = RadiusMode::World(radius);
    if ao.given("max-radius-px").is_none() {
        params.max_radius_px = ssrao_core::params::WORLD_RADIUS_CLAMP;
    }
    params.validate().map_err(AoError::from)?;
    Ok((
        BakeParams {
            views: bake.views,
            resolution: bake.view_size,
            mode: bake.mode.mode(),
            ao: params,
        },
        radius,
    ))
}

/// A progress bar over `count` steps of `what`.
pub fn progress(count: u64, what: &str, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(count);
    if let Ok(style) =
        ProgressStyle::with_template(&format!("{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{eta}} left"))
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

/// Bakes `target` with `params`, with a progress bar: per vertex or atom its value, and whether
/// some view saw it (an atom counts as seen: its buried points are dark by definition).
pub fn bake(tracer: &Tracer<'_>, target: &Target, params: &BakeParams) -> Result<(Vec<f32>, Vec<bool>), CliError> {
    let bar = progress(params.views as u64, "bake", "views");
    let baked = bake_points(tracer, &target.points, params, Some(&bar)).map_err(|e| match e {
        ssrao_trace::BakeError::Ao(e) => CliError::Ao(e),
        other => CliError::Parameter(other.to_string()),
    })?;
    bar.finish_and_clear();
    if baked.unseen > 0 {
        report!(
            "  {} of {} points seen from no view (inside geometry or closed cavities): AO 0",
            baked.unseen,
            target.points.len()
        );
    }
    let seen = match target.kind {
        TargetKind::Vertices { .. } => baked.seen,
        TargetKind::Atoms { .. } => vec![true; target.count()],
    };
    Ok((target.per_item(&baked.values), seen))
}

/// The ray-traced truth of `target` within the world `radius` (`samples` rays a point), per
/// vertex or per atom, with a progress bar.
pub fn reference(
    tracer: &Tracer<'_>,
    target: &Target,
    radius: f32,
    samples: u32,
    seed: u64,
) -> Result<Vec<f32>, CliError> {
    let chunks = target.points.len().div_ceil(ssrao_trace::reference::POINT_CHUNK);
    let bar = progress(chunks as u64, "reference AO", "blocks of 4096 points");
    let params = ssrao_trace::ReferenceParams { radius, samples, seed };
    let values = ssrao_trace::reference_points(tracer, &target.points, &params, Some(&bar))
        .map_err(crate::commands::reference::map_reference_error)?;
    bar.finish_and_clear();
    Ok(target.per_item(&values))
}

/// The reference radius of a visibility bake: past the scene from any point in it (a ray from
/// inside the bounding sphere leaves it within its diameter).
pub fn visibility_radius(scene: &Scene) -> f32 {
    2.01 * scene.bounding_sphere().map_or(1.0, |(_, r)| r)
}

/// Runs `ssrao bake`.
pub fn run(args: &BakeArgs) -> Result<(), CliError> {
    let format = BakeFormat::of(&args.output).map_err(CliError::Parameter)?;
    check_outputs(&[&args.output], &args.scene.inputs())?;
    let scene = load_scene(&args.scene)?;
    let input = args.scene.file.as_deref();
    let what = input.map_or_else(|| scene.name.clone(), |p| p.display().to_string());
    let tracer = Tracer::new(&scene);
    let target = Target::of(&tracer, args.bake.atoms.atom_samples, &what)?;
    target.check_format(format, input, &args.output)?;
    let (params, radius) = bake_params(&args.ao, &args.bake, &scene)?;
    report!("ssrao bake: {what}: {}", target.describe());
    report!(
        "  {} views of {}x{}, mode {}, {}",
        params.views,
        params.resolution,
        params.resolution,
        mode_name(params.mode),
        match params.mode {
            BakeMode::Screen => format!(
                "world radius {radius}, {}",
                crate::common::describe_params(args.ao.preset, &params.ao)
            ),
            BakeMode::Local => format!("world radius {radius}"),
            BakeMode::Visibility => "no radius".into(),
        }
    );
    let t = Instant::now();
    let (values, _) = bake(&tracer, &target, &params)?;
    let mean = values.iter().sum::<f32>() / values.len().max(1) as f32;
    report!("  baked in {:.1} s, mean AO {mean:.3}", ms(t.elapsed()) / 1000.0);
    let comment = format!(
        "ssrao bake: ambient occlusion (1 open) from {} views, mode {}{}",
        params.views,
        mode_name(params.mode),
        match params.mode {
            BakeMode::Screen | BakeMode::Local => format!(", world radius {radius}"),
            BakeMode::Visibility => String::new(),
        }
    );
    target.write(&scene, input, &values, format, &args.output, &comment)?;
    crate::output::wrote(&args.output);
    Ok(())
}

/// The mode's name on the command line.
pub fn mode_name(mode: BakeMode) -> &'static str {
    match mode {
        BakeMode::Screen => "screen",
        BakeMode::Visibility => "visibility",
        BakeMode::Local => "local",
    }
}
