//! `ssrao render`: G-buffer by ray casting, AO, blur, shading, output.

use crate::cli::{Pass, RenderArgs};
use crate::output::{write_all, ImageData, OutputImage, WriteError};
use ssrao_core::{blur_ao, composite, compute_ao_with_stats, AoError, BlurParams, Camera, GBuffer, Projection};
use ssrao_scene::{builtin, look_at, Scene, ViewHint};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Everything `render` can fail with.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No such built-in scene.
    #[error("unknown scene '{0}' (built-in scenes: {list})", list = builtin::NAMES.join(", "))]
    UnknownScene(String),
    /// The scene has nothing in it.
    #[error("scene '{0}' is empty")]
    EmptyScene(String),
    /// Invalid camera.
    #[error("invalid camera: {0}")]
    Camera(String),
    /// Invalid AO parameters.
    #[error("{0}")]
    Ao(#[from] AoError),
    /// Output failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Builds the camera from flags, or from the scene's own view.
pub fn make_camera(args: &RenderArgs, scene: &Scene) -> Result<Camera, RenderError> {
    let (center, radius) = scene
        .bounding_sphere()
        .ok_or_else(|| RenderError::EmptyScene(scene.name.clone()))?;
    if !(args.fov.is_finite() && args.fov > 0.5 && args.fov < 179.0) {
        return Err(RenderError::Camera(format!(
            "--fov must be in (0.5, 179) degrees, got {}",
            args.fov
        )));
    }
    let projection = if args.ortho {
        Projection::Orthographic { half_height: radius }
    } else {
        Projection::Perspective { fov_y_deg: args.fov }
    };
    let (w, h) = (args.width, args.height);
    let camera = match (args.eye, args.target, scene.view) {
        (Some(eye), target, _) => look_at(eye, target.unwrap_or(center), args.up, center, radius, projection, w, h),
        (None, Some(target), ViewHint::LookAt { eye, up, .. }) => {
            look_at(eye, target, up, center, radius, projection, w, h)
        }
        (None, Some(target), ViewHint::Framing { direction, up }) => {
            let mut camera = Camera::framing(target, radius, direction, up, projection, w, h);
            camera.far += center.distance(target);
            camera
        }
        (None, None, _) => scene
            .default_camera(projection, w, h)
            .ok_or_else(|| RenderError::EmptyScene(scene.name.clone()))?,
    };
    let forward = camera.target - camera.eye;
    if forward.length() < 1e-6 {
        return Err(RenderError::Camera("--eye and --target coincide".into()));
    }
    if forward.normalize().cross(camera.up.normalize_or_zero()).length() < 1e-4 {
        return Err(RenderError::Camera("--up is parallel to the view direction".into()));
    }
    Ok(camera)
}

fn pass_path(output: &Path, pass: &str, exr: bool) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "ssrao".into());
    let ext = if exr { "exr" } else { "png" };
    output.with_file_name(format!("{stem}-{pass}.{ext}"))
}

/// Depth as grey, near = white, over the covered depth range; background black.
fn depth_image(gb: &GBuffer) -> Vec<f32> {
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
pub fn run(args: &RenderArgs) -> Result<(), RenderError> {
    let params = args.ao_params();
    params.validate().map_err(AoError::from)?;
    let scene = builtin::builtin(&args.scene).ok_or_else(|| RenderError::UnknownScene(args.scene.clone()))?;
    let camera = make_camera(args, &scene)?;
    let (_, bounding_radius) = scene
        .bounding_sphere()
        .ok_or_else(|| RenderError::EmptyScene(scene.name.clone()))?;
    println!(
        "ssrao render: scene '{}' ({} primitives, bounding radius {:.4}), {}x{}, {:?}",
        scene.name,
        scene.primitive_count(),
        bounding_radius,
        camera.width,
        camera.height,
        camera.projection
    );
    println!(
        "  camera eye {:?} target {:?} up {:?} near {:.4} far {:.4}",
        camera.eye, camera.target, camera.up, camera.near, camera.far
    );
    println!("  preset {} -> {:?}", args.preset, params);

    let t = Instant::now();
    let mut gbuffer = ssrao_trace::render_gbuffer(&scene, &camera);
    if args.depth_only {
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

    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    println!(
        "  timings: gbuffer {:.1} ms, ao {:.1} ms ({} taps, {} visible, {:.2} G taps/s), blur {:.1} ms, shading {:.1} ms, write {:.1} ms",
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
