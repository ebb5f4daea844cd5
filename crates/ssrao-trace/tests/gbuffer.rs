//! The ray-cast G-buffer against closed-form intersections (f64).

use glam::{DVec3, Vec3};
use ssrao_core::{Camera, Projection, MIN_EYE_COS};
use ssrao_scene::{AaBox, Mesh, Scene, Sphere, Volume};
use ssrao_trace::render_gbuffer;

fn camera(projection: Projection) -> Camera {
    Camera {
        eye: Vec3::new(1.5, 2.0, 6.0),
        target: Vec3::new(0.0, 0.3, 0.0),
        up: Vec3::Y,
        projection,
        near: 0.1,
        far: 100.0,
        width: 64,
        height: 48,
    }
}

/// Closed-form nearest hit of the view ray of pixel (x, y) in f64: (depth, world normal).
fn analytic(camera: &Camera, x: u32, y: u32, sphere: (DVec3, f64), aabb: (DVec3, DVec3)) -> Option<(f64, DVec3)> {
    let view = camera.view_matrix().as_dmat4();
    let to_world = view.inverse();
    let (o, d) = camera.view_ray(x, y);
    let (o, d) = (
        to_world.transform_point3(o.as_dvec3()),
        to_world.transform_vector3(d.as_dvec3()).normalize(),
    );
    let mut best: Option<(f64, DVec3)> = None;
    let (c, r) = sphere;
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.length_squared() - r * r);
    if disc >= 0.0 {
        let t = -b - disc.sqrt();
        if t > 0.0 {
            best = Some((t, (o + d * t - c) / r));
        }
    }
    let (lo, hi) = aabb;
    let t0 = (lo - o) / d;
    let t1 = (hi - o) / d;
    let (near, far) = (t0.min(t1), t0.max(t1));
    let enter = near.max_element();
    if enter <= far.min_element() && enter > 0.0 && best.is_none_or(|(t, _)| enter < t) {
        let axis = if near.x == enter {
            0
        } else if near.y == enter {
            1
        } else {
            2
        };
        let mut n = DVec3::ZERO;
        n[axis] = -d[axis].signum();
        best = Some((enter, n));
    }
    best.map(|(t, n)| (-(view.transform_point3(o + d * t)).z, n))
}

#[test]
fn gbuffer_matches_closed_form_spheres_and_boxes() {
    let mut scene = Scene::new("analytic");
    scene.spheres.push(Sphere {
        center: Vec3::new(0.3, 1.0, 0.2),
        radius: 1.0,
        color: [1.0; 3],
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(-2.0, -0.5, -2.0),
        max: Vec3::new(2.0, 0.0, 2.0),
        color: [1.0; 3],
        inward: false,
    });
    for projection in [
        Projection::Perspective { fov_y_deg: 50.0 },
        Projection::Orthographic { half_height: 3.0 },
    ] {
        let camera = camera(projection);
        let gb = render_gbuffer(&scene, &camera);
        let view = camera.view_matrix().as_dmat4();
        let (mut compared, mut silhouettes) = (0, 0);
        for y in 0..camera.height {
            for x in 0..camera.width {
                let i = gb.index(x, y);
                let expect = analytic(
                    &camera,
                    x,
                    y,
                    (DVec3::new(0.3, 1.0, 0.2), 1.0),
                    (DVec3::new(-2.0, -0.5, -2.0), DVec3::new(2.0, 0.0, 2.0)),
                );
                match expect {
                    Some((depth, normal)) => {
                        assert!(gb.is_covered(i), "({x},{y}) should be covered");
                        let n_view = view.transform_vector3(normal).normalize();
                        let depth_error = (gb.depth[i] as f64 - depth).abs();
                        let normal_error = (gb.normal[i].as_dvec3() - n_view).length();
                        // Rays grazing a silhouette are ill-conditioned in f32; they are counted, not asserted.
                        if depth_error > 1e-4 || normal_error > 1e-4 {
                            silhouettes += 1;
                            continue;
                        }
                        compared += 1;
                    }
                    None => assert!(!gb.is_covered(i), "({x},{y}) should be background"),
                }
            }
        }
        assert!(
            compared > 500 && silhouettes * 100 < compared,
            "{compared} agree within 1e-4, {silhouettes} do not"
        );
    }
}

