//! Analytic checks of the reference AO.

use glam::Vec3;
use ssrao_core::{Camera, Projection};
use ssrao_scene::{AaBox, Scene};
use ssrao_trace::{reference_ao, render_gbuffer, ReferenceParams, Tracer};

fn slab(min: Vec3, max: Vec3) -> AaBox {
    AaBox {
        min,
        max,
        color: [0.8; 3],
        inward: false,
    }
}

/// Floor points of two parallel planes h apart see the ceiling in directions with
/// `cos(theta) > h / R`; under cosine weighting `sin^2(theta)` is uniform, so the open fraction is
/// `(h / R)^2`. Each pixel is a binomial estimate over n stratified rays (variance at most the
/// binomial `p (1 - p) / n`); the mean over M pixels has standard error `sqrt(p (1 - p) / (n M))`.
/// The same at micrometre and kilometre scale: nothing in the tracer may assume the scene's units.
#[test]
fn two_parallel_planes_give_h_over_r_squared() {
    for scale in [1.0f32, 1e-5, 1e4] {
        two_planes_at_scale(scale);
    }
}

fn two_planes_at_scale(scale: f32) {
    let (h, half) = (scale, 20.0 * scale);
    let mut scene = Scene::new("two planes");
    scene
        .boxes
        .push(slab(Vec3::new(-half, -scale, -half), Vec3::new(half, 0.0, half)));
    scene
        .boxes
        .push(slab(Vec3::new(-half, h, -half), Vec3::new(half, h + scale, half)));
    // Looking straight down from just under the ceiling: every pixel is floor near the centre.
    let camera = Camera {
        eye: Vec3::new(0.0, 0.95 * scale, 0.0),
        target: Vec3::new(0.0, 0.0, 0.0),
        up: Vec3::Z,
        projection: Projection::Perspective { fov_y_deg: 60.0 },
        near: 0.01 * scale,
        far: 10.0 * scale,
        width: 24,
        height: 24,
    };
    let gb = render_gbuffer(&scene, &camera);
    assert_eq!(gb.covered_count(), gb.len());
    let tracer = Tracer::new(&scene);
    for radius_in_h in [1.25f32, 2.0, 4.0] {
        let radius = radius_in_h * scale;
        let samples = 256;
        let ao = reference_ao(
            &tracer,
            &camera,
            &gb,
            &ReferenceParams {
                radius,
                samples,
                seed: 7,
            },
            None,
        )
        .unwrap();
        let p = (1.0 / radius_in_h).powi(2) as f64;
        let sigma_pixel = (p * (1.0 - p) / samples as f64).sqrt();
        let mean = ao.data.iter().map(|&v| v as f64).sum::<f64>() / ao.data.len() as f64;
        let sigma_mean = sigma_pixel / (ao.data.len() as f64).sqrt();
        assert!(
            (mean - p).abs() < 4.0 * sigma_mean + 1e-3,
            "scale {scale}, R = {radius}: mean {mean}, expected {p} (sigma {sigma_mean})"
        );
        for &v in &ao.data {
            assert!(
                (v as f64 - p).abs() < 5.0 * sigma_pixel + 0.02,
                "scale {scale}, R = {radius}: pixel {v}, expected {p}"
            );
        }
    }
}

