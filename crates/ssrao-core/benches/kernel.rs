//! CPU AO kernel (the note's estimator, preset `seed`) at 1280x720 on the default scene,
//! 8 directions x 16 steps, and the truth-matched estimators (presets `horizon` and `default`, the
//! visibility bitmask) for their cost; all again on the fully covered room.
//! Throughput is reported in taps (depth fetches along rays), counted by the kernel itself.
//!
//! Frames are rendered as a real-time caller renders them: by one [`AoKernel`] (which keeps the
//! tap tables of the parameters across frames) into one reused image. The `_avx2` and `_scalar`
//! variants cap the run-time dispatch to show what each SIMD path gains (they allocate their
//! image per frame).

// criterion_group! and criterion_main! define undocumented items.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use ssrao_core::kernel::SimdLevel;
use ssrao_core::{
    blur_ao, compute_ao, compute_ao_with_stats, AoImage, AoKernel, AoParams, BlurParams, Camera, GBuffer, Preset,
    Projection,
};

/// The G-buffer, camera and bounding radius of a built-in scene at 1280x720, default camera.
fn frame(scene_name: &str) -> (GBuffer, Camera, f32) {
    let scene = ssrao_scene::builtin::builtin(scene_name).unwrap();
    let (_, radius) = scene.bounding_sphere().unwrap();
    let camera = scene
        .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, 1280, 720)
        .unwrap();
    (ssrao_trace::render_gbuffer(&scene, &camera), camera, radius)
}

fn kernel(c: &mut Criterion) {
    let (gbuffer, camera, radius) = frame("default");
    let mut group = c.benchmark_group("kernel_1280x720_default_scene");
    group.sample_size(30);
    for (name, params) in [
        ("seed_8x16", Preset::Seed.params()),
        (
            "seed_8x16_no_rotation",
            AoParams {
                rotate_per_pixel: false,
                ..Preset::Seed.params()
            },
        ),
        ("author_square_6x32", Preset::Author.params()),
        ("fast_4x8", Preset::Fast.params()),
        ("horizon_integral_8x16", Preset::Horizon.params()),
        ("bitmask_8x16", Preset::Default.params()),
    ] {
        let (_, stats) = compute_ao_with_stats(&gbuffer, &camera, radius, &params).unwrap();
        group.throughput(Throughput::Elements(stats.taps));
        let (mut kernel, mut image) = (AoKernel::new(), AoImage::filled(1, 1, 1.0));
        group.bench_function(name, |b| {
            b.iter(|| {
                kernel
                    .compute_into(&gbuffer, &camera, radius, &params, &mut image)
                    .unwrap()
            })
        });
    }
    // The blur of a sparse frame (88% background).
    let params = Preset::Default.params();
    let image = compute_ao(&gbuffer, &camera, radius, &params).unwrap();
    let blur = BlurParams::for_estimator(params.estimator);
    group.throughput(Throughput::Elements(gbuffer.len() as u64));
    group.bench_function("blur_horizon_integral", |b| b.iter(|| blur_ao(&image, &gbuffer, &blur)));
    for (prefix, preset) in [
        ("seed_8x16", Preset::Seed),
        ("horizon_integral_8x16", Preset::Horizon),
        ("bitmask_8x16", Preset::Default),
    ] {
        let params = preset.params();
        let (_, stats) = compute_ao_with_stats(&gbuffer, &camera, radius, &params).unwrap();
        group.throughput(Throughput::Elements(stats.taps));
        for (suffix, level) in [("avx2", SimdLevel::Avx2), ("scalar", SimdLevel::Scalar)] {
            let mut kernel = AoKernel::with_simd_cap(level);
            group.bench_function(format!("{prefix}_{suffix}"), |b| {
                b.iter(|| kernel.compute(&gbuffer, &camera, radius, &params).unwrap())
            });
        }
    }
    group.finish();

    // A fully covered frame (the default camera sees 12% geometry): per-tap costs dominate.
    let (gbuffer, camera, radius) = frame("room");
    let mut group = c.benchmark_group("kernel_1280x720_room");
    group.sample_size(10);
    for (name, preset) in [
        ("seed_8x16", Preset::Seed),
        ("horizon_integral_8x16", Preset::Horizon),
        ("bitmask_8x16", Preset::Default),
    ] {
        let params = preset.params();
        let (_, stats) = compute_ao_with_stats(&gbuffer, &camera, radius, &params).unwrap();
        group.throughput(Throughput::Elements(stats.taps));
        let (mut kernel, mut image) = (AoKernel::new(), AoImage::filled(1, 1, 1.0));
        group.bench_function(name, |b| {
            b.iter(|| {
                kernel
                    .compute_into(&gbuffer, &camera, radius, &params, &mut image)
                    .unwrap()
            })
        });
    }
    // The edge-aware blur after each estimator (pass 3), on the room's AO.
    for (name, preset) in [("blur_seed", Preset::Seed), ("blur_horizon_integral", Preset::Horizon)] {
        let params = preset.params();
        let image = compute_ao(&gbuffer, &camera, radius, &params).unwrap();
        let blur = BlurParams::for_estimator(params.estimator);
        group.throughput(Throughput::Elements(gbuffer.len() as u64));
        group.bench_function(name, |b| b.iter(|| blur_ao(&image, &gbuffer, &blur)));
    }
    group.finish();
}

criterion_group!(benches, kernel);
criterion_main!(benches);