/// Voxels per side of [`sphere_field`].
const SPHERE_FIELD_SIDE: usize = 41;

/// The distance field of a unit sphere (isovalue 0, positive inside) on a grid of 41 x 41
/// voxels of spacing 0.075 in y and z and `columns` in x (41: the whole sphere, fewer: cut open
/// by the box), with the sphere's centre.
fn sphere_field(columns: usize) -> (Volume, Vec3) {
    let (n, spacing) = (SPHERE_FIELD_SIDE, 0.075f32);
    let center = Vec3::splat((n - 1) as f32 * spacing * 0.5);
    let mut data = Vec::with_capacity(columns * n * n);
    for k in 0..n {
        for j in 0..n {
            for i in 0..columns {
                data.push(1.0 - (Vec3::new(i as f32, j as f32, k as f32) * spacing).distance(center));
            }
        }
    }
    let volume = Volume {
        dims: [columns, n, n],
        spacing: Vec3::splat(spacing),
        origin: Vec3::ZERO,
        data,
        iso: 0.0,
        color: [1.0; 3],
    };
    (volume, center)
}

/// A 48 x 48 view of [`sphere_field`]'s sphere from the front, a little above and to the side.
fn sphere_field_camera(center: Vec3) -> Camera {
    Camera {
        eye: center + Vec3::new(0.5, 0.8, 4.0),
        target: center,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 50.0,
        width: 48,
        height: 48,
    }
}

#[test]
fn isosurface_of_a_sphere_distance_field_matches_the_sphere() {
    let radius = 1.0;
    let (volume, center) = sphere_field(SPHERE_FIELD_SIDE);
    let mut volume_scene = Scene::new("volume");
    volume_scene.volumes.push(volume);
    let mut sphere_scene = Scene::new("sphere");
    sphere_scene.spheres.push(Sphere {
        center,
        radius,
        color: [1.0; 3],
    });
    let camera = sphere_field_camera(center);
    let a = render_gbuffer(&volume_scene, &camera);
    let b = render_gbuffer(&sphere_scene, &camera);
    let center_view = camera.world_to_view(center);
    let positions = a.position.as_ref().unwrap();
    let mut compared = 0;
    for (i, position) in positions.iter().enumerate() {
        if a.is_covered(i) && b.is_covered(i) {
            // Trilinear interpolation of a distance field moves the surface by O(h^2 / R)
            // (about 0.002 here); measure it radially, as depth exaggerates it at grazing angles.
            let radial = (position.distance(center_view) - radius).abs();
            assert!(radial < 0.005, "surface {radial} off the sphere");
            let facing = b.normal[i].dot((-*position).normalize());
            if facing > 0.2 {
                assert!(
                    (a.normal[i] - b.normal[i]).length() < 0.03,
                    "normal {:?} vs {:?}",
                    a.normal[i],
                    b.normal[i]
                );
            }
            compared += 1;
        }
    }
    assert!(compared > 600, "{compared}");
    let mismatched = (0..a.len()).filter(|&i| a.is_covered(i) != b.is_covered(i)).count();
    assert!(
        mismatched <= 24,
        "coverage differs on {mismatched} pixels (silhouette only)"
    );
}

/// A volume's normals do not depend on its values' unit: the squared gradient of values near
/// 1e25 overflowed f32 (every normal then faced the eye) and of values near 1e-25 underflowed.
#[test]
fn volume_normals_do_not_depend_on_the_values_unit() {
    let view = |scale: f32| {
        let (mut volume, center) = sphere_field(SPHERE_FIELD_SIDE);
        volume.data.iter_mut().for_each(|v| *v *= scale);
        let mut scene = Scene::new("scaled values");
        scene.volumes.push(volume);
        let camera = sphere_field_camera(center);
        render_gbuffer(&scene, &camera)
    };
    let unit = view(1.0);
    let covered = (0..unit.len()).filter(|&i| unit.is_covered(i)).count();
    assert!(covered > 600, "{covered}");
    for scale in [1e-30f32, 1e-25, 1e25, 1e30] {
        let gb = view(scale);
        let worst = (0..unit.len())
            .filter(|&i| unit.is_covered(i))
            .map(|i| (gb.normal[i] - unit.normal[i]).length())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "values times {scale}: normals differ by {worst}");
    }
}

