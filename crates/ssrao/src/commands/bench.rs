//! `ssrao bench`: the passes over a matrix of scenes x presets x AO resolutions x image sizes x
//! backends, with
//! the median and spread of repeated runs, taps per pixel, taps/s and peak memory, as a table
//! and as JSON. The CPU backend times the reference AO kernel; the GPU backend times every pass
//! (G-buffer, AO, blur, composite) with timestamp queries.

use crate::args::{Backend, SceneArgs};
use crate::common::{load_scene, CliError};
use crate::output::say;
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use ssrao_core::{AoKernel, AoParams, Preset, Projection, Resolution};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `ssrao bench`.
#[derive(Debug, Clone, Parser)]
pub struct BenchArgs {
    /// Loader options for file scenes (the positional file and --scene are ignored: see --scenes).
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Scenes: built-in names or files.
    #[arg(help_heading = "Benchmark", long, value_delimiter = ',', default_values = ["default", "sphere-on-plane", "room"])]
    pub scenes: Vec<String>,
    /// Presets.
    #[arg(help_heading = "Benchmark", long, value_delimiter = ',', default_values = ["fast", "seed", "default", "high"])]
    pub presets: Vec<String>,
    /// AO resolutions: full, half (the `resolution` knob), each with every preset.
    #[arg(help_heading = "Benchmark", long, value_delimiter = ',', default_values = ["full"])]
    pub resolutions: Vec<String>,
    /// Image sizes, WIDTHxHEIGHT.
    #[arg(help_heading = "Benchmark", long, value_delimiter = ',', default_values_t = ["1280x720".to_string(), "1920x1080".to_string()])]
    pub sizes: Vec<String>,
    /// Runs per configuration (median and spread reported).
    #[arg(help_heading = "Benchmark", long, default_value_t = 5)]
    pub repeats: usize,
    /// Backends: cpu (the reference kernel, AO pass only) and gpu (every pass, GPU timestamps).
    /// Without an adapter the gpu rows are skipped with a notice.
    #[arg(help_heading = "Benchmark", long, value_enum, value_delimiter = ',', default_values_t = [Backend::Cpu, Backend::Gpu])]
    pub backends: Vec<Backend>,
    /// A matrix that runs in seconds (CI): default and room, fast and default, 160x90, one run.
    #[arg(help_heading = "Benchmark", long)]
    pub tiny: bool,
    /// Write the records as JSON to this file ("-" for standard output, the report then going to
    /// standard error).
    #[arg(help_heading = "Benchmark", long)]
    pub json: Option<PathBuf>,
}

/// One measured configuration.
#[derive(Debug, Clone)]
pub struct BenchRecord {
    /// Scene name or file.
    pub scene: String,
    /// Preset name.
    pub preset: String,
    /// The AO resolution: full or half.
    pub resolution: &'static str,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Backend ("cpu" or "gpu").
    pub backend: &'static str,
    /// Pass ("gbuffer", "ao", "blur", "composite"; "frame" = all four, by wall clock, where the
    /// GPU has no timestamps).
    pub pass: &'static str,
    /// Median AO time, ms.
    pub median_ms: f64,
    /// Fastest run, ms.
    pub min_ms: f64,
    /// Slowest run, ms.
    pub max_ms: f64,
    /// Taps per covered pixel (AO pass only).
    pub taps_per_pixel: Option<f64>,
    /// Taps per second at the median (AO pass only).
    pub taps_per_second: Option<f64>,
    /// Peak resident memory of the process so far, bytes (0 where unknown).
    pub peak_memory_bytes: u64,
}

