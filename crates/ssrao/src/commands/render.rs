//! `ssrao render`: G-buffer by ray casting, AO, blur, shading, output.

use crate::args::{AoArgs, Backend, FrameArgs, SceneArgs, ViewArgs};
use crate::common::{
    check_frame_memory, describe, gpu_renderer, load_scene, make_camera, ms, resolve_guard_band, CliError,
};
use crate::output::{check_outputs, report, write_all, FileFormat, ImageData, OutputImage};
use clap::{Parser, ValueEnum};
use ssrao_core::{blur_ao, box_downsample, composite, compute_ao_with_stats, AoError, BlurParams, Camera, GBuffer};
use ssrao_core::{Outline, ShadingMode};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `ssrao render`.
#[derive(Debug, Clone, Parser)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    #[command(flatten)]
    pub view: ViewArgs,
    #[command(flatten)]
    pub ao: AoArgs,
    #[command(flatten)]
    pub frame: FrameArgs,
    /// Shading: ao, flat, lambert, sh, sh:PROBE (grace-cathedral, st-peters, galileos-tomb,
    /// vine-street-kitchen, campus-sunset, funston-beach-sunset) [default: lambert; flat with
    /// --style qutemol].
    #[arg(help_heading = "Shading", long)]
    pub shading: Option<ShadingMode>,
    /// A figure style: plain, or qutemol (QuteMol's look for molecules: flat colour x AO with
    /// silhouette outlines; --shading and --no-outline still apply).
    #[arg(help_heading = "Shading", long, value_enum, default_value = "plain")]
    pub style: Style,
    /// Depth-aware silhouette outlines: a dark line on the near side of every step in depth
    /// larger than --outline-jump, and along the object's edge.
    #[arg(help_heading = "Shading", long, overrides_with = "no_outline")]
    pub outline: bool,
    /// No outlines (the default, but for --style qutemol).
    #[arg(help_heading = "Shading", long)]
    pub no_outline: bool,
    /// The outlines' width in pixels of the output image [default: 1 per 540 rows, at least 1;
    /// 1 per 270 rows with --style qutemol].
    #[arg(help_heading = "Shading", long, value_name = "PX", value_parser = clap::value_parser!(u32).range(1..=32))]
    pub outline_width: Option<u32>,
    /// The step in depth that draws a full outline, as a share of the scene's bounding-sphere
    /// diameter (steps of half of it start to draw) [default: 0.03, as ChimeraX; 0.01 with
    /// --style qutemol, which rings every atom in front of another].
    #[arg(help_heading = "Shading", long, value_name = "SHARE", value_parser = parse_outline_jump)]
    pub outline_jump: Option<f32>,
    /// Output image: PNG; 32-bit float OpenEXR with --exr or an .exr name; float32 NumPy arrays
    /// with an .npy name (float files hold the buffers: linear colour, linear view depth, signed
    /// view-space normals).
    #[arg(help_heading = "Output", long, short, default_value = "ssrao.png")]
    pub output: PathBuf,
    /// Which pass to write.
    #[arg(help_heading = "Output", long, value_enum, default_value = "shaded")]
    pub pass: Pass,
    /// Write 32-bit float OpenEXR instead of 8-bit PNG.
    #[arg(help_heading = "Output", long)]
    pub exr: bool,
    /// Where the passes run: gpu (wgpu: rasterised / impostor G-buffer, compute-shader AO), cpu
    /// (ray-cast G-buffer, the reference kernel), auto (a hardware GPU when one exists).
    #[arg(help_heading = "Performance", long, value_enum, default_value = "auto")]
    pub backend: Backend,
    /// Antialiasing for figures: render N x N samples per pixel and average them (AO and
    /// shading; depth and normal passes take the centre sample). Radii, clamp and steps scale
    /// with the frame, so the AO looks as at N = 1. The frame's sides must stay <= 16384.
    #[arg(help_heading = "Output", long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub supersample: u32,
    /// Background of the shaded image: white, black, an sRGB colour as #rrggbb, or transparent
    /// (a PNG or EXR with alpha: 0 off the scene, partial at supersampled edges).
    #[arg(help_heading = "Shading", long, default_value = "white", value_parser = parse_background)]
    pub background: Background,
    /// Print per-pass GPU times (median of 5 frames, from timestamp queries).
    #[arg(help_heading = "Performance", long)]
    pub timings: bool,
    /// The author's per-vertex variant: AO evaluated at mesh vertices and interpolated (GPU
    /// backend; impostors and volumes keep per-pixel AO).
    #[arg(help_heading = "AO", long)]
    pub per_vertex: bool,
}

