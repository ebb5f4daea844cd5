//! `ssrao eval`: the screen-space estimate measured against the ray-traced truth at a matched
//! world radius, for one parameter set or a sweep of them ([`sweep`]).

mod estimate;
mod per_vertex;
mod sweep;

use crate::args::{AoArgs, Backend, FrameArgs, SceneArgs, ViewArgs};
use crate::commands::reference::{map_reference_error, progress, reference_radius};
use crate::common::{describe, load_scene, make_camera, ms, resolve_guard_band, CliError};
use crate::output::{check_outputs, report, write_all, FileFormat, ImageData, OutputImage};
use clap::Parser;
use estimate::Estimate;
use ssrao_core::{blur_ao, compare, compute_ao, AoError, AoImage, AoParams, ErrorMetrics, RadiusMode};
use ssrao_trace::{reference_ao, render_gbuffer_with, ReferenceParams, Tracer};
use std::path::PathBuf;
use std::time::Instant;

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
    /// Reference rays per pixel, 1 to 65536.
    #[arg(help_heading = "Evaluation and output", long, default_value_t = 256, value_parser = crate::args::reference_rays())]
    pub samples: u32,
    /// Random seed of the reference.
    #[arg(help_heading = "Evaluation and output", long, default_value_t = 1)]
    pub seed: u64,
    /// Prefix of the images written: PREFIX-heatmap.png and PREFIX-side.png.
    #[arg(help_heading = "Evaluation and output", long, short, default_value = "ssrao-eval")]
    pub output: PathBuf,
    /// Also write the metrics as JSON to this file ("-" for standard output, the report then going
    /// to standard error).
    #[arg(help_heading = "Evaluation and output", long)]
    pub json: Option<PathBuf>,
    /// Quality sweep instead of one estimate: estimator {seed, horizon, bitmask} x directions {4, 8, 16} x
    /// steps {8, 16, 32} against one reference, with the Pareto front of error against cost.
    #[arg(help_heading = "Evaluation and output", long)]
    pub sweep: bool,
    /// Where the screen-space AO and blur run (on the same ray-cast G-buffer either way; the
    /// reference is always the CPU ray tracer). The sweep's cost axis is then GPU time.
    #[arg(help_heading = "Evaluation and output", long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// With --sweep: plot MAE against milliseconds to this SVG file.
    #[arg(help_heading = "Evaluation and output", long)]
    pub plot: Option<PathBuf>,
    /// Per vertex instead of per pixel: `ssrao bake` (the views below) against
    /// `ssrao reference --per-vertex` on the same vertices (or atoms), MAE, RMSE and bias over
    /// them; writes only --json.
    #[arg(help_heading = "Evaluation and output", long, conflicts_with_all = ["sweep", "plot"])]
    pub per_vertex: bool,
    #[command(flatten)]
    pub bake: crate::commands::bake::BakeViewArgs,
}

/// Signed error as colour: red where the estimate is darker than the truth, blue where it is
/// lighter, white where they agree; saturates at 0.25.
fn heat(estimate: f32, reference: f32) -> [f32; 3] {
    let e = ((estimate - reference) / 0.25).clamp(-1.0, 1.0);
    if e < 0.0 {
        [1.0, 1.0 + e, 1.0 + e]
    } else {
        [1.0 - e, 1.0 - e, 1.0]
    }
}

/// The metrics as a JSON object.
pub fn metrics_json(metrics: &ErrorMetrics, radius: f32, extra: &[(&str, serde_json::Value)]) -> serde_json::Value {
    let mut object = serde_json::json!({
        "mae": metrics.mae,
        "rmse": metrics.rmse,
        "bias": metrics.bias,
        "ssim": metrics.ssim,
        "pixels": metrics.pixels,
        "radius_world": radius,
    });
    for (k, v) in extra {
        object[*k] = v.clone();
    }
    object
}

/// The images `ssrao eval` writes: `-o PREFIX` gives `PREFIX-heatmap.png` and `PREFIX-side.png`.
fn image_paths(args: &EvalArgs) -> [PathBuf; 2] {
    let prefix = args.output.to_string_lossy().into_owned();
    ["heatmap", "side"].map(|name| PathBuf::from(format!("{prefix}-{name}.png")))
}