#[test]
fn open_plane_is_fully_open_and_seeds_are_deterministic() {
    let mut scene = Scene::new("plane");
    scene
        .boxes
        .push(slab(Vec3::new(-10.0, -1.0, -10.0), Vec3::new(10.0, 0.0, 10.0)));
    let camera = Camera {
        eye: Vec3::new(0.0, 3.0, 3.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 50.0,
        width: 20,
        height: 16,
    };
    let gb = render_gbuffer(&scene, &camera);
    let tracer = Tracer::new(&scene);
    let params = ReferenceParams {
        radius: 2.0,
        samples: 64,
        seed: 1,
    };
    let a = reference_ao(&tracer, &camera, &gb, &params, None).unwrap();
    assert!(a.data.iter().all(|&v| v == 1.0));
    let b = reference_ao(&tracer, &camera, &gb, &params, None).unwrap();
    assert_eq!(a, b);
    assert!(reference_ao(&tracer, &camera, &gb, &ReferenceParams { radius: -1.0, ..params }, None).is_err());
    assert!(reference_ao(&tracer, &camera, &gb, &ReferenceParams { samples: 0, ..params }, None).is_err());
}

/// The truth-matched estimator measures what the reference measures: on the room it must be
/// closer to the reference than the seed estimator, and within the MAE goal of 0.03.
#[test]
fn horizon_integral_tracks_the_reference_on_the_room() {
    use ssrao_core::{compare, compute_ao, AoParams, Estimator, OutputMapping, RadiusMode};
    let scene = ssrao_scene::builtin::room();
    let camera = scene
        .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, 160, 100)
        .unwrap();
    let tracer = Tracer::new(&scene);
    let gb = ssrao_trace::render_gbuffer_with(&tracer, &camera);
    let (_, bounding) = scene.bounding_sphere().unwrap();
    let radius = 0.1 * bounding;
    let reference = reference_ao(
        &tracer,
        &camera,
        &gb,
        &ReferenceParams {
            radius,
            samples: 256,
            seed: 3,
        },
        None,
    )
    .unwrap();
    let mask: Vec<bool> = (0..gb.len()).map(|i| gb.is_covered(i)).collect();
    let matched = |p: AoParams| AoParams {
        radius: RadiusMode::World(radius),
        max_radius_px: 4096.0,
        ..p
    };
    let seed = compute_ao(&gb, &camera, bounding, &matched(ssrao_core::Preset::Seed.params())).unwrap();
    let truth = AoParams {
        estimator: Estimator::HorizonIntegral,
        occlusion_factor: 1.0,
        mapping: OutputMapping::Linear,
        ..AoParams::default()
    };
    let horizon = compute_ao(&gb, &camera, bounding, &matched(truth)).unwrap();
    let seed_error = compare(&seed, &reference, &mask);
    let horizon_error = compare(&horizon, &reference, &mask);
    assert!(horizon_error.mae < 0.03, "horizon integral MAE {}", horizon_error.mae);
    assert!(
        horizon_error.mae < seed_error.mae,
        "horizon {} vs seed {}",
        horizon_error.mae,
        seed_error.mae
    );
    assert!(
        horizon_error.ssim > seed_error.ssim,
        "SSIM horizon {} vs seed {}",
        horizon_error.ssim,
        seed_error.ssim
    );
}

/// MAE of the horizon integral and of the visibility bitmask (both as shipped) against the
/// reference on `scene`, at a matched world radius of 0.1 bounding radii.
fn visibility_errors(scene: &Scene, size: u32) -> (f32, f32) {
    use ssrao_core::{compare, compute_ao, AoParams, Estimator, RadiusMode};
    let camera = scene
        .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, size, size * 3 / 4)
        .unwrap();
    let tracer = Tracer::new(scene);
    let gb = ssrao_trace::render_gbuffer_with(&tracer, &camera);
    let (_, bounding) = scene.bounding_sphere().unwrap();
    let radius = 0.1 * bounding;
    let params = ReferenceParams {
        radius,
        samples: 256,
        seed: 5,
    };
    let reference = reference_ao(&tracer, &camera, &gb, &params, None).unwrap();
    let mask: Vec<bool> = (0..gb.len()).map(|i| gb.is_covered(i)).collect();
    let mae = |estimator: Estimator| {
        let params = AoParams {
            estimator,
            radius: RadiusMode::World(radius),
            max_radius_px: 4096.0,
            ..AoParams::default()
        };
        compare(&compute_ao(&gb, &camera, bounding, &params).unwrap(), &reference, &mask).mae as f32
    };
    (mae(Estimator::HorizonIntegral), mae(Estimator::VisibilityBitmask))
}

/// Thin structures: a ball-and-stick molecule's sticks hide only their own width, which a
/// horizon (everything below the highest sample occluded) cannot express and the bitmask can.
/// Solid scenes: the bitmask's occluders, as deep as they are wide, stay solid: on the room it
/// is as close to the reference as the horizon integral.
#[test]
fn visibility_bitmask_keeps_thin_structures_thin() {
    use ssrao_scene::load::{load, LoadOptions, MoleculeOptions, MoleculeStyle};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/molecules/1ejg_crambin.pdb");
    let options = LoadOptions {
        molecule: MoleculeOptions {
            style: MoleculeStyle::BallAndStick,
            ..Default::default()
        },
        ..Default::default()
    };
    let sticks = load(&path, &options).unwrap();
    let (horizon, bitmask) = visibility_errors(&sticks, 240);
    eprintln!("ball and stick: horizon MAE {horizon:.4}, bitmask {bitmask:.4}");
    assert!(
        bitmask < 0.05 && bitmask < 0.5 * horizon,
        "bitmask {bitmask} vs horizon {horizon}"
    );
    let (horizon, bitmask) = visibility_errors(&ssrao_scene::builtin::room(), 160);
    eprintln!("room: horizon MAE {horizon:.4}, bitmask {bitmask:.4}");
    assert!(
        bitmask < 0.03 && bitmask < 1.1 * horizon,
        "bitmask {bitmask} vs horizon {horizon} on the room"
    );
}