impl RenderArgs {
    /// The arguments of a bare `ssrao`.
    pub fn defaults() -> RenderArgs {
        RenderArgs::parse_from(["render"])
    }

    /// The shading asked for, or the style's.
    pub fn shading(&self) -> ShadingMode {
        self.shading.unwrap_or(match self.style {
            Style::Plain => ShadingMode::Lambert,
            Style::Qutemol => ShadingMode::Flat,
        })
    }

    /// The outlines of an output `height` pixels high of a scene whose bounding sphere has
    /// `radius`, in output pixels ([`Outline::NONE`] when off).
    pub fn outline(&self, height: u32, radius: f32) -> Outline {
        let on = !self.no_outline && (self.outline || self.style == Style::Qutemol);
        if !on {
            return Outline::NONE;
        }
        let default = Outline::default_for(height, radius);
        let (width_px, jump) = match self.style {
            Style::Plain => (default.width_px, ssrao_core::outline::DEFAULT_OUTLINE_JUMP),
            Style::Qutemol => (Outline::default_for(height * 2, radius).width_px, QUTEMOL_OUTLINE_JUMP),
        };
        Outline {
            width_px: self.outline_width.unwrap_or(width_px),
            depth_jump: self.outline_jump.unwrap_or(jump) * 2.0 * radius,
        }
    }
}

/// `--style qutemol`'s depth jump, a share of the scene's diameter: small enough that an atom
/// in front of its neighbour is ringed (QuteMol's look), where the default marks only the
/// larger steps.
const QUTEMOL_OUTLINE_JUMP: f32 = 0.01;

/// `--style`: a figure's look.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Style {
    /// Lambert shading x AO, no outlines.
    Plain,
    /// QuteMol's look: flat colour x AO, silhouette outlines.
    Qutemol,
}

/// `--outline-jump`: a positive share, at most 1.
fn parse_outline_jump(text: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(share) if share > 0.0 && share <= 1.0 => Ok(share),
        _ => Err(format!(
            "expected a share of the scene's diameter in (0, 1], got '{text}'"
        )),
    }
}

/// Which image `render` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Pass {
    /// Ambient accessibility (1 = open, white).
    Ao,
    /// Shaded colour x AO.
    Shaded,
    /// Linear depth: near = white (PNG), or the view depth itself, 0 for background (EXR).
    Depth,
    /// View-space normals: as RGB `n * 0.5 + 0.5` (PNG), or signed (EXR).
    Normal,
    /// All four, as FILE-ao.png, FILE-shaded.png, FILE-depth.png, FILE-normal.png.
    All,
}

/// The background of `render`'s shaded image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Background {
    /// This colour, linear RGB.
    Color([f32; 3]),
    /// None: the image gets an alpha channel.
    Transparent,
}

impl Background {
    /// The colour the composite is given: black for a transparent background, whose colour then
    /// counts for nothing (the alpha divides it out).
    pub fn color(self) -> [f32; 3] {
        match self {
            Background::Color(color) => color,
            Background::Transparent => [0.0; 3],
        }
    }
}

/// `--background`: white, black, transparent or #rrggbb (sRGB).
fn parse_background(text: &str) -> Result<Background, String> {
    match text.to_ascii_lowercase().as_str() {
        "white" => return Ok(Background::Color([1.0; 3])),
        "black" => return Ok(Background::Color([0.0; 3])),
        "transparent" | "none" => return Ok(Background::Transparent),
        _ => {}
    }
    let hex = text.strip_prefix('#').filter(|hex| hex.len() == 6 && hex.is_ascii());
    let channel = |i: usize| hex.and_then(|hex| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).ok());
    match (channel(0), channel(1), channel(2)) {
        (Some(r), Some(g), Some(b)) => Ok(Background::Color(
            [r, g, b].map(|c| ssrao_core::shading::srgb_to_linear(c as f32 / 255.0)),
        )),
        _ => Err(format!("'{text}' is not white, black, transparent or #rrggbb")),
    }
}

