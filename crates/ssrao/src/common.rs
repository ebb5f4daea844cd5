//! What every command shares: loading the scene, building the camera, errors.

use crate::args::{Backend, SceneArgs, ViewArgs};
use crate::output::WriteError;
use glam::DVec3;
use ssrao_core::depth_input::Spelling;
use ssrao_core::{AoError, Camera};
use ssrao_scene::load::{MeshOptions, MoleculeOptions};
use ssrao_scene::{builtin, LoadError, LoadOptions, Scene, ViewRequest};

/// Everything a command can fail with.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// No such built-in scene.
    #[error("unknown scene '{0}' (built-in scenes: {list})", list = builtin::NAMES.join(", "))]
    UnknownScene(String),
    /// The input file could not be read.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// Invalid camera.
    #[error("invalid camera: {0}")]
    Camera(String),
    /// Invalid parameter.
    #[error("{0}")]
    Parameter(String),
    /// Invalid AO parameters.
    #[error("{0}")]
    Ao(#[from] AoError),
    /// Output failed.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The GPU backend failed.
    #[error("GPU backend: {0}")]
    Gpu(#[from] ssrao_wgpu::GpuError),
    /// `--backend gpu` found no adapter: what wgpu said, and what to do.
    #[error(
        "GPU backend: no GPU adapter ({0}): install a Vulkan, Metal or DX12 driver (on Debian, \
         `apt install mesa-vulkan-drivers` gives Mesa's software lavapipe) or use --backend cpu"
    )]
    NoAdapter(String),
}

/// The GPU renderer the backend choice asks for: `None` for the CPU. `auto` falls back to the
/// CPU with a one-line notice when there is no adapter, and also when the only adapter is a
/// software rasteriser (llvmpipe, SwiftShader, WARP) unless `needs_gpu`: ssrao's CPU kernel is
/// several times faster than its own shaders run on a software adapter, and it is the reference.
/// `gpu` takes any adapter and fails when there is none.
pub fn gpu_renderer(backend: Backend, needs_gpu: bool) -> Result<Option<ssrao_wgpu::Renderer>, CliError> {
    use crate::args::Backend;
    if backend == Backend::Cpu {
        return Ok(None);
    }
    match ssrao_wgpu::GpuContext::new() {
        Ok(ctx) if backend == Backend::Auto && ctx.is_software() && !needs_gpu => {
            crate::output::notice!(
                "ssrao: the only GPU adapter is a software one ({}); using the CPU backend (--backend gpu to use it)",
                ctx.adapter_info.name
            );
            Ok(None)
        }
        Ok(ctx) => Ok(Some(ssrao_wgpu::Renderer::new(ctx))),
        Err(e) if backend == Backend::Auto => {
            crate::output::notice!("ssrao: {e}; using the CPU backend");
            Ok(None)
        }
        Err(ssrao_wgpu::GpuError::NoAdapter(reason)) => Err(CliError::NoAdapter(reason)),
        Err(e) => Err(e.into()),
    }
}

/// The scene of a command: the file, or the built-in scene, with a ground slab on request.
pub fn load_scene(args: &SceneArgs) -> Result<Scene, CliError> {
    let mut scene = load_scene_only(args)?;
    if let Some(path) = &args.file {
        for warning in &scene.warnings {
            eprintln!("ssrao: warning: {}: {warning}", path.display());
        }
    }
    if args.ground {
        scene.add_ground(1.5, [0.8, 0.8, 0.8]);
    }
    Ok(scene)
}

