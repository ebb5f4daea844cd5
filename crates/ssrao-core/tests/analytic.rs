//! Analytic checks of the AO kernel on G-buffers built from exact plane intersections.
//! The closed forms are derived in ARCHITECTURE.md ("Analytic cases").

use glam::Vec3;
use ssrao_core::*;

/// A plane restricted to a half-space: points with `bound.dot(p - point) >= 0` (or all points
/// when `bound` is zero).
#[derive(Clone, Copy)]
struct HalfPlane {
    point: Vec3,
    normal: Vec3,
    bound: Vec3,
    color: [f32; 3],
}

fn plane(point: Vec3, normal: Vec3) -> HalfPlane {
    HalfPlane {
        point,
        normal: normal.normalize(),
        bound: Vec3::ZERO,
        color: [0.8; 3],
    }
}

/// Ray-casts analytic half-planes into a G-buffer (world space in, view space stored).
fn planes_gbuffer(camera: &Camera, planes: &[HalfPlane]) -> GBuffer {
    let view = camera.view_matrix();
    let to_world = view.inverse();
    let mut gb = GBuffer::new(camera.width, camera.height);
    for y in 0..camera.height {
        for x in 0..camera.width {
            let (o_view, d_view) = camera.view_ray(x, y);
            let (o, d) = (to_world.transform_point3(o_view), to_world.transform_vector3(d_view));
            let mut best: Option<(f32, Vec3)> = None;
            for pl in planes {
                let denom = pl.normal.dot(d);
                if denom.abs() < 1e-12 {
                    continue;
                }
                let t = pl.normal.dot(pl.point - o) / denom;
                let hit = o + d * t;
                if t > 0.0 && pl.bound.dot(hit - pl.point) >= -1e-6 && best.is_none_or(|(bt, _)| t < bt) {
                    best = Some((t, pl.normal));
                }
            }
            if let Some((t, n)) = best {
                let i = gb.index(x, y);
                let p = o_view + d_view * t;
                gb.depth[i] = -p.z;
                gb.position.as_mut().unwrap()[i] = p;
                let nv = view.transform_vector3(n).normalize();
                gb.normal[i] = if nv.dot(d_view) > 0.0 { -nv } else { nv };
                gb.albedo[i] = planes[0].color;
            }
        }
    }
    gb
}

