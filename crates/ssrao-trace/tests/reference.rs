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
#[test]
fn two_parallel_planes_give_h_over_r_squared() {
    let (h, half) = (1.0f32, 20.0f32);
    let mut scene = Scene::new("two planes");
    scene
        .boxes
        .push(slab(Vec3::new(-half, -1.0, -half), Vec3::new(half, 0.0, half)));
    scene
        .boxes
        .push(slab(Vec3::new(-half, h, -half), Vec3::new(half, h + 1.0, half)));
    // Looking straight down from just under the ceiling: every pixel is floor near the centre.
    let camera = Camera {
        eye: Vec3::new(0.0, 0.95, 0.0),
        target: Vec3::new(0.0, 0.0, 0.0),
        up: Vec3::Z,
        projection: Projection::Perspective { fov_y_deg: 60.0 },
        near: 0.01,
        far: 10.0,
        width: 24,
        height: 24,
    };
    let gb = render_gbuffer(&scene, &camera);
    assert_eq!(gb.covered_count(), gb.len());
    let tracer = Tracer::new(&scene);
    for radius in [1.25f32, 2.0, 4.0] {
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
        let p = (h / radius).powi(2) as f64;
        let sigma_pixel = (p * (1.0 - p) / samples as f64).sqrt();
        let mean = ao.data.iter().map(|&v| v as f64).sum::<f64>() / ao.data.len() as f64;
        let sigma_mean = sigma_pixel / (ao.data.len() as f64).sqrt();
        assert!(
            (mean - p).abs() < 4.0 * sigma_mean + 1e-3,
            "R = {radius}: mean {mean}, expected {p} (sigma {sigma_mean})"
        );
        for &v in &ao.data {
            assert!(
                (v as f64 - p).abs() < 5.0 * sigma_pixel + 0.02,
                "R = {radius}: pixel {v}, expected {p}"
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
