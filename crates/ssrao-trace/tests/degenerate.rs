//! The BVH over degenerate distributions: primitives sharing one centre (duplicated points,
//! concentric shells) once built a chain, in quadratic time and deeper than obvhs' traversal
//! stack (in a debug build its validation fails; in a release build hits were lost).

use glam::Vec3;
use ssrao_scene::{Scene, Sphere};
use ssrao_trace::{Ray, Tracer};

fn spheres(centres_and_radii: impl Iterator<Item = (Vec3, f32)>) -> Scene {
    let mut scene = Scene::new("degenerate");
    scene.spheres = centres_and_radii
        .map(|(center, radius)| Sphere {
            center,
            radius,
            color: [0.5; 3],
        })
        .collect();
    scene
}

#[test]
fn coincident_spheres_build_a_tree_that_finds_them() {
    // 20,000 copies of one sphere, beside a second point and a line of distinct ones.
    let scene = spheres(
        std::iter::repeat_n((Vec3::ZERO, 0.5), 20_000)
            .chain(std::iter::once((Vec3::new(10.0, 0.0, 0.0), 0.5)))
            .chain((0..1000).map(|i| (Vec3::new(0.0, 5.0 + i as f32 * 0.01, 0.0), 0.005))),
    );
    let tracer = Tracer::new(&scene);
    let ray = Ray {
        origin: Vec3::new(0.0, 0.0, 5.0),
        dir: Vec3::NEG_Z,
    };
    let hit = tracer
        .intersect(&ray, 0.0, f32::INFINITY)
        .expect("the coincident spheres are hit");
    assert!((hit.t - 4.5).abs() < 1e-5, "{}", hit.t);
    let beside = Ray {
        origin: Vec3::new(10.0, 0.0, 5.0),
        dir: Vec3::NEG_Z,
    };
    assert!((tracer.intersect(&beside, 0.0, f32::INFINITY).unwrap().t - 4.5).abs() < 1e-5);
    // Between them nothing: the widened boxes are boxes, not hits.
    let between = Ray {
        origin: Vec3::new(5.0, 0.0, 5.0),
        dir: Vec3::NEG_Z,
    };
    assert!(tracer.intersect(&between, 0.0, f32::INFINITY).is_none());
}

#[test]
fn points_listed_many_times_over_are_found() {
    // A scan merged from 16 passes: 40 x 40 points on a plane, each listed 16 times, with two
    // radii (coplanar and duplicated at once).
    let scene = spheres((0..16 * 1600).map(|i| {
        let point = i % 1600;
        let centre = Vec3::new((point % 40) as f32, (point / 40) as f32, 0.0);
        (centre, if (i / 1600) % 2 == 0 { 0.25 } else { 0.3 })
    }));
    let tracer = Tracer::new(&scene);
    for (x, y) in [(0.0, 0.0), (17.0, 23.0), (39.0, 39.0)] {
        let ray = Ray {
            origin: Vec3::new(x, y, 5.0),
            dir: Vec3::NEG_Z,
        };
        let t = tracer.intersect(&ray, 0.0, f32::INFINITY).expect("a point is hit").t;
        assert!((t - 4.7).abs() < 1e-5, "{t} at {x}, {y}");
    }
    let gap = Ray {
        origin: Vec3::new(0.5, 0.5, 5.0),
        dir: Vec3::NEG_Z,
    };
    assert!(tracer.intersect(&gap, 0.0, f32::INFINITY).is_none());
}
