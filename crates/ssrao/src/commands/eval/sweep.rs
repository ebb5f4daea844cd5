//! `ssrao eval --sweep`: error against the reference and cost over a grid of estimator options,
//! with the Pareto front (no other configuration is both faster and more accurate).

use super::estimate::Estimate;
use super::EvalArgs;
use crate::common::CliError;
use crate::output::say;
use ssrao_core::{AoParams, ErrorMetrics, Estimator, Preset};

/// One configuration of the sweep.
struct SweepRecord {
    estimator: &'static str,
    directions: u32,
    steps: u32,
    metrics: ErrorMetrics,
    ms: f64,
    pareto: bool,
}

/// Marks the records that no other record beats in both MAE and time.
fn mark_pareto(records: &mut [SweepRecord]) {
    for i in 0..records.len() {
        let dominated = records.iter().any(|o| {
            o.metrics.mae <= records[i].metrics.mae
                && o.ms <= records[i].ms
                && (o.metrics.mae < records[i].metrics.mae || o.ms < records[i].ms)
        });
        records[i].pareto = !dominated;
    }
}

fn plot(path: &std::path::Path, records: &[SweepRecord], title: &str) -> Result<(), String> {
    use plotters::prelude::*;
    let max_ms = records.iter().map(|r| r.ms).fold(1e-3, f64::max) * 1.1;
    let max_mae = records.iter().map(|r| r.metrics.mae).fold(1e-4, f64::max) * 1.1;
    let root = SVGBackend::new(path, (800, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..max_ms, 0f64..max_mae)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("AO + blur, ms")
        .y_desc("MAE against reference AO")
        .draw()
        .map_err(|e| e.to_string())?;
    for (estimator, color) in [
        ("seed", RGBColor(200, 90, 40)),
        ("horizon", RGBColor(40, 90, 200)),
        ("bitmask", RGBColor(40, 160, 70)),
    ] {
        let points: Vec<(f64, f64)> = records
            .iter()
            .filter(|r| r.estimator == estimator)
            .map(|r| (r.ms, r.metrics.mae))
            .collect();
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 5, color.filled())))
            .map_err(|e| e.to_string())?
            .label(estimator)
            .legend(move |(x, y)| Circle::new((x, y), 5, color.filled()));
    }
    let mut front: Vec<(f64, f64)> = records
        .iter()
        .filter(|r| r.pareto)
        .map(|r| (r.ms, r.metrics.mae))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(LineSeries::new(front, BLACK.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label("Pareto front");
    chart
        .configure_series_labels()
        .background_style(WHITE)
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// Runs the sweep with `estimate` (screen-space AO + blur, compared with the reference).
pub fn run(
    args: &EvalArgs,
    scene: &str,
    radius: f32,
    matched: &AoParams,
    estimate: &dyn Fn(&AoParams) -> Result<Estimate, CliError>,
) -> Result<(), CliError> {
    let mut records = Vec::new();
    for (name, estimator, preset) in [
        ("seed", Estimator::Seed, Preset::Seed),
        ("horizon", Estimator::HorizonIntegral, Preset::Horizon),
        ("bitmask", Estimator::VisibilityBitmask, Preset::Default),
    ] {
        for directions in [4u32, 8, 16] {
            for steps in [8u32, 16, 32] {
                let params = AoParams {
                    estimator,
                    directions,
                    steps,
                    radius: matched.radius,
                    max_radius_px: matched.max_radius_px,
                    ..preset.params()
                };
                // Median of three timings: single runs on a shared machine are noisy, and the
                // Pareto front depends on the ordering by time (the metrics are deterministic).
                let mut times = Vec::with_capacity(3);
                let mut metrics = ErrorMetrics::default();
                for _ in 0..3 {
                    let result = estimate(&params)?;
                    metrics = result.metrics;
                    times.push(result.ms);
                }
                times.sort_by(f64::total_cmp);
                let ms = times[1];
                records.push(SweepRecord {
                    estimator: name,
                    directions,
                    steps,
                    metrics,
                    ms,
                    pareto: false,
                });
            }
        }
    }
    mark_pareto(&mut records);
    say!(
        "{:<8} {:>4} {:>5} {:>8} {:>8} {:>8} {:>7} {:>9}  pareto",
        "estim.",
        "dirs",
        "steps",
        "MAE",
        "RMSE",
        "bias",
        "SSIM",
        "ms"
    );
    for r in &records {
        say!(
            "{:<8} {:>4} {:>5} {:>8.4} {:>8.4} {:>+8.4} {:>7.4} {:>9.2}  {}",
            r.estimator,
            r.directions,
            r.steps,
            r.metrics.mae,
            r.metrics.rmse,
            r.metrics.bias,
            r.metrics.ssim,
            r.ms,
            if r.pareto { "*" } else { "" }
        );
    }
    if let Some(path) = &args.plot {
        plot(path, &records, &format!("{scene}: error against cost (R = {radius})"))
            .map_err(|message| CliError::Parameter(format!("cannot write plot {}: {message}", path.display())))?;
        crate::output::wrote(path);
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "schema": "ssrao-sweep/1",
            "scene": scene,
            "radius_world": radius,
            "samples": args.samples,
            "records": records.iter().map(|r| serde_json::json!({
                "estimator": r.estimator,
                "directions": r.directions,
                "steps": r.steps,
                "mae": r.metrics.mae,
                "rmse": r.metrics.rmse,
                "bias": r.metrics.bias,
                "ssim": r.metrics.ssim,
                "pixels": r.metrics.pixels,
                "ms": r.ms,
                "pareto": r.pareto,
            })).collect::<Vec<_>>(),
        });
        crate::output::write_json(path, &json)?;
    }
    Ok(())
}
