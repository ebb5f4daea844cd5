//! `ssrao render`: G-buffer by ray casting, AO, blur, shading, output.

use crate::cli::{Pass, RenderArgs};
use crate::common::{describe, load_scene, make_camera, ms, CliError};
use crate::output::{write_all, ImageData, OutputImage};
use ssrao_core::{blur_ao, composite, compute_ao_with_stats, AoError, BlurParams, GBuffer};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn pass_path(output: &Path, pass: &str, exr: bool) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "ssrao".into());
    let ext = if exr { "exr" } else { "png" };
    output.with_file_name(format!("{stem}-{pass}.{ext}"))
}

/// Depth as grey, near = white, over the covered depth range; background black.
pub fn depth_image(gb: &GBuffer) -> Vec<f32> {
    let (lo, hi) = gb
        .depth
        .iter()
        .filter(|d| d.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &d| {
            (lo.min(d), hi.max(d))
        });
    let span = (hi - lo).max(1e-12);
    gb.depth
        .iter()
        .map(|&d| {
            if d.is_finite() {
                1.0 - 0.9 * (d - lo) / span
            } else {
                0.0
            }
        })
        .collect()
}

/// Runs `ssrao render`.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    let params = args.ao.ao_params();
    params.validate().map_err(AoError::from)?;
    let t = Instant::now();
    let scene = load_scene(&args.scene)?;
    let t_load = t.elapsed();
    let camera = make_camera(&args.view, &scene)?;
    let (_, bounding_radius) = scene.bounding_sphere().unwrap_or_default();
    println!("ssrao render: {}", describe(&scene, &camera));
    println!("  preset {} -> {:?}", args.ao.preset, params);

    let t = Instant::now();
    let tracer = ssrao_trace::Tracer::new(&scene);
    let t_bvh = t.elapsed();
    let t = Instant::now();
    let mut gbuffer = ssrao_trace::render_gbuffer_with(&tracer, &camera);
    if args.ao.depth_only {
        gbuffer = gbuffer.without_positions();
    }
    let t_gbuffer = t.elapsed();

    let t = Instant::now();
    let (ao, stats) = compute_ao_with_stats(&gbuffer, &camera, bounding_radius, &params)?;
    let t_ao = t.elapsed();

    let t = Instant::now();
    let blur = BlurParams {
        radius: args.blur_radius,
        ..BlurParams::default()
    };
    let ao = blur_ao(&ao, &gbuffer, &blur);
    let t_blur = t.elapsed();

    let t = Instant::now();
    let (w, h) = (camera.width, camera.height);
    let background = [1.0, 1.0, 1.0];
    let mut images = Vec::new();
    let wants = |p: Pass| args.pass == p || args.pass == Pass::All;
    let path_for = |name: &str| {
        if args.pass == Pass::All {
            pass_path(&args.output, name, args.exr)
        } else {
            args.output.clone()
        }
    };
    if wants(Pass::Ao) {
        images.push(OutputImage {
            path: path_for("ao"),
            width: w,
            height: h,
            data: ImageData::Grey(ao.data.clone()),
        });
    }
    if wants(Pass::Shaded) {
        let rgb = composite(&gbuffer, &ao, &camera, args.shading, background);
        images.push(OutputImage {
            path: path_for("shaded"),
            width: w,
            height: h,
            data: ImageData::Rgb(rgb),
        });
    }
    if wants(Pass::Depth) {
        images.push(OutputImage {
            path: path_for("depth"),
            width: w,
            height: h,
            data: ImageData::Grey(depth_image(&gbuffer)),
        });
    }
    if wants(Pass::Normal) {
        let rgb = gbuffer
            .normal
            .iter()
            .map(|n| {
                if *n == glam::Vec3::ZERO {
                    [0.0; 3]
                } else {
                    (*n * 0.5 + 0.5).to_array()
                }
            })
            .collect();
        images.push(OutputImage {
            path: path_for("normal"),
            width: w,
            height: h,
            data: ImageData::DisplayRgb(rgb),
        });
    }
    let t_shade = t.elapsed();

    let t = Instant::now();
    write_all(&images, args.exr)?;
    let t_write = t.elapsed();

    println!(
        "  timings: load {:.1} ms, bvh {:.1} ms, gbuffer {:.1} ms, ao {:.1} ms ({} taps, {} visible, {:.2} G taps/s), blur {:.1} ms, shading {:.1} ms, write {:.1} ms",
        ms(t_load),
        ms(t_bvh),
        ms(t_gbuffer),
        ms(t_ao),
        stats.taps,
        stats.visible_samples,
        stats.taps as f64 / t_ao.as_secs_f64().max(1e-9) / 1e9,
        ms(t_blur),
        ms(t_shade),
        ms(t_write)
    );
    for image in &images {
        println!("  wrote {}", image.path.display());
    }
    Ok(())
}