/// Largest side of a rendered frame (as for --width and --height).
const MAX_FRAME_SIDE: u64 = 16384;

/// The file a pass is written to: `-o` itself, or with `--pass all` its name with the pass's
/// (`fig.png` -> `fig-ao.png`).
fn pass_output(args: &RenderArgs, pass: &str, format: FileFormat) -> PathBuf {
    if args.pass == Pass::All {
        pass_path(&args.output, pass, format)
    } else {
        args.output.clone()
    }
}

/// Every file the command writes.
fn output_paths(args: &RenderArgs, format: FileFormat) -> Vec<PathBuf> {
    match args.pass {
        Pass::All => ["ao", "shaded", "depth", "normal"]
            .map(|pass| pass_output(args, pass, format))
            .to_vec(),
        _ => vec![args.output.clone()],
    }
}

fn pass_path(output: &Path, pass: &str, format: FileFormat) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "ssrao".into());
    output.with_file_name(format!("{stem}-{pass}.{}", format.extension()))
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

/// Normals as display colours `n / 2 + 1/2`; background black.
pub fn normal_image(gb: &GBuffer) -> Vec<[f32; 3]> {
    gb.normal
        .iter()
        .enumerate()
        .map(|(i, n)| {
            if !gb.is_covered(i) {
                [0.0; 3]
            } else {
                (*n * 0.5 + 0.5).to_array()
            }
        })
        .collect()
}

/// Whether `--backend auto` gives a frame `side` pixels on its longer side to the CPU because the
/// GPU's textures reach only `max_texture_side` (a big supersampled figure on an adapter that
/// allows 8192); `--backend gpu` reports it instead, and the per-vertex variant has no CPU twin.
fn cpu_for_oversized_frame(backend: Backend, per_vertex: bool, side: u32, max_texture_side: u32) -> bool {
    backend == Backend::Auto && !per_vertex && side > max_texture_side
}