/// Runs `ssrao eval`.
pub fn run(args: &EvalArgs) -> Result<(), CliError> {
    crate::output::reserve_stdout_for(args.json.as_deref());
    if args.per_vertex {
        return per_vertex::run(args);
    }
    let images = image_paths(args);
    let outputs: Vec<&std::path::Path> = (if args.sweep { &[] } else { &images[..] })
        .iter()
        .map(PathBuf::as_path)
        .chain(args.json.as_deref())
        .chain(args.plot.as_deref())
        .collect();
    check_outputs(&outputs, &args.scene.inputs())?;
    let mut params = args.ao.ao_params();
    let guard = resolve_guard_band(
        args.frame.guard_band,
        params.max_radius_px_for(args.view.height),
        args.view.width,
        args.view.height,
    )?;
    let scene = load_scene(&args.scene)?;
    let camera = make_camera(&args.view, &scene)?;
    let (_, bounding_radius) = scene.framing_sphere().unwrap_or_default();
    let radius = reference_radius(args.ao.radius_world(), bounding_radius)?;
    params.radius = RadiusMode::World(radius);
    if args.ao.given("max-radius-px").is_none() {
        params.max_radius_px = ssrao_core::params::WORLD_RADIUS_CLAMP;
    }
    params.validate().map_err(AoError::from)?;
    report!("ssrao eval: {}", describe(&scene, &camera));
    report!("  {}", crate::common::describe_params(args.ao.preset, &params));
    report!("  guard band {guard} px");

    let tracer = Tracer::new(&scene);
    let gbuffer = render_gbuffer_with(&tracer, &camera);
    let t = Instant::now();
    let bar = progress(camera.height, "reference AO");
    let reference_params = ReferenceParams {
        radius,
        samples: args.samples,
        seed: args.seed,
    };
    let reference =
        reference_ao(&tracer, &camera, &gbuffer, &reference_params, Some(&bar)).map_err(map_reference_error)?;
    bar.finish_and_clear();
    let t_reference = t.elapsed();
    let mask: Vec<bool> = (0..gbuffer.len()).map(|i| gbuffer.is_covered(i)).collect();
    // The screen-space estimate works on the guard-banded G-buffer and is cropped back.
    let guarded_camera = camera.with_guard_band(guard);
    let guarded_gbuffer = if guard > 0 {
        std::borrow::Cow::Owned(render_gbuffer_with(&tracer, &guarded_camera))
    } else {
        std::borrow::Cow::Borrowed(&gbuffer)
    };
    let crop = |image: AoImage| image.crop(guard, guard, camera.width, camera.height);
    // Each estimate takes its estimator's blur (the sweep mixes estimators) unless one is given.
    let blur_for = |params: &AoParams| {
        args.frame
            .blur(params.estimator)
            .map(|blur| blur.scaled(params.clamp_scale_for(camera.height)))
            .map_err(CliError::Parameter)
    };
    blur_for(&params)?;
    let renderer = crate::common::gpu_renderer(args.backend, false)?.map(std::cell::RefCell::new);
    if let Some(r) = &renderer {
        report!("  backend gpu: {}", r.borrow().ctx.describe());
    }
    // One estimate, shared by eval and the sweep so both report identical figures.
    let estimate = |params: &AoParams| -> Result<Estimate, CliError> {
        let blur = blur_for(params)?;
        let t = Instant::now();
        let (image, elapsed) = match &renderer {
            Some(renderer) => {
                let mut renderer = renderer.borrow_mut();
                let options = ssrao_wgpu::RenderOptions {
                    params: *params,
                    blur,
                    ..Default::default()
                };
                let source = ssrao_wgpu::FrameSource::GBuffer(&guarded_gbuffer);
                let timings = renderer.render(source, &guarded_camera, bounding_radius, &options)?;
                let wall = ms(t.elapsed());
                let image = crop(renderer.read_ao()?);
                (image, timings.map_or(wall, |t| t.ao_ms + t.blur_ms))
            }
            None => {
                let image = blur_ao(
                    &compute_ao(&guarded_gbuffer, &guarded_camera, bounding_radius, params)?,
                    &guarded_gbuffer,
                    &blur,
                );
                (crop(image), ms(t.elapsed()))
            }
        };
        let metrics = compare(&image, &reference, &mask);
        Ok(Estimate {
            image,
            metrics,
            ms: elapsed,
        })
    };
    if args.sweep {
        return sweep::run(args, &scene.name, radius, &params, &estimate);
    }
    let Estimate {
        image: ssao,
        metrics,
        ms: ssao_ms,
    } = estimate(&params)?;
    crate::output::say!(
        "MAE {:.4}  RMSE {:.4}  bias {:+.4}  SSIM {:.4}  over {} pixels (ssao {:.1} ms, reference {:.1} ms)",
        metrics.mae,
        metrics.rmse,
        metrics.bias,
        metrics.ssim,
        metrics.pixels,
        ssao_ms,
        ms(t_reference)
    );

    let (w, h) = (camera.width, camera.height);
    let heatmap: Vec<[f32; 3]> = ssao
        .data
        .iter()
        .zip(&reference.data)
        .zip(&mask)
        .map(|((&e, &r), &m)| if m { heat(e, r) } else { [0.0; 3] })
        .collect();
    let side = side_by_side(&ssao, &reference, &heatmap);
    let [heatmap_path, side_path] = image_paths(args);
    let images = [
        OutputImage {
            path: heatmap_path,
            width: w,
            height: h,
            data: ImageData::DisplayRgb(heatmap),
        },
        OutputImage {
            path: side_path,
            width: w * 3,
            height: h,
            data: ImageData::DisplayRgb(side),
        },
    ];
    write_all(&images, FileFormat::Png)?;
    for image in &images {
        crate::output::wrote(&image.path);
    }
    if let Some(json_path) = &args.json {
        let json = metrics_json(
            &metrics,
            radius,
            &[
                ("scene", serde_json::Value::String(scene.name.clone())),
                ("width", w.into()),
                ("height", h.into()),
                ("samples", args.samples.into()),
                ("preset", serde_json::Value::String(args.ao.preset.to_string())),
            ],
        );
        crate::output::write_json(json_path, &json)?;
    }
    Ok(())
}

/// Estimate | reference | heat map, as one display-ready image three frames wide.
fn side_by_side(estimate: &AoImage, reference: &AoImage, heatmap: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let (w, h) = (estimate.width as usize, estimate.height as usize);
    let srgb = ssrao_core::shading::linear_to_srgb;
    let mut out = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            out.push([srgb(estimate.data[y * w + x]); 3]);
        }
        for x in 0..w {
            out.push([srgb(reference.data[y * w + x]); 3]);
        }
        out.extend_from_slice(&heatmap[y * w..(y + 1) * w]);
    }
    out
}