fn load_scene_only(args: &SceneArgs) -> Result<Scene, CliError> {
    if let Some(radius) = args.point_radius.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(CliError::Parameter(format!(
            "--point-radius must be a finite number > 0, got {radius}"
        )));
    }
    match &args.file {
        Some(path) => {
            if !(args.crease_angle.is_finite() && (0.0..=180.0).contains(&args.crease_angle)) {
                return Err(CliError::Parameter(format!(
                    "--crease-angle must be in [0, 180], got {}",
                    args.crease_angle
                )));
            }

            if let Some(gib) = args.max_memory.filter(|gib| !(gib.is_finite() && *gib > 0.0)) {
                return Err(CliError::Parameter(format!(
                    "--max-memory must be a number of GiB > 0, got {gib}"
                )));
            }
            let options = LoadOptions {
                molecule: MoleculeOptions {
                    drop_water: !args.water,
                    drop_hydrogens: args.no_hydrogens,
                    coloring: args.molecule_coloring(),
                    style: if args.ball_and_stick {
                        ssrao_scene::load::MoleculeStyle::BallAndStick
                    } else {
                        ssrao_scene::load::MoleculeStyle::SpaceFilling
                    },
                },
                mesh: MeshOptions {
                    crease_angle_deg: args.crease_angle,
                    recompute_normals: args.recompute_normals,
                    point_radius: args.point_radius,
                    ..Default::default()
                },
                volume: ssrao_scene::load::VolumeOptions {
                    iso: args.iso,
                    max_memory: args.max_memory.map(|gib| (gib * (1u64 << 30) as f64) as u64),
                },
                references: if args.references_anywhere {
                    ssrao_scene::load::References::Anywhere
                } else {
                    ssrao_scene::load::References::WithinFolder
                },
            };
            Ok(ssrao_scene::load(path, &options)?)
        }
        None => builtin::builtin(&args.scene).ok_or_else(|| CliError::UnknownScene(args.scene.clone())),
    }
}

/// Builds the camera from flags, or from the scene's own view.
pub fn make_camera(args: &ViewArgs, scene: &Scene) -> Result<Camera, CliError> {
    if scene.framing_sphere().is_none() {
        return Err(CliError::Parameter(format!("scene '{}' is empty", scene.name)));
    }
    if let Some(path) = &args.camera {
        let orbit = crate::view::orbit::OrbitCamera::from_file(path).map_err(CliError::Camera)?;
        let bounds = scene.framing_sphere().expect("checked above");
        return Ok(orbit.camera(args.width, args.height, bounds));
    }
    let view = ViewRequest {
        width: args.width,
        height: args.height,
        eye: args.eye,
        target: args.target,
        up: args.up,
        fov_deg: args.fov,
        ortho: args.ortho,
    };
    scene.camera_for(&view, Spelling::Flags).map_err(CliError::Camera)
}

/// `params` with the clamp lifted to [`ssrao_core::params::WORLD_RADIUS_CLAMP`] where the radius was given in world
/// units and the clamp was not given.
pub fn honour_world_radius(ao: &crate::args::AoArgs, params: ssrao_core::AoParams) -> ssrao_core::AoParams {
    if ao.radius_world().is_some() && ao.given("max-radius-px").is_none() {
        ssrao_core::AoParams {
            max_radius_px: ssrao_core::params::WORLD_RADIUS_CLAMP,
            ..params
        }
    } else {
        params
    }
}

/// A line saying that a world radius reaches past the preset's clamp on this frame (so it was
/// marched in full, at a cost, or cut where `--max-radius-px` was given): `None` where it stays
/// within the preset's clamp or is not a world radius.
pub fn world_radius_notice(
    ao: &crate::args::AoArgs,
    gbuffer: &ssrao_core::GBuffer,
    camera: &Camera,
    params: &ssrao_core::AoParams,
) -> Option<String> {
    let radius = ao.radius_world()?;
    let nearest = gbuffer
        .depth
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .reduce(f32::min)?;
    let reach = radius * camera.pixels_per_unit(nearest);
    let preset_clamp = ao.preset.params().max_radius_px_for(camera.height);
    if reach <= preset_clamp {
        return None;
    }
    let clamp = params.max_radius_px_for(camera.height);
    Some(if reach <= clamp {
        format!(
            "  --radius-world {radius} reaches {reach:.0} px at the nearest surface, past the preset's {preset_clamp:.0}-px \
             clamp: marched in full (slower the longer it reaches; --max-radius-px caps it)"
        )
    } else {
        format!(
            "  --radius-world {radius} reaches {reach:.0} px at the nearest surface: cut to the {clamp:.0}-px clamp there \
             (--max-radius-px)"
        )
    })
}