/// Runs `ssrao render`.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    let format = FileFormat::of(&args.output, args.exr).map_err(CliError::Parameter)?;
    let outputs = output_paths(args, format);
    check_outputs(
        &outputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
        &args.scene.inputs(),
    )?;
    let preset_params = args.ao.ao_params();
    let params = crate::common::honour_world_radius(&args.ao, preset_params);
    params.validate().map_err(AoError::from)?;
    let factor = args.supersample.max(1);
    let (fine_width, fine_height) = (
        args.view.width as u64 * factor as u64,
        args.view.height as u64 * factor as u64,
    );
    if fine_width.max(fine_height) > MAX_FRAME_SIDE {
        return Err(CliError::Parameter(format!(
            "--supersample {factor} at {}x{} needs a {fine_width}x{fine_height} frame; its sides \
                must be at most {MAX_FRAME_SIDE}",
            args.view.width, args.view.height
        )));
    }
    let t = Instant::now();
    let scene = load_scene(&args.scene)?;
    let t_load = t.elapsed();
    let camera = make_camera(&args.view, &scene)?;
    let (_, bounding_radius) = scene.framing_sphere().unwrap_or_default();
    report!("ssrao render: {}", describe(&scene, &camera));
    report!("  {}", crate::common::describe_params(args.ao.preset, &params));

    let background = args.background.color();
    // The blur radius counts pixels of the reference frame, as the clamp does.
    let blur = args
        .frame
        .blur(params.estimator)
        .map_err(CliError::Parameter)?
        .scaled(params.clamp_scale_for(camera.height) * factor as f32);
    let renderer = gpu_renderer(args.backend, args.per_vertex)?;
    if args.per_vertex && renderer.is_none() {
        return Err(CliError::Parameter(
            "--per-vertex needs the GPU backend (no adapter, or --backend cpu)".into(),
        ));
    }
    // The frame rendered: the output's, `factor` times larger on each side (the same view and
    // pixel rays subdivided), with every pixel length scaled to match.
    let (render_camera, render_params) = if factor > 1 {
        let fine = Camera {
            width: camera.width * factor,
            height: camera.height * factor,
            ..camera
        };
        report!(
            "  supersample {factor}x{factor}: rendered at {}x{}",
            fine.width,
            fine.height
        );
        (fine, params.for_supersampling(camera.height, factor))
    } else {
        (camera, params)
    };
    // Rendered with a guard band (chosen in output pixels), then cut back to the frame.
    // The guard band of the preset's clamp (a lifted clamp would take the frame's quarter), as
    // `eval` chooses it.
    let guard = resolve_guard_band(
        args.frame.guard_band,
        preset_params.max_radius_px_for(camera.height),
        camera.width,
        camera.height,
    )? * factor;
    let guarded_camera = render_camera.with_guard_band(guard);
    check_frame_memory(guarded_camera.width as u64 * guarded_camera.height as u64)?;
    let renderer = renderer.filter(|renderer| {
        let max = renderer.ctx.device.limits().max_texture_dimension_2d;
        let side = guarded_camera.width.max(guarded_camera.height);
        let to_cpu = cpu_for_oversized_frame(args.backend, args.per_vertex, side, max);
        if to_cpu {
            report!(
                "  the GPU's textures reach {max} pixels a side and this frame needs {}x{}: rendering on the CPU",
                guarded_camera.width,
                guarded_camera.height
            );
        }
        !to_cpu
    });
    let guarded_params = render_params.for_guard_band(&render_camera, &guarded_camera);
    if guard > 0 {
        report!("  guard band {guard} px");
    }
    // Outlines chosen in output pixels, drawn in the frame rendered.
    let outline = args.outline(camera.height, bounding_radius).scaled(factor);
    let wants = |p: Pass| args.pass == p || args.pass == Pass::All;
    let (gbuffer, ao, colors) = match renderer {
        Some(renderer) => render_gpu(
            args,
            renderer,
            &scene,
            &guarded_camera,
            bounding_radius,
            &guarded_params,
            blur,
            background,
            &outline,
        )?,
        None => {
            let (gbuffer, ao) = render_cpu(args, &scene, &guarded_camera, bounding_radius, &guarded_params, blur)?;
            // Composited with the guard band, as on the GPU: outlines see past the frame's edge.
            let colors = wants(Pass::Shaded)
                .then(|| composite(&gbuffer, &ao, &guarded_camera, args.shading(), background, &outline));
            (gbuffer, ao, colors)
        }
    };
    let (gbuffer, ao, colors) = if guard > 0 {
        let (w, h) = (render_camera.width, render_camera.height);
        (
            gbuffer.crop(guard, guard, w, h),
            ao.crop(guard, guard, w, h),
            colors.map(|colors| ssrao_core::crop_window(&colors, guarded_camera.width, guard, guard, w, h)),
        )
    } else {
        (gbuffer, ao, colors)
    };
    if let Some(line) = crate::common::world_radius_notice(&args.ao, &gbuffer, &camera, &params) {
        report!("{line}");
    }

    let t = Instant::now();
    let shaded = colors.filter(|_| wants(Pass::Shaded));
    // A transparent background's alpha: the scene's coverage, averaged like the colours.
    let transparent = args.background == Background::Transparent;
    let coverage: Option<Vec<f32>> = (transparent && shaded.is_some()).then(|| {
        (0..gbuffer.len())
            .map(|i| if gbuffer.is_covered(i) { 1.0 } else { 0.0 })
            .collect()
    });
    // Back to the output size: AO, colours and coverage averaged (linear values), data passes
    // sampled.
    let (gbuffer, ao, shaded, coverage) = if factor > 1 {
        let reduce_rgb = |rgb: Vec<[f32; 3]>| -> Vec<[f32; 3]> {
            box_downsample(rgb.as_flattened(), 3, render_camera.width as usize, factor as usize)
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect()
        };
        (
            gbuffer.subsample(factor),
            ao.box_downsample(factor),
            shaded.map(reduce_rgb),
            coverage.map(|alpha| box_downsample(&alpha, 1, render_camera.width as usize, factor as usize)),
        )
    } else {
        (gbuffer, ao, shaded, coverage)
    };
    let (w, h) = (camera.width, camera.height);
    let mut images = Vec::new();
    let path_for = |name: &str| pass_output(args, name, format);
    if wants(Pass::Ao) {
        images.push(OutputImage {
            path: path_for("ao"),
            width: w,
            height: h,
            data: ImageData::Grey(ao.data.clone()),
        });
    }
    if let Some(rgb) = shaded {
        let data = match coverage {
            // Composited over black, so the colour is premultiplied by the coverage: divided
            // back out for straight alpha.
            Some(alpha) => ImageData::Rgba(
                rgb.iter()
                    .zip(&alpha)
                    .map(|(c, &a)| {
                        let straight = if a > 0.0 { c.map(|x| x / a) } else { [0.0; 3] };
                        [straight[0], straight[1], straight[2], a]
                    })
                    .collect(),
            ),
            None => ImageData::Rgb(rgb),
        };
        images.push(OutputImage {
            path: path_for("shaded"),
            width: w,
            height: h,
            data,
        });
    }
    // Float files hold the buffers themselves (linear view depth, 0 for background; signed
    // view-space normals), which `ssrao ao` reads back; 8-bit files a picture of them.
    if wants(Pass::Depth) {
        let depth = if format.is_float() {
            gbuffer
                .depth
                .iter()
                .map(|&d| if d.is_finite() { d } else { 0.0 })
                .collect()
        } else {
            depth_image(&gbuffer)
        };
        images.push(OutputImage {
            path: path_for("depth"),
            width: w,
            height: h,
            data: ImageData::Grey(depth),
        });
    }
    if wants(Pass::Normal) {
        let rgb = if format.is_float() {
            gbuffer.normal.iter().map(|n| n.to_array()).collect()
        } else {
            normal_image(&gbuffer)
        };
        images.push(OutputImage {
            path: path_for("normal"),
            width: w,
            height: h,
            data: ImageData::DisplayRgb(rgb),
        });
    }
    let t_shade = t.elapsed();

    let t = Instant::now();
    write_all(&images, format)?;
    let t_write = t.elapsed();

    report!(
        "  load {:.1} ms, shading {:.1} ms, write {:.1} ms",
        ms(t_load),
        ms(t_shade),
        ms(t_write)
    );
    for image in &images {
        crate::output::wrote(&image.path);
    }
    Ok(())
}