impl BenchRecord {
    /// JSON object of the record.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "scene": self.scene,
            "preset": self.preset,
            "resolution": self.resolution,
            "width": self.width,
            "height": self.height,
            "backend": self.backend,
            "pass": self.pass,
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
    crate::output::reserve_stdout_for(args.json.as_deref());
    let scene_files: Vec<&std::path::Path> = args
        .scenes
        .iter()
        .map(std::path::Path::new)
        .filter(|path| path.is_file())
        .collect();
    crate::output::check_outputs(&args.json.as_deref().into_iter().collect::<Vec<_>>(), &scene_files)?;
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
    let resolutions = args
        .resolutions
        .iter()
        .map(|name| match name.as_str() {
            "full" => Ok(("full", Resolution::Full)),
            "half" => Ok(("half", Resolution::Half)),
            _ => Err(CliError::Parameter(format!("resolution '{name}' is not full or half"))),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut gpu = None;
    if args.backends.contains(&Backend::Gpu) {
        match ssrao_wgpu::GpuContext::new() {
            Ok(ctx) => {
                eprintln!("bench: gpu backend on {}", ctx.describe());
                gpu = Some(ssrao_wgpu::Renderer::new(ctx));
            }
            Err(e) => eprintln!("bench: {e}; skipping the gpu backend"),
        }
    }
    let run_cpu = args.backends.contains(&Backend::Cpu);
    let backends = run_cpu as u64 + gpu.is_some() as u64;
    let total = (scenes.len() * presets.len() * resolutions.len() * sizes.len()) as u64 * backends;
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template("bench [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut records = Vec::new();
    // One kernel for every CPU run: as a real-time caller, it keeps the tap tables between frames.
    let mut kernel = AoKernel::new();
    for scene_name in &scenes {
        let mut scene_args = args.scene.clone();
        if std::path::Path::new(scene_name).exists() {
            scene_args.file = Some(scene_name.into());
        } else {
            scene_args.file = None;
            scene_args.scene = scene_name.clone();
        }
        let scene = load_scene(&scene_args)?;
        let tracer = run_cpu.then(|| ssrao_trace::Tracer::new(&scene));
        let scene_gpu = match &gpu {
            Some(renderer) => Some(renderer.upload(&scene)?),
            None => None,
        };
        let (_, bounding_radius) = scene.framing_sphere().unwrap_or_default();
        for &(width, height) in &sizes {
            let camera = scene
                .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, width, height)
                .ok_or_else(|| CliError::Parameter(format!("scene '{scene_name}' is empty")))?;
            let gbuffer = tracer.as_ref().map(|t| ssrao_trace::render_gbuffer_with(t, &camera));
            for (&preset, &(resolution_name, resolution)) in presets
                .iter()
                .flat_map(|preset| resolutions.iter().map(move |resolution| (preset, resolution)))
            {
                let params = AoParams {
                    resolution,
                    ..preset.params()
                };
                let record = |backend, pass, times: &mut Vec<f64>, taps: Option<(u64, f64)>| {
                    times.sort_by(f64::total_cmp);
                    let median = times[times.len() / 2];
                    BenchRecord {
                        scene: scene_name.clone(),
                        preset: preset.to_string(),
                        resolution: resolution_name,
                        width,
                        height,
                        backend,
                        pass,
                        median_ms: median,
                        min_ms: times[0],
                        max_ms: times[times.len() - 1],
                        taps_per_pixel: taps.map(|(taps, covered)| taps as f64 / covered),
                        taps_per_second: taps.map(|(taps, _)| taps as f64 / (median / 1e3).max(1e-12)),
                        peak_memory_bytes: peak_memory(),
                    }
                };
                let mut cpu_taps = None;
                if let Some(gbuffer) = &gbuffer {
                    bar.set_message(format!("cpu {scene_name} {preset} {resolution_name} {width}x{height}"));
                    let covered = gbuffer.covered_count().max(1) as f64;
                    let mut times = Vec::with_capacity(repeats);
                    let mut taps = 0;
                    for _ in 0..repeats {
                        let t = Instant::now();
                        let (_, stats) = kernel.compute(gbuffer, &camera, bounding_radius, &params)?;
                        times.push(t.elapsed().as_secs_f64() * 1e3);
                        taps = stats.taps;
                    }
                    cpu_taps = Some((taps, covered));
                    records.push(record("cpu", "ao", &mut times, cpu_taps));
                    bar.inc(1);
                }
                if let (Some(renderer), Some(scene_gpu)) = (gpu.as_mut(), scene_gpu.as_ref()) {
                    bar.set_message(format!("gpu {scene_name} {preset} {resolution_name} {width}x{height}"));
                    let options = ssrao_wgpu::RenderOptions {
                        params,
                        blur: ssrao_core::BlurParams::for_estimator(params.estimator)
                            .scaled(params.clamp_scale_for(height)),
                        ..Default::default()
                    };
                    let source = ssrao_wgpu::FrameSource::Scene(scene_gpu);
                    // One frame to compile pipelines and allocate targets, not measured.
                    renderer.render(source, &camera, bounding_radius, &options)?;
                    let mut passes: [Vec<f64>; 4] = Default::default();
                    let mut frame = Vec::new();
                    for _ in 0..repeats {
                        let t = Instant::now();
                        let timings = renderer.render(source, &camera, bounding_radius, &options)?;
                        frame.push(t.elapsed().as_secs_f64() * 1e3);
                        if let Some(t) = timings {
                            for (list, value) in
                                passes
                                    .iter_mut()
                                    .zip([t.gbuffer_ms.unwrap_or(0.0), t.ao_ms, t.blur_ms, t.composite_ms])
                            {
                                list.push(value);
                            }
                        }
                    }
                    if passes[0].is_empty() {
                        records.push(record("gpu", "frame", &mut frame, None));
                    } else {
                        for (name, list) in ["gbuffer", "ao", "blur", "composite"]
                            .into_iter()
                            .zip(passes.iter_mut())
                        {
                            // Taps are the kernel's, counted by the CPU run of the same frame.
                            let taps = if name == "ao" { cpu_taps } else { None };
                            records.push(record("gpu", name, list, taps));
                        }
                    }
                    bar.inc(1);
                }
            }
        }
    }
    bar.finish_and_clear();
    say!(
        "{:<24} {:<8} {:<4} {:>10} {:<4} {:<10} {:>10} {:>16} {:>11} {:>10} {:>10}",
        "scene",
        "preset",
        "res",
        "size",
        "on",
        "pass",
        "median ms",
        "min-max ms",
        "taps/pixel",
        "G taps/s",
        "peak MiB"
    );
    let optional =
        |v: Option<f64>, scale: f64, digits: usize| v.map_or("-".to_string(), |v| format!("{:.digits$}", v * scale));
    for r in &records {
        say!(
            "{:<24} {:<8} {:<4} {:>10} {:<4} {:<10} {:>10.3} {:>16} {:>11} {:>10} {:>10.1}",
            r.scene,
            r.preset,
            r.resolution,
            format!("{}x{}", r.width, r.height),
            r.backend,
            r.pass,
            r.median_ms,
            format!("{:.3}-{:.3}", r.min_ms, r.max_ms),
            optional(r.taps_per_pixel, 1.0, 1),
            optional(r.taps_per_second, 1e-9, 3),
            r.peak_memory_bytes as f64 / (1024.0 * 1024.0)
        );
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "schema": "ssrao-bench/3",
            "threads": rayon::current_num_threads(),
            "records": records.iter().map(BenchRecord::to_json).collect::<Vec<_>>(),
        });
        crate::output::write_json(path, &json)?;
    }
    Ok(())
}
