//! `ssrao reference`: ray-traced reference AO (Monte Carlo, hard cutoff at the world radius),
//! and what `ssrao eval` shares with it (the reference's radius, progress bars).

use crate::args::{SceneArgs, ViewArgs};
use crate::common::{describe, load_scene, make_camera, ms, CliError};
use crate::output::{check_outputs, report, write_all, FileFormat, ImageData, OutputImage};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use ssrao_trace::{reference_ao, render_gbuffer_with, ReferenceParams, Tracer};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `ssrao reference`.
#[derive(Debug, Clone, Parser)]
pub struct ReferenceArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    /// World radius R of the reference AO (default: 0.1 x the bounding-sphere radius, the world
    /// radius of the default preset).
    #[arg(help_heading = "Reference and output", long, allow_hyphen_values = true)]
    pub radius_world: Option<f32>,
    /// Rays per pixel (rounded up to a square for stratification), 1 to 65536.
    #[arg(help_heading = "Reference and output", long, default_value_t = 256, value_parser = crate::args::reference_rays())]
    pub samples: u32,
    /// Random seed.
    #[arg(help_heading = "Reference and output", long, default_value_t = 1)]
    pub seed: u64,
    /// Output image: PNG; 32-bit float OpenEXR with --exr or an .exr name; float32 NumPy arrays
    /// with an .npy name (float files hold the buffers: linear colour, linear view depth, signed
    /// view-space normals).
    #[arg(help_heading = "Reference and output", long, short, default_value = "reference.png")]
    pub output: PathBuf,
    /// Write 32-bit float OpenEXR instead of 8-bit PNG.
    #[arg(help_heading = "Reference and output", long)]
    pub exr: bool,
    /// Per vertex instead of per pixel: cosine-weighted rays from every vertex of the meshes (or
    /// from points on every atom's sphere), written as `ssrao bake` writes (-o .ply, .obj, .glb,
    /// .pdb or .csv): the truth `ssrao eval --per-vertex` measures a bake against.
    #[arg(help_heading = "Reference and output", long)]
    pub per_vertex: bool,
    #[command(flatten)]
    pub atoms: crate::commands::bake::AtomSampleArgs,
}

pub(crate) fn progress(rows: u32, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(rows as u64);
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} rows, {eta} left") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(what.to_string());
    bar
}

pub(crate) fn reference_radius(given: Option<f32>, bounding_radius: f32) -> Result<f32, CliError> {
    let r = given.unwrap_or(0.1 * bounding_radius);
    if !(r.is_finite() && r > 0.0) {
        return Err(CliError::Parameter(format!(
            "radius-world must be a finite number > 0, got {r}"
        )));
    }
    Ok(r)
}

pub(crate) fn map_reference_error(e: ssrao_trace::ReferenceError) -> CliError {
    CliError::Parameter(e.to_string())
}

/// Runs `ssrao reference`.
pub fn run(args: &ReferenceArgs) -> Result<(), CliError> {
    if args.per_vertex {
        return run_per_vertex(args);
    }
    let format = FileFormat::of(&args.output, args.exr).map_err(CliError::Parameter)?;
    check_outputs(&[&args.output], &args.scene.inputs())?;
    let scene = load_scene(&args.scene)?;
    let camera = make_camera(&args.view, &scene)?;
    let (_, bounding_radius) = scene.framing_sphere().unwrap_or_default();
    let radius = reference_radius(args.radius_world, bounding_radius)?;
    report!("ssrao reference: {}", describe(&scene, &camera));
    report!(
        "  world radius {radius}, {} rays per pixel, seed {}",
        args.samples,
        args.seed
    );
    let tracer = Tracer::new(&scene);
    let gbuffer = render_gbuffer_with(&tracer, &camera);
    let t = Instant::now();
    let bar = progress(camera.height, "reference AO");
    let params = ReferenceParams {
        radius,
        samples: args.samples,
        seed: args.seed,
    };
    let ao = reference_ao(&tracer, &camera, &gbuffer, &params, Some(&bar)).map_err(map_reference_error)?;
    bar.finish_and_clear();
    report!("  reference {:.1} ms", ms(t.elapsed()));
    let image = OutputImage {
        path: args.output.clone(),
        width: camera.width,
        height: camera.height,
        data: ImageData::Grey(ao.data),
    };
    write_all(&[image], format)?;
    crate::output::wrote(&args.output);
    Ok(())
}

/// Runs `ssrao reference --per-vertex`.
fn run_per_vertex(args: &ReferenceArgs) -> Result<(), CliError> {
    use crate::commands::bake::{reference, Target};
    let format = crate::bake_files::BakeFormat::of(&args.output)
        .map_err(|e| CliError::Parameter(format!("--per-vertex writes a mesh or molecule file: {e}")))?;
    check_outputs(&[&args.output], &args.scene.inputs())?;
    let scene = load_scene(&args.scene)?;
    let input = args.scene.file.as_deref();
    let what = input.map_or_else(|| scene.name.clone(), |p| p.display().to_string());
    let tracer = Tracer::new(&scene);
    let target = Target::of(&tracer, args.atoms.atom_samples, &what)?;
    target.check_format(format, input, &args.output)?;
    let (_, bounding_radius) = scene.framing_sphere().unwrap_or_default();
    let radius = reference_radius(args.radius_world, bounding_radius)?;
    report!("ssrao reference --per-vertex: {what}: {}", target.describe());
    report!(
        "  world radius {radius}, {} rays per point, seed {}",
        args.samples,
        args.seed
    );
    let t = Instant::now();
    let values = reference(&tracer, &target, radius, args.samples, args.seed)?;
    report!("  reference {:.1} s", ms(t.elapsed()) / 1000.0);
    let comment = format!(
        "ssrao reference: ray-traced ambient occlusion (1 open), {} rays a point, world radius {radius}",
        args.samples
    );
    target.write(&scene, input, &values, format, &args.output, &comment)?;
    crate::output::wrote(&args.output);
    Ok(())
}