/// The CPU backend: ray-cast G-buffer, reference kernel, CPU blur.
fn render_cpu(
    args: &RenderArgs,
    scene: &ssrao_scene::Scene,
    camera: &ssrao_core::Camera,
    bounding_radius: f32,
    params: &ssrao_core::AoParams,
    blur: BlurParams,
) -> Result<(GBuffer, ssrao_core::AoImage), CliError> {
    let t = Instant::now();
    let tracer = ssrao_trace::Tracer::new(scene);
    let t_bvh = t.elapsed();
    let t = Instant::now();
    let mut gbuffer = ssrao_trace::render_gbuffer_with(&tracer, camera);
    if args.ao.depth_only {
        gbuffer = gbuffer.without_positions();
    }
    let t_gbuffer = t.elapsed();
    let t = Instant::now();
    let (ao, stats) = compute_ao_with_stats(&gbuffer, camera, bounding_radius, params)?;
    let t_ao = t.elapsed();
    let t = Instant::now();
    let ao = blur_ao(&ao, &gbuffer, &blur);
    let t_blur = t.elapsed();
    report!("  backend cpu");
    // Only the note's estimator counts the samples that rise above the horizon (Eq. 3).
    let visible = match params.estimator {
        ssrao_core::Estimator::Seed => format!(", {} visible", stats.visible_samples),
        _ => String::new(),
    };
    report!(
        "  timings: bvh {:.1} ms, gbuffer {:.1} ms, ao {:.1} ms ({} taps{visible}, {:.2} G taps/s), blur {:.1} ms",
        ms(t_bvh),
        ms(t_gbuffer),
        ms(t_ao),
        stats.taps,
        stats.taps as f64 / t_ao.as_secs_f64().max(1e-9) / 1e9,
        ms(t_blur),
    );
    Ok((gbuffer, ao))
}