/// The parameters in words: the preset and every knob whose value differs from the preset's
/// (`preset default; resolution half, max-radius-px 80`).
pub fn describe_params(preset: ssrao_core::Preset, params: &ssrao_core::AoParams) -> String {
    let base = preset.params();
    let changed: Vec<String> = ssrao_core::params::KNOBS
        .iter()
        .filter_map(|knob| {
            let value = knob.get(params);
            // A knob out of effect (the radius fraction under a world radius) goes unsaid.
            let value = value?;
            (Some(value) != knob.get(&base)).then(|| format!("{} {}", knob.name, knob.format(value)))
        })
        .collect();
    if changed.is_empty() {
        format!("preset {preset}")
    } else {
        format!("preset {preset}; {}", changed.join(", "))
    }
}

/// One line describing the scene and camera (the eye and target in the file's coordinates, as
/// `--eye` and `--target` take them), and a second for a recentred file.
pub fn describe(scene: &Scene, camera: &Camera) -> String {
    let (_, bounding) = scene.bounding_sphere().unwrap_or_default();
    let radius = match scene.bulk {
        Some((_, framed)) => format!(
            "framing radius {}, bounding radius {}",
            length(framed),
            length(bounding)
        ),
        None => format!("bounding radius {}", length(bounding)),
    };
    let in_file = |p: glam::Vec3| p.as_dvec3() + scene.offset;
    let recentred = if scene.offset == DVec3::ZERO {
        String::new()
    } else {
        format!(
            "\n  the file's coordinates lie far from the origin: shown recentred at {} (kept in f64)",
            point(scene.offset)
        )
    };
    format!(
        "scene '{}' ({} spheres, {} cylinders, {} boxes, {} triangles, {} voxels{}; {}), \
            {}x{}, {}\n  camera eye {} target {} up {} near {} far {}",
        scene.name,
        scene.spheres.len(),
        scene.cylinders.len(),
        scene.boxes.len(),
        scene.meshes.iter().map(|m| m.triangles.len()).sum::<usize>(),
        scene.volumes.iter().map(|v| v.voxel_count()).sum::<usize>(),
        scene
            .volumes
            .first()
            .map(|v| format!(" at iso {}", length(v.iso)))
            .unwrap_or_default(),
        radius,
        camera.width,
        camera.height,
        match camera.projection {
            ssrao_core::Projection::Perspective { fov_y_deg } => format!("perspective, fov {fov_y_deg}°"),
            ssrao_core::Projection::Orthographic { half_height } =>
                format!("orthographic, half height {}", length(half_height)),
        },
        point(in_file(camera.eye)),
        point(in_file(camera.target)),
        point(camera.up.as_dvec3()),
        length(camera.near),
        length(camera.far)
    ) + &recentred
}

/// A length (or other value) for the log: four decimals without trailing zeros, or scientific
/// notation where decimals would hide it (a molecule in metres) or pad it (a terrain in
/// millimetres).
pub fn length(value: f32) -> String {
    decimal(value as f64)
}

/// [`length`] of an f64 (exact for an f32, whose every value an f64 holds).
fn decimal(value: f64) -> String {
    if value == 0.0 || (1e-2..1e7).contains(&value.abs()) {
        let text = format!("{value:.4}");
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{value:.4e}")
    }
}

/// A point for the log as `--eye` takes it: `x,y,z`, each as [`length`] writes it (in f64 where
/// the file's coordinates are far from the origin).
pub fn point(p: DVec3) -> String {
    format!("{},{},{}", decimal(p.x), decimal(p.y), decimal(p.z))
}

/// Milliseconds of a duration.
pub fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

pub use ssrao_core::camera::default_guard_band;

/// The guard band of a `width` x `height` frame: `given`, or [`default_guard_band`]. A given band
/// wider than the image's larger side is refused (it would multiply the frame's memory for no
/// gain: occluders that far out are beyond any pixel radius the image can show).
pub fn resolve_guard_band(given: Option<u32>, max_radius_px: f32, width: u32, height: u32) -> Result<u32, CliError> {
    match given {
        Some(band) if band > width.max(height) => Err(CliError::Parameter(format!(
            "guard-band must be at most the image's larger side ({}), got {band}",
            width.max(height)
        ))),
        Some(band) => Ok(band),
        None => Ok(default_guard_band(max_radius_px, width, height)),
    }
}

