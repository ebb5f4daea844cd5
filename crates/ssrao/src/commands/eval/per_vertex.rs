//! `ssrao eval --per-vertex`: a bake against the ray-traced truth at the same vertices (or
//! atoms) and the same world radius (a radius past the scene for `--mode visibility`).

use super::EvalArgs;
use crate::commands::bake::{bake, bake_params, mode_name, reference, visibility_radius, Target};
use crate::common::{load_scene, ms, CliError};
use crate::output::{check_outputs, report, say};
use ssrao_trace::BakeMode;
use std::time::Instant;

/// Runs `ssrao eval --per-vertex`.
pub fn run(args: &EvalArgs) -> Result<(), CliError> {
    check_outputs(
        &args.json.as_deref().into_iter().collect::<Vec<_>>(),
        &args.scene.inputs(),
    )?;
    let scene = load_scene(&args.scene)?;
    let what = args
        .scene
        .file
        .as_deref()
        .map_or_else(|| scene.name.clone(), |p| p.display().to_string());
    let tracer = ssrao_trace::Tracer::new(&scene);
    let target = Target::of(&tracer, args.bake.atoms.atom_samples, &what)?;
    let (params, radius) = bake_params(&args.ao, &args.bake, &scene)?;
    let reference_radius = match params.mode {
        BakeMode::Screen | BakeMode::Local => radius,
        BakeMode::Visibility => visibility_radius(&scene),
    };
    report!("ssrao eval --per-vertex: {what}: {}", target.describe());
    report!(
        "  {} views of {}x{}, mode {}, reference radius {reference_radius}, {} rays a point",
        params.views,
        params.resolution,
        params.resolution,
        mode_name(params.mode),
        args.samples
    );
    let t = Instant::now();
    let (baked, seen) = bake(&tracer, &target, &params)?;
    let bake_s = ms(t.elapsed()) / 1000.0;
    let t = Instant::now();
    let truth = reference(&tracer, &target, reference_radius, args.samples, args.seed)?;
    let reference_s = ms(t.elapsed()) / 1000.0;
    // Vertices no view sees (inside the solid, in closed cavities) are measured apart: they
    // show in no image, and the views cannot know their value.
    let metrics = compare(&baked, &truth, &seen);
    let unseen: Vec<f32> = truth.iter().zip(&seen).filter(|(_, &s)| !s).map(|(&t, _)| t).collect();
    let items = match target.kind {
        crate::commands::bake::TargetKind::Vertices { .. } => "vertices",
        crate::commands::bake::TargetKind::Atoms { .. } => "atoms",
    };
    say!(
        "MAE {:.4}  RMSE {:.4}  bias {:+.4}  max {:.4}  over {} {items} seen (bake {bake_s:.1} s, reference {reference_s:.1} s)",
        metrics.mae,
        metrics.rmse,
        metrics.bias,
        metrics.max,
        metrics.count,
    );
    if !unseen.is_empty() {
        say!(
            "  {} {items} seen from no view (baked 0; reference mean {:.4}) are not measured",
            unseen.len(),
            unseen.iter().sum::<f32>() / unseen.len() as f32
        );
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "scene": scene.name,
            "mode": mode_name(params.mode),
            "views": params.views,
            "view_size": params.resolution,
            "radius_world": reference_radius,
            "samples": args.samples,
            "points": metrics.count,
            "unseen": unseen.len(),
            "mae": metrics.mae,
            "rmse": metrics.rmse,
            "bias": metrics.bias,
            "max": metrics.max,
            "bake_s": bake_s,
            "reference_s": reference_s,
            "preset": args.ao.preset.to_string(),
        });
        crate::output::write_json(path, &json)?;
    }
    Ok(())
}

/// Errors of one value list against another.
struct PointMetrics {
    count: usize,
    mae: f64,
    rmse: f64,
    bias: f64,
    max: f64,
}

fn compare(estimate: &[f32], truth: &[f32], measured: &[bool]) -> PointMetrics {
    let count = measured.iter().filter(|&&m| m).count();
    let n = count.max(1) as f64;
    let (mut abs, mut square, mut signed, mut max) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for ((&e, &t), _) in estimate.iter().zip(truth).zip(measured).filter(|(_, &m)| m) {
        let d = (e - t) as f64;
        abs += d.abs();
        square += d * d;
        signed += d;
        max = max.max(d.abs());
    }
    PointMetrics {
        count,
        mae: abs / n,
        rmse: (square / n).sqrt(),
        bias: signed / n,
        max,
    }
}