/// A frame's G-buffer, blurred AO and, from the GPU, its composite.
type RenderedFrame = (GBuffer, ssrao_core::AoImage, Option<Vec<[f32; 3]>>);

/// The GPU backend: the four passes on wgpu, read back.
#[allow(clippy::too_many_arguments)]
fn render_gpu(
    args: &RenderArgs,
    mut renderer: ssrao_wgpu::Renderer,
    scene: &ssrao_scene::Scene,
    camera: &ssrao_core::Camera,
    bounding_radius: f32,
    params: &ssrao_core::AoParams,
    blur: BlurParams,
    background: [f32; 3],
    outline: &Outline,
) -> Result<RenderedFrame, CliError> {
    report!("  backend gpu: {}", renderer.ctx.describe());
    let t = Instant::now();
    let scene_gpu = renderer.upload(scene)?;
    let t_upload = t.elapsed();
    let options = ssrao_wgpu::RenderOptions {
        params: *params,
        blur,
        shading: args.shading(),
        background,
        stored_positions: !args.ao.depth_only,
        per_vertex: args.per_vertex,
        colors: true,
        outline: *outline,
    };
    let t = Instant::now();
    renderer.render(
        ssrao_wgpu::FrameSource::Scene(&scene_gpu),
        camera,
        bounding_radius,
        &options,
    )?;
    let t_frame = t.elapsed();
    let t = Instant::now();
    let frame = renderer.read_frame()?;
    let t_read = t.elapsed();
    report!(
        "  timings: upload {:.1} ms, frame {:.1} ms (first, with pipeline warm-up), readback {:.1} ms",
        ms(t_upload),
        ms(t_frame),
        ms(t_read)
    );
    if args.timings {
        let mut runs = Vec::new();
        for _ in 0..5 {
            if let Some(t) = renderer.render(
                ssrao_wgpu::FrameSource::Scene(&scene_gpu),
                camera,
                bounding_radius,
                &options,
            )? {
                runs.push(t);
            }
        }
        if runs.is_empty() {
            report!("  GPU pass times: this adapter has no timestamp queries");
        } else {
            let median = |f: &dyn Fn(&ssrao_wgpu::PassTimings) -> f64| {
                let mut v: Vec<f64> = runs.iter().map(f).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            report!(
                "  GPU pass times (median of {}): gbuffer {:.3} ms, ao {:.3} ms, blur {:.3} ms, \
                    composite {:.3} ms, total {:.3} ms",
                runs.len(),
                median(&|t| t.gbuffer_ms.unwrap_or(0.0)),
                median(&|t| t.ao_ms),
                median(&|t| t.blur_ms),
                median(&|t| t.composite_ms),
                median(&|t| t.total_ms()),
            );
        }
    }
    let mut gbuffer = frame.gbuffer;
    if args.ao.depth_only {
        gbuffer = gbuffer.without_positions();
    }
    Ok((gbuffer, frame.ao, Some(frame.color)))
}

#[cfg(test)]
mod tests {
    use super::cpu_for_oversized_frame;
    use crate::args::Backend;

    #[test]
    fn auto_renders_frames_beyond_the_gpus_textures_on_the_cpu() {
        assert!(cpu_for_oversized_frame(Backend::Auto, false, 11584, 8192));
        assert!(
            !cpu_for_oversized_frame(Backend::Auto, false, 8192, 8192),
            "at the limit the GPU fits"
        );
        assert!(
            !cpu_for_oversized_frame(Backend::Gpu, false, 11584, 8192),
            "--backend gpu reports it"
        );
        assert!(
            !cpu_for_oversized_frame(Backend::Auto, true, 11584, 8192),
            "per-vertex is GPU-only"
        );
    }
}