/// Bytes of host memory a rendered frame takes per pixel (guard band included): measured peak
/// resident memory of `ssrao render` at 4K and 8K, 100-120 bytes per pixel on the CPU backend with
/// every pass written (G-buffer, AO before and after the blur, colours, output buffers).
pub const FRAME_BYTES_PER_PIXEL: u64 = 120;

/// Whether a frame of `pixels` fits this machine's memory: an error when its estimate exceeds
/// the physical memory (the allocation would abort the process, or swap for minutes), a one-line
/// warning when it exceeds what is available now. Also refused past half the address-space limit
/// (`ulimit -v`). The physical checks are skipped where `/proc/meminfo` is unreadable.
pub fn check_frame_memory(pixels: u64) -> Result<(), CliError> {
    // Under `ulimit -v` an allocation past the limit aborts the process: refused like a frame
    // larger than the machine.
    if let Some(limit) = ssrao_scene::load::address_space_limit() {
        let needed = pixels * FRAME_BYTES_PER_PIXEL;
        if needed > limit / 2 {
            return Err(CliError::Parameter(format!(
                "the frame needs about {} of memory and this process may map at most {} (ulimit -v), \
                 half of it for the frame: render it smaller (or with a smaller --supersample)",
                gigabytes(needed),
                gigabytes(limit)
            )));
        }
    }
    let Ok(meminfo) = std::fs::read_to_string("/proc/meminfo") else {
        return Ok(());
    };
    match memory_verdict(pixels * FRAME_BYTES_PER_PIXEL, &meminfo) {
        MemoryVerdict::Fits => Ok(()),
        MemoryVerdict::Tight { needed, available } => {
            eprintln!(
                "ssrao: the frame needs about {} of memory and {} is available; it may swap",
                gigabytes(needed),
                gigabytes(available)
            );
            Ok(())
        }
        MemoryVerdict::TooLarge { needed, total } => Err(CliError::Parameter(format!(
            "the frame needs about {} of memory and this machine has {}: render it smaller (or \
                with a smaller --supersample)",
            gigabytes(needed),
            gigabytes(total)
        ))),
    }
}

fn gigabytes(bytes: u64) -> String {
    format!("{:.1} GB", bytes as f64 / 1e9)
}

/// [`check_frame_memory`]'s decision for `needed` bytes, given the text of `/proc/meminfo`.
#[derive(Debug, PartialEq, Eq)]
enum MemoryVerdict {
    Fits,
    Tight { needed: u64, available: u64 },
    TooLarge { needed: u64, total: u64 },
}

fn memory_verdict(needed: u64, meminfo: &str) -> MemoryVerdict {
    let field = |name: &str| {
        meminfo.lines().find_map(|line| {
            let rest = line.strip_prefix(name)?.strip_prefix(':')?;
            let kilobytes: u64 = rest.trim().trim_end_matches("kB").trim().parse().ok()?;
            Some(kilobytes * 1024)
        })
    };
    match (field("MemTotal"), field("MemAvailable")) {
        (Some(total), _) if needed > total => MemoryVerdict::TooLarge { needed, total },
        (_, Some(available)) if needed > available => MemoryVerdict::Tight { needed, available },
        _ => MemoryVerdict::Fits,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MEMINFO: &str = "MemTotal:       24683536 kB\nMemFree:        20000000 kB\nMemAvailable:   16000000 kB\n";

    #[test]
    fn frames_are_checked_against_total_and_available_memory() {
        let total = 24683536 * 1024;
        let available = 16000000 * 1024;
        assert_eq!(memory_verdict(1 << 30, MEMINFO), MemoryVerdict::Fits);
        assert_eq!(
            memory_verdict(20 << 30, MEMINFO),
            MemoryVerdict::Tight {
                needed: 20 << 30,
                available
            }
        );
        assert_eq!(
            memory_verdict(30 << 30, MEMINFO),
            MemoryVerdict::TooLarge {
                needed: 30 << 30,
                total
            }
        );
        // Unreadable fields: no verdict against them.
        assert_eq!(memory_verdict(30 << 30, "nothing here"), MemoryVerdict::Fits);
    }
}
