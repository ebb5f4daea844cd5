//! Baking at points against closed forms and the per-point reference.

use glam::Vec3;
use ssrao_core::{AoParams, RadiusMode};
use ssrao_scene::builtin::sphere_on_plane;
use ssrao_trace::{bake_points, reference_points, BakeMode, BakeParams, ReferenceParams, Tracer};

/// Points on the plane's top at these distances from the sphere's contact point (in x, in z and
/// on the diagonal), normal up.
fn plane_points() -> Vec<(Vec3, Vec3)> {
    let mut points = Vec::new();
    for rho in [0.5f32, 1.0, 1.5, 2.0, 3.0] {
        for dir in [Vec3::X, Vec3::Z, -Vec3::X, Vec3::new(0.6, 0.0, -0.8)] {
            points.push((dir * rho, Vec3::Y));
        }
    }
    points
}

/// [`plane_points`] and points on the sphere's lower half, where it faces the plane.
fn plane_and_sphere_points() -> Vec<(Vec3, Vec3)> {
    let mut points = plane_points();
    for n in [
        Vec3::new(1.0, -0.5, 0.0),
        Vec3::new(0.0, -0.8, 1.0),
        Vec3::new(-1.0, -0.2, -1.0),
    ] {
        let n = n.normalize();
        points.push((Vec3::Y + n, n));
    }
    points
}

/// The reference at `points` within `radius`, 4096 rays each.
fn truth(tracer: &Tracer<'_>, points: &[(Vec3, Vec3)], radius: f32) -> Vec<f32> {
    let params = ReferenceParams {
        radius,
        samples: 4096,
        seed: 1,
    };
    reference_points(tracer, points, &params, None).unwrap()
}

#[test]
fn visibility_under_a_sphere_matches_the_closed_form() {
    // A unit sphere resting on a plane: from a point of the plane at distance rho from the
    // contact point, the sphere (centre at distance d = sqrt(1 + rho^2), seen at angle theta from
    // the normal with cos theta = 1/d, half-angle alpha with sin alpha = 1/d, above the horizon)
    // takes cos theta sin^2 alpha = d^-3 of the cosine-weighted visibility.
    let scene = sphere_on_plane();
    let tracer = Tracer::new(&scene);
    let points = plane_points();
    let params = BakeParams {
        views: 512,
        resolution: 256,
        mode: BakeMode::Visibility,
        ao: AoParams::default(),
    };
    let baked = bake_points(&tracer, &points, &params, None).unwrap();
    assert_eq!(baked.unseen, 0);
    for (&(p, _), &value) in points.iter().zip(&baked.values) {
        let d = (1.0 + p.length_squared()).sqrt();
        let expected = 1.0 - d.powi(-3);
        assert!(
            (value - expected).abs() < 0.03,
            "at {p}: baked {value}, closed form {expected}"
        );
    }
}

#[test]
fn screen_bake_follows_the_reference_at_points() {
    let scene = sphere_on_plane();
    let tracer = Tracer::new(&scene);
    let points = plane_and_sphere_points();
    let radius = 1.0;
    let params = BakeParams {
        views: 256,
        resolution: 256,
        mode: BakeMode::Screen,
        ao: AoParams {
            radius: RadiusMode::World(radius),
            max_radius_px: ssrao_core::params::WORLD_RADIUS_CLAMP,
            ..AoParams::default()
        },
    };
    let baked = bake_points(&tracer, &points, &params, None).unwrap();
    assert_eq!(baked.unseen, 0);
    let reference = truth(&tracer, &points, radius);
    let mae = baked
        .values
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .sum::<f32>()
        / points.len() as f32;
    // The plane's points are seen face-on from above: within 0.05 of the truth each.
    for ((p, a), b) in points.iter().zip(&baked.values).zip(&reference).take(20) {
        assert!((a - b).abs() < 0.05, "at {}: baked {a}, reference {b}", p.0);
    }
    // The sphere's points facing the plane are seen only from above it, at grazing angles, where
    // the screen-space estimate misses the most (0.2 lighter at the lowest point).
    assert!(mae < 0.04, "MAE {mae}");
    // The contact region is darker than the open plane in both.
    assert!(baked.values[0] < baked.values[16] - 0.2);
}

#[test]
fn local_bake_matches_the_reference_at_points() {
    // The views' directions as the hemisphere's rays: the reference's own quantity, so it comes
    // within the sampling error of both (512 views, 4096 rays), under the sphere and on it.
    let scene = sphere_on_plane();
    let tracer = Tracer::new(&scene);
    let points = plane_and_sphere_points();
    let radius = 1.0;
    let params = BakeParams {
        views: 512,
        resolution: 256,
        mode: BakeMode::Local,
        ao: AoParams {
            radius: RadiusMode::World(radius),
            ..AoParams::default()
        },
    };
    let baked = bake_points(&tracer, &points, &params, None).unwrap();
    let reference = truth(&tracer, &points, radius);
    for ((p, a), b) in points.iter().zip(&baked.values).zip(&reference) {
        assert!((a - b).abs() < 0.03, "at {}: baked {a}, reference {b}", p.0);
    }
    // The plane's points in the open, past the radius from the sphere, are open.
    assert!(baked.values[16..20].iter().all(|&v| v == 1.0));
}

#[test]
fn a_point_inside_geometry_has_each_modes_answer() {
    // The sphere's centre, a unit from its surface, and a point of the open plane.
    let scene = sphere_on_plane();
    let tracer = Tracer::new(&scene);
    let points = [(Vec3::new(0.0, 1.0, 0.0), Vec3::Y), (Vec3::new(3.0, 0.0, 0.0), Vec3::Y)];
    let reference = |radius| {
        let params = ReferenceParams {
            radius,
            samples: 64,
            seed: 1,
        };
        reference_points(&tracer, &points, &params, None).unwrap()
    };
    for (mode, radius, centre) in [
        // Nothing lies within half a unit of the centre: open, as the reference says.
        (BakeMode::Local, 0.5, reference(0.5)[0]),
        // Everything past it does.
        (BakeMode::Local, 2.0, reference(2.0)[0]),
        // No view sees the centre: the screen-space mode has no value for it (0, counted).
        (BakeMode::Screen, 0.5, 0.0),
        // Nor is it seen from any direction.
        (BakeMode::Visibility, 0.5, 0.0),
    ] {
        let params = BakeParams {
            views: 64,
            resolution: 128,
            mode,
            ao: AoParams {
                radius: RadiusMode::World(radius),
                ..AoParams::default()
            },
        };
        let baked = bake_points(&tracer, &points, &params, None).unwrap();
        assert_eq!(baked.unseen, usize::from(mode == BakeMode::Screen), "{mode:?}");
        assert_eq!(baked.values[0], centre, "{mode:?} within {radius}");
        assert!(baked.values[1] > 0.8, "{mode:?}: {}", baked.values[1]);
    }
    assert_eq!((reference(0.5)[0], reference(2.0)[0]), (1.0, 0.0));
}

#[test]
fn bad_settings_are_refused() {
    let scene = sphere_on_plane();
    let tracer = Tracer::new(&scene);
    let params = BakeParams {
        views: 0,
        resolution: 128,
        mode: BakeMode::Screen,
        ao: AoParams::default(),
    };
    assert!(bake_points(&tracer, &[], &params, None).is_err());
    let params = BakeParams {
        views: 8,
        resolution: 4,
        ..params
    };
    assert!(bake_points(&tracer, &[], &params, None).is_err());
}