/// The scene and camera of [`gbuffer_matches_closed_form_spheres_and_boxes`], every length
/// times `scale`.
fn scaled_view(scale: f32) -> (Scene, Camera) {
    let mut scene = Scene::new("scaled");
    scene.spheres.push(Sphere {
        center: Vec3::new(0.3, 1.0, 0.2) * scale,
        radius: scale,
        color: [1.0; 3],
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(-2.0, -0.5, -2.0) * scale,
        max: Vec3::new(2.0, 0.0, 2.0) * scale,
        color: [1.0; 3],
        inward: false,
    });
    let base = camera(Projection::Perspective { fov_y_deg: 50.0 });
    let camera = Camera {
        eye: base.eye * scale,
        target: base.target * scale,
        near: base.near * scale,
        far: base.far * scale,
        ..base
    };
    (scene, camera)
}

/// Micrometre-sized and kilometre-sized scenes render as the unit scene does: the BVH library
/// ignores the first 1e-4 of every ray, which in world units hid any scene closer than that.
#[test]
fn gbuffer_does_not_depend_on_the_scene_scale() {
    let (unit_scene, unit_camera) = scaled_view(1.0);
    let unit = render_gbuffer(&unit_scene, &unit_camera);
    let covered = (0..unit.depth.len()).filter(|&i| unit.is_covered(i)).count();
    assert!(covered > 700, "{covered} covered pixels");
    for scale in [1e-6f32, 3e-5, 4e4] {
        let (scene, camera) = scaled_view(scale);
        let gb = render_gbuffer(&scene, &camera);
        let (mut same, mut differ) = (0, 0);
        for i in 0..unit.depth.len() {
            match (unit.is_covered(i), gb.is_covered(i)) {
                (true, true) => {
                    let depth_error = (gb.depth[i] / scale - unit.depth[i]).abs() / unit.depth[i];
                    let normal_error = (gb.normal[i] - unit.normal[i]).length();
                    if depth_error < 1e-4 && normal_error < 1e-3 {
                        same += 1;
                    } else {
                        differ += 1;
                    }
                }
                (false, false) => {}
                _ => differ += 1,
            }
        }
        // Silhouette pixels may flip with the rounding of the scaled coordinates.
        assert!(
            same >= covered - covered / 50 && differ <= covered / 50,
            "scale {scale}: {same} of {covered} pixels agree, {differ} differ"
        );
    }
}

/// A unit sphere at the origin of `segments` x `rings` flat facets with its exact (radial)
/// vertex normals: a smooth mesh whose interpolated normals face away from the eye along the
/// silhouette. `inside_out` winds every triangle the other way and negates the normals, as
/// a file exported inside out holds them.
fn coarse_sphere(segments: u32, rings: u32, inside_out: bool) -> Mesh {
    let mut mesh = Mesh::default();
    for ring in 0..=rings {
        let polar = std::f32::consts::PI * ring as f32 / rings as f32;
        for segment in 0..segments {
            let azimuth = std::f32::consts::TAU * segment as f32 / segments as f32;
            let p = Vec3::new(polar.sin() * azimuth.cos(), polar.cos(), polar.sin() * azimuth.sin());
            mesh.positions.push(p);
            mesh.normals.push(if inside_out { -p } else { p });
        }
    }
    for ring in 0..rings {
        for segment in 0..segments {
            let at = |r: u32, s: u32| r * segments + s % segments;
            let (a, b) = (at(ring, segment), at(ring, segment + 1));
            let (c, d) = (at(ring + 1, segment), at(ring + 1, segment + 1));
            for [i, j, k] in [[a, b, d], [a, d, c]] {
                mesh.triangles.push(if inside_out { [i, k, j] } else { [i, j, k] });
            }
        }
    }
    mesh.color = [1.0; 3];
    mesh
}

