//! `ssrao bench`: the AO kernel over a matrix of scenes x presets x image sizes (CPU backend),
//! with the median and spread of repeated runs, taps per pixel, taps/s and peak memory, as a
//! table and as JSON.

use crate::cli::BenchArgs;
use crate::common::{load_scene, CliError};
use indicatif::{ProgressBar, ProgressStyle};
use ssrao_core::{compute_ao_with_stats, Preset, Projection};
use std::time::Instant;

/// One measured configuration.
#[derive(Debug, Clone)]
pub struct BenchRecord {
    /// Scene name or file.
    pub scene: String,
    /// Preset name.
    pub preset: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Backend ("cpu").
    pub backend: &'static str,
    /// Median AO time, ms.
    pub median_ms: f64,
    /// Fastest run, ms.
    pub min_ms: f64,
    /// Slowest run, ms.
    pub max_ms: f64,
    /// Taps per covered pixel.
    pub taps_per_pixel: f64,
    /// Taps per second at the median.
    pub taps_per_second: f64,
    /// Peak resident memory of the process so far, bytes (0 where unknown).
    pub peak_memory_bytes: u64,
}

impl BenchRecord {
    /// JSON object of the record.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "scene": self.scene,
            "preset": self.preset,
            "width": self.width,
            "height": self.height,
            "backend": self.backend,
            "pass": "ao",
            "median_ms": self.median_ms,
            "min_ms": self.min_ms,
            "max_ms": self.max_ms,
            "taps_per_pixel": self.taps_per_pixel,
            "taps_per_second": self.taps_per_second,
            "peak_memory_bytes": self.peak_memory_bytes,
        })
    }
}

/// Peak resident set size from /proc (Linux); 0 elsewhere.
fn peak_memory() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM:")).map(|l| l.to_string()))
        .and_then(|l| l.split_whitespace().nth(1).and_then(|kb| kb.parse::<u64>().ok()))
        .map_or(0, |kb| kb * 1024)
}

fn parse_size(text: &str) -> Result<(u32, u32), CliError> {
    let (w, h) = text
        .split_once('x')
        .ok_or_else(|| CliError::Parameter(format!("size '{text}' is not WIDTHxHEIGHT")))?;
    let parse = |v: &str| v.parse::<u32>().ok().filter(|&v| (1..=16384).contains(&v));
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(CliError::Parameter(format!(
            "size '{text}' is not WIDTHxHEIGHT with sides in 1..=16384"
        ))),
    }
}

/// Runs `ssrao bench`.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    let (scenes, presets, sizes, repeats) = if args.tiny {
        (
            vec!["default".to_string(), "room".to_string()],
            vec![Preset::Fast, Preset::Default],
            vec![(160, 90)],
            1,
        )
    } else {
        let presets = args
            .presets
            .iter()
            .map(|p| p.parse::<Preset>().map_err(CliError::Parameter))
            .collect::<Result<Vec<_>, _>>()?;
        let sizes = args
            .sizes
            .iter()
            .map(|s| parse_size(s))
            .collect::<Result<Vec<_>, _>>()?;
        (args.scenes.clone(), presets, sizes, args.repeats.max(1))
    };
    let total = (scenes.len() * presets.len() * sizes.len()) as u64;
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("bench [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut records = Vec::new();
    for scene_name in &scenes {
        let mut scene_args = args.scene.clone();
        if std::path::Path::new(scene_name).exists() {
            scene_args.file = Some(scene_name.into());
        } else {
            scene_args.file = None;
            scene_args.scene = scene_name.clone();
        }
        let scene = load_scene(&scene_args)?;
        let tracer = ssrao_trace::Tracer::new(&scene);
        let (_, bounding_radius) = scene.bounding_sphere().unwrap_or_default();
        for &(width, height) in &sizes {
            let camera = scene
                .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, width, height)
                .ok_or_else(|| CliError::Parameter(format!("scene '{scene_name}' is empty")))?;
            let gbuffer = ssrao_trace::render_gbuffer_with(&tracer, &camera);
            let covered = gbuffer.covered_count().max(1) as f64;
            for &preset in &presets {
                bar.set_message(format!("{scene_name} {preset} {width}x{height}"));
                let params = preset.params();
                let mut times = Vec::with_capacity(repeats);
                let mut taps = 0;
                for _ in 0..repeats {
                    let t = Instant::now();
                    let (_, stats) = compute_ao_with_stats(&gbuffer, &camera, bounding_radius, &params)?;
                    times.push(t.elapsed().as_secs_f64() * 1e3);
                    taps = stats.taps;
                }
                times.sort_by(f64::total_cmp);
                let median = times[times.len() / 2];
                records.push(BenchRecord {
                    scene: scene_name.clone(),
                    preset: preset.to_string(),
                    width,
                    height,
                    backend: "cpu",
                    median_ms: median,
                    min_ms: times[0],
                    max_ms: times[times.len() - 1],
                    taps_per_pixel: taps as f64 / covered,
                    taps_per_second: taps as f64 / (median / 1e3).max(1e-12),
                    peak_memory_bytes: peak_memory(),
                });
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    println!(
        "{:<24} {:<8} {:>10} {:>10} {:>16} {:>11} {:>12} {:>10}",
        "scene", "preset", "size", "median ms", "min-max ms", "taps/pixel", "G taps/s", "peak MiB"
    );
    for r in &records {
        println!(
            "{:<24} {:<8} {:>10} {:>10.2} {:>16} {:>11.1} {:>12.3} {:>10.1}",
            r.scene,
            r.preset,
            format!("{}x{}", r.width, r.height),
            r.median_ms,
            format!("{:.2}-{:.2}", r.min_ms, r.max_ms),
            r.taps_per_pixel,
            r.taps_per_second / 1e9,
            r.peak_memory_bytes as f64 / (1024.0 * 1024.0)
        );
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "schema": "ssrao-bench/1",
            "threads": rayon::current_num_threads(),
            "records": records.iter().map(BenchRecord::to_json).collect::<Vec<_>>(),
        });
        crate::output::write_json(path, &json)?;
    }
    Ok(())
}
