//! The AO kernel in a loop, for profilers and instruction counters: renders a built-in scene's
//! G-buffer at 1280x720 once, then `FRAMES` frames of the kernel into one reused image (as a
//! real-time caller does), and prints the mean time per frame.
//!
//! `cargo run --release -p ssrao-core --example frame_loop -- [SCENE] [PRESET] [FRAMES]`
//! (defaults: `default default 20`; SCENE a built-in scene or a file); `scripts/bench/instructions`
//! counts its instructions per frame.

use ssrao_core::{AoImage, AoKernel, Preset, Projection};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene_name = args.first().map_or("default", String::as_str);
    let preset_name = args.get(1).map_or("default", String::as_str);
    let frames: usize = match args.get(2).map(|text| text.parse()) {
        None => 20,
        Some(Ok(frames)) => frames,
        Some(Err(_)) => exit("FRAMES must be a whole number"),
    };
    let Some(preset) = Preset::ALL.into_iter().find(|preset| preset.name() == preset_name) else {
        exit("unknown preset (fast, seed, horizon, default, high, author)")
    };
    // A built-in scene by name, else a file (a molecule, a mesh, a volume) with default options.
    let scene = match ssrao_scene::builtin::builtin(scene_name) {
        Some(scene) => scene,
        None if std::path::Path::new(scene_name).is_file() => {
            ssrao_scene::load::load(std::path::Path::new(scene_name), &Default::default())
                .unwrap_or_else(|error| exit(&error.to_string()))
        }
        None => exit("unknown built-in scene (default, sphere-on-plane, room, slabs, lattice) and no such file"),
    };
    let Some((_, radius)) = scene.bounding_sphere() else {
        exit("the scene is empty")
    };
    let Some(camera) = scene.default_camera(Projection::Perspective { fov_y_deg: 45.0 }, 1280, 720) else {
        exit("the scene has no default camera")
    };
    let gbuffer = ssrao_trace::render_gbuffer(&scene, &camera);
    let params = preset.params();
    let (mut kernel, mut image) = (AoKernel::new(), AoImage::filled(1, 1, 1.0));
    // The first frame builds the tap tables; the loop measures what later frames cost.
    kernel
        .compute_into(&gbuffer, &camera, radius, &params, &mut image)
        .unwrap_or_else(|error| exit(&error.to_string()));
    let start = std::time::Instant::now();
    for _ in 0..frames {
        kernel
            .compute_into(&gbuffer, &camera, radius, &params, &mut image)
            .unwrap_or_else(|error| exit(&error.to_string()));
    }
    let per_frame_ms = start.elapsed().as_secs_f64() * 1e3 / frames.max(1) as f64;
    println!("{scene_name} {preset_name}: {per_frame_ms:.2} ms per frame over {frames} frames");
}

fn exit(message: &str) -> ! {
    eprintln!("frame_loop: {message}");
    std::process::exit(2)
}