/// Every mesh normal of the G-buffer faces the eye (cosine at least `MIN_EYE_COS`) and points
/// out of the surface, for a smooth coarse mesh wound either way: the interpolated normals that
/// face away along the silhouette are bent towards the eye, not negated into the sphere, and an
/// inside-out file shows the same normals.
#[test]
fn mesh_normals_face_the_eye_and_out_of_the_surface() {
    let camera = Camera {
        eye: Vec3::new(0.5, 0.8, 3.5),
        target: Vec3::ZERO,
        width: 160,
        height: 120,
        projection: Projection::Perspective { fov_y_deg: 45.0 },
        ..camera(Projection::Perspective { fov_y_deg: 45.0 })
    };
    let centre = camera.view_matrix().transform_point3(Vec3::ZERO);
    let mut outward = Vec::new();
    for inside_out in [false, true] {
        let mut scene = Scene::new("coarse sphere");
        scene.meshes.push(coarse_sphere(12, 8, inside_out));
        let gb = render_gbuffer(&scene, &camera);
        let (mut covered, mut bent) = (0, 0);
        for y in 0..camera.height {
            for x in 0..camera.width {
                let i = gb.index(x, y);
                if !gb.is_covered(i) {
                    continue;
                }
                covered += 1;
                let (_, ray) = camera.view_ray(x, y);
                let normal = gb.normal[i];
                let eye_cos = -normal.dot(ray);
                assert!(
                    eye_cos >= MIN_EYE_COS - 1e-4,
                    "inside out {inside_out}, pixel ({x}, {y}): normal {normal} faces away (cos {eye_cos})"
                );
                let radial = (gb.position_at(&camera, x, y) - centre).normalize();
                assert!(
                    normal.dot(radial) > 0.7,
                    "inside out {inside_out}, pixel ({x}, {y}): normal {normal} points into the \
                        sphere (radial {radial})"
                );
                if eye_cos < MIN_EYE_COS + 1e-4 {
                    bent += 1;
                }
            }
        }
        assert!(covered > 5000, "{covered} covered pixels");
        // The silhouette is where the test bites: some normals there had to be bent.
        assert!(bent > 20, "inside out {inside_out}: only {bent} bent normals");
        outward.push(gb.normal);
    }
    let differing = outward[0]
        .iter()
        .zip(&outward[1])
        .filter(|(a, b)| (**a != Vec3::ZERO || **b != Vec3::ZERO) && a.dot(**b) < 0.9999)
        .count();
    assert!(differing <= 8, "the inside-out sphere differs on {differing} pixels");
}

/// A volume cut open by its box (a sphere's distance field whose box ends 0.525 past the centre
/// along x): where a ray enters the box already inside the surface, the G-buffer holds the cut
/// face and its normal (+x), not the gradient of the values beside the cut.
#[test]
fn a_volume_cut_open_by_its_box_shows_the_face_normal() {
    let cut = 28;
    let (volume, center) = sphere_field(cut);
    let face_x = (cut - 1) as f32 * volume.spacing.x;
    let mut scene = Scene::new("cut volume");
    scene.volumes.push(volume);
    let camera = Camera {
        eye: center + Vec3::new(4.0, 0.8, 0.5),
        target: center,
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        near: 0.1,
        far: 50.0,
        width: 64,
        height: 64,
    };
    let gb = render_gbuffer(&scene, &camera);
    let to_world = camera.view_matrix().inverse();
    let face_normal = camera.view_matrix().transform_vector3(Vec3::X);
    let mut on_face = 0;
    for y in 0..camera.height {
        for x in 0..camera.width {
            let i = gb.index(x, y);
            if !gb.is_covered(i) {
                continue;
            }
            let world = to_world.transform_point3(gb.position_at(&camera, x, y));
            if (world.x - face_x).abs() < 1e-3 {
                on_face += 1;
                assert!(
                    (gb.normal[i] - face_normal).length() < 1e-5,
                    "pixel ({x}, {y}) on the cut: normal {} instead of the face's {face_normal}",
                    gb.normal[i]
                );
            }
        }
    }
    // The cut is a disk of radius 0.85: about a third of the sphere's pixels.
    assert!(on_face > 300, "{on_face} pixels on the cut face");
}