fn all_modes() -> Vec<AoParams> {
    let mut out = Vec::new();
    let truth_matched = AoParams {
        estimator: Estimator::HorizonIntegral,
        ..AoParams::default()
    };
    let bitmask = AoParams {
        estimator: Estimator::VisibilityBitmask,
        ..AoParams::default()
    };
    for base in Preset::ALL.iter().map(|p| p.params()).chain([truth_matched, bitmask]) {
        for layout in [DirectionLayout::Even, DirectionLayout::SquarePerimeter] {
            for normalization in [Normalization::Hits, Normalization::Steps] {
                for term in [OcclusionTerm::Direction, OcclusionTerm::OccluderNormal] {
                    for space in [ComputeSpace::World, ComputeSpace::Screen] {
                        for normals in [NormalSource::GBuffer, NormalSource::Depth] {
                            for radius in [
                                RadiusMode::ObjectFraction(0.1),
                                RadiusMode::ViewFraction(0.05),
                                RadiusMode::World(0.7),
                            ] {
                                for mapping in [OutputMapping::Smoothstep, OutputMapping::Linear] {
                                    out.push(AoParams {
                                        layout,
                                        normalization,
                                        term,
                                        space,
                                        normals,
                                        radius,
                                        mapping,
                                        step_growth: if space == ComputeSpace::Screen { 0.01 } else { 0.0 },
                                        ..base
                                    });
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

#[test]
fn open_plane_is_unoccluded_in_every_mode() {
    let ground = plane(Vec3::ZERO, Vec3::Y);
    let views = [
        // Straight on (looking down), perspective and orthographic.
        (
            Vec3::new(0.0, 10.0, 0.0),
            Vec3::ZERO,
            Vec3::Z,
            Projection::Perspective { fov_y_deg: 40.0 },
        ),
        (
            Vec3::new(0.0, 10.0, 0.0),
            Vec3::ZERO,
            Vec3::Z,
            Projection::Orthographic { half_height: 3.0 },
        ),
        // Oblique: 30 degrees above the plane, the far part of the view still on the plane.
        (
            Vec3::new(0.0, 3.0, 5.2),
            Vec3::new(0.0, 0.0, -2.0),
            Vec3::Y,
            Projection::Perspective { fov_y_deg: 30.0 },
        ),
        (
            Vec3::new(0.0, 3.0, 5.2),
            Vec3::ZERO,
            Vec3::Y,
            Projection::Orthographic { half_height: 2.0 },
        ),
    ];
    for (eye, target, up, projection) in views {
        let camera = Camera {
            eye,
            target,
            up,
            projection,
            near: 0.1,
            far: 100.0,
            width: 48,
            height: 32,
        };
        let gb = planes_gbuffer(&camera, &[ground]);
        assert_eq!(gb.covered_count(), gb.len(), "the plane must fill the view");
        for depth_only in [false, true] {
            let gb = if depth_only {
                gb.clone().without_positions()
            } else {
                gb.clone()
            };
            for params in all_modes() {
                let ao = compute_ao(&gb, &camera, 5.0, &params).unwrap();
                for (i, v) in ao.data.iter().enumerate() {
                    assert!(
                        (v - 1.0).abs() <= 1e-6,
                        "pixel {i} = {v} for {params:?} {projection:?} depth_only={depth_only}"
                    );
                }
            }
        }
    }
}

#[test]
fn falloff_b_gives_the_target_ratio_at_d_max() {
    let base = AoParams::default();
    for d_max in [1e-3f32, 0.05, 1.0, 7.5, 300.0] {
        for target in [0.01f32, 0.2, 1.0 / 1.9, 0.9, 1.0] {
            let params = AoParams {
                falloff_target: target,
                ..base
            };
            let b = params.falloff_b(d_max);
            let ratio = (1.0 / (b * d_max * d_max + 1.0)) / (1.0 / (b * 0.0 + 1.0));
            assert!(
                (ratio - target).abs() < 1e-5,
                "d_max {d_max} target {target}: ratio {ratio}"
            );
        }
    }
}

/// Parameters of the analytic cases: the four axis directions, 1-pixel steps, `steps` taps,
/// pixel radius exactly `steps` (a huge world radius clamped by `max_radius_px`).
fn axis_params(steps: u32, normalization: Normalization, min_cos_angle: f32) -> AoParams {
    AoParams {
        layout: DirectionLayout::Even,
        directions: 4,
        rotate_per_pixel: false,
        steps,
        step_px: 1.0,
        step_growth: 0.0,
        radius: RadiusMode::World(1e6),
        max_radius_px: steps as f32,
        normalization,
        min_cos_angle,
        mapping: OutputMapping::Linear,
        occlusion_factor: 1.0,
        // The closed forms are those of the note's estimator.
        ..Preset::Seed.params()
    }
}

/// Closed form for one ray given its visible samples' (cosine, squared distance) pairs.
fn ray_value(samples: &[(f64, f64)], b: f64, min_cos: f64, steps: u32, normalization: Normalization) -> f64 {
    let counted: Vec<f64> = samples
        .iter()
        .filter(|(k, _)| *k > min_cos)
        .map(|(k, d2)| k / (b * d2 + 1.0))
        .collect();
    let sum: f64 = counted.iter().sum();
    match normalization {
        Normalization::Hits => sum / counted.len().max(1) as f64,
        Normalization::Steps => sum / steps as f64,
    }
}

/// Inside corner of a floor (y = 0, x >= 0) and a wall (x = 0, y >= 0), orthographic view along
/// the bisector. A floor pixel `a` pixels below the crease sees, on its upward ray, wall samples
/// `j` pixels up with horizon coefficient `(j - 2a) p / j`, rising in j: they count for `j > 2a`,
/// at cosine `(j - a) / sqrt(a^2 + (j - a)^2)` and squared distance `2 p^2 (a^2 + (j - a)^2)`.
/// The other three rays see only the floor (coefficient 0, or cosine 0) and add nothing.
#[test]
fn inside_corner_matches_the_closed_form() {
    let (width, height) = (16u32, 64u32);
    let half_height = 2.0f32;
    let camera = Camera {
        eye: Vec3::new(10.0, 10.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        projection: Projection::Orthographic { half_height },
        near: 0.1,
        far: 100.0,
        width,
        height,
    };
    let floor = HalfPlane {
        bound: Vec3::X,
        ..plane(Vec3::ZERO, Vec3::Y)
    };
    let wall = HalfPlane {
        bound: Vec3::Y,
        ..plane(Vec3::ZERO, Vec3::X)
    };
    let gb = planes_gbuffer(&camera, &[floor, wall]);
    let p = 2.0 * half_height as f64 / height as f64;
    for normalization in [Normalization::Hits, Normalization::Steps] {
        for min_cos in [0.2f32, 0.6] {
            let steps = 24;
            let params = axis_params(steps, normalization, min_cos);
            let ao = compute_ao(&gb, &camera, 1.0, &params).unwrap();
            let d_max = steps as f64 * p;
            let b = (1.0 / params.falloff_target as f64 - 1.0) / (d_max * d_max);
            for i in 0..8u32 {
                let a = i as f64 + 0.5;
                let samples: Vec<(f64, f64)> = (1..=steps)
                    .map(|j| j as f64)
                    .filter(|&j| j > 2.0 * a)
                    .map(|j| {
                        let rise = j - a;
                        (
                            (rise) / (a * a + rise * rise).sqrt(),
                            2.0 * p * p * (a * a + rise * rise),
                        )
                    })
                    .collect();
                let occlusion = ray_value(&samples, b, min_cos as f64, steps, normalization) / 4.0;
                let expect = 1.0 - occlusion.clamp(0.0, 1.0);
                let got = ao.get(width / 2, height / 2 + i) as f64;
                assert!(
                    (got - expect).abs() < 1e-4,
                    "row {i} ({normalization:?}, min_cos {min_cos}): got {got}, closed form {expect}"
                );
            }
        }
    }
    // The crease really is occluded and the far floor is open.
    let ao = compute_ao(&gb, &camera, 1.0, &axis_params(24, Normalization::Hits, 0.2)).unwrap();
    assert!(ao.get(8, 32) < 0.95);
    assert!((ao.get(8, 63) - 1.0).abs() < 1e-6 || ao.get(8, 63) > ao.get(8, 32));
}

/// Two parallel planes h apart, perspective camera between them at height e, looking along them.
/// A floor pixel `y_s` pixels below the horizon (depth `f e / y_s`) sees on its upward ray the
/// ceiling `j - y_s` pixels above the horizon (depth `f (h - e) / (j - y_s)`); with `key = 1/z` the
/// coefficient `[(j - y_s)/(h - e) - y_s/e] / (f j)` rises with j, so the ceiling counts where
/// `j > y_s h / e`.
#[test]
fn two_slabs_match_the_closed_form() {
    let (width, height) = (16u32, 96u32);
    let (gap, eye_height) = (1.0f32, 0.5f32);
    let fov_y_deg = 60.0f32;
    let camera = Camera {
        eye: Vec3::new(0.0, eye_height, 0.0),
        target: Vec3::new(0.0, eye_height, -1.0),
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg },
        near: 0.01,
        far: 1e5,
        width,
        height,
    };
    let gb = planes_gbuffer(
        &camera,
        &[plane(Vec3::ZERO, Vec3::Y), plane(Vec3::new(0.0, gap, 0.0), -Vec3::Y)],
    );
    let focal = height as f64 * 0.5 / (fov_y_deg as f64 * 0.5).to_radians().tan();
    let (h, e) = (gap as f64, eye_height as f64);
    for normalization in [Normalization::Hits, Normalization::Steps] {
        let steps = 40;
        let params = axis_params(steps, normalization, 0.2);
        let ao = compute_ao(&gb, &camera, 1.0, &params).unwrap();
        let column = width / 2;
        let x_px = column as f64 + 0.5 - width as f64 / 2.0;
        for i in 0..12u32 {
            let y_s = i as f64 + 0.5;
            let z_p = focal * e / y_s;
            let p_view = [x_px * z_p / focal, -e, -z_p];
            let d_max = steps as f64 * z_p / focal;
            let b = (1.0 / params.falloff_target as f64 - 1.0) / (d_max * d_max);
            let samples: Vec<(f64, f64)> = (1..=steps)
                .map(|j| j as f64)
                .filter(|&j| j > y_s * h / e)
                .map(|j| {
                    let z_o = focal * (h - e) / (j - y_s);
                    let o_view = [x_px * z_o / focal, h - e, -z_o];
                    let v = [o_view[0] - p_view[0], o_view[1] - p_view[1], o_view[2] - p_view[2]];
                    let d2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                    (v[1] / d2.sqrt(), d2)
                })
                .collect();
            let expect = 1.0 - (ray_value(&samples, b, 0.2, steps, normalization) / 4.0).clamp(0.0, 1.0);
            let got = ao.get(column, height / 2 + i) as f64;
            assert!(
                (got - expect).abs() < 1e-4,
                "row {i} ({normalization:?}): got {got}, closed form {expect}"
            );
        }
    }
}

#[test]
fn pixel_far_from_any_occluder_is_open() {
    // A plane with a small box-like bump made of a second, raised half-plane far to one side.
    let camera = Camera {
        eye: Vec3::new(0.0, 10.0, 0.0),
        target: Vec3::ZERO,
        up: Vec3::Z,
        projection: Projection::Orthographic { half_height: 4.0 },
        near: 0.1,
        far: 100.0,
        width: 64,
        height: 64,
    };
    let ground = HalfPlane {
        bound: Vec3::X,
        ..plane(Vec3::new(-4.0, 0.0, 0.0), Vec3::Y)
    };
    let step = HalfPlane {
        bound: -Vec3::X,
        point: Vec3::new(-3.0, 0.5, 0.0),
        ..plane(Vec3::new(-3.0, 0.5, 0.0), Vec3::Y)
    };
    let riser = HalfPlane {
        bound: Vec3::ZERO,
        ..plane(Vec3::new(-3.0, 0.0, 0.0), Vec3::X)
    };
    let gb = planes_gbuffer(&camera, &[ground, step, riser]);
    let params = AoParams {
        radius: RadiusMode::World(0.5),
        rotate_per_pixel: false,
        ..AoParams::default()
    };
    let ao = compute_ao(&gb, &camera, 4.0, &params).unwrap();
    let pixels_per_unit = 64.0 / 8.0;
    let mut checked = 0;
    for y in 0..64 {
        for x in 0..64 {
            // Looking down with up = +Z, screen right is world -X.
            let world_x = 4.0 - (x as f32 + 0.5) / pixels_per_unit;
            // Further than the radius (plus a pixel) from the step edge at x = -3.
            if world_x > -3.0 + 0.5 + 1.0 / pixels_per_unit {
                assert_eq!(ao.get(x, y), 1.0, "pixel ({x},{y})");
                checked += 1;
            }
        }
    }
    assert!(checked > 1000);
}
