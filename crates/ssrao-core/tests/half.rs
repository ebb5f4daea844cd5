//! Half-resolution AO (`Resolution::Half`): the reduced frame, the upsample, and how close the
//! result stays to the full-resolution AO on ray-cast scenes.

use glam::Vec3;
use ssrao_core::kernel::half::{downsample, half_camera, upsample};
use ssrao_core::*;
use ssrao_scene::{builtin, AaBox, Scene};
use ssrao_trace::render_gbuffer;

fn framed(scene: &Scene, width: u32, height: u32) -> Camera {
    scene
        .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, width, height)
        .unwrap()
}

fn half_of(params: AoParams) -> AoParams {
    AoParams {
        resolution: Resolution::Half,
        ..params
    }
}

/// A wall facing the camera at 10 with a box standing in front of it at 9: a depth edge of 10%
/// along the box's outline, within the default clamp's reach.
fn box_before_wall() -> (Scene, Camera) {
    let mut scene = Scene::new("box before a wall");
    scene.boxes.push(AaBox {
        min: Vec3::new(-6.0, -4.0, -10.5),
        max: Vec3::new(6.0, 4.0, -10.0),
        color: [0.8; 3],
        inward: false,
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(-1.0, -1.0, -9.6),
        max: Vec3::new(1.0, 1.0, -9.0),
        color: [0.8; 3],
        inward: false,
    });
    let camera = Camera {
        eye: Vec3::ZERO,
        target: Vec3::new(0.0, 0.0, -1.0),
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 40.0 },
        width: 161,
        height: 121,
        near: 0.1,
        far: 100.0,
    };
    (scene, camera)
}

#[test]
fn the_reduced_camera_spans_the_frame_with_pixels_twice_as_large() {
    for (width, height) in [(64, 48), (63, 47), (1, 1), (2, 5)] {
        for projection in [
            Projection::Perspective { fov_y_deg: 50.0 },
            Projection::Orthographic { half_height: 3.0 },
        ] {
            let camera = Camera {
                eye: Vec3::new(0.0, 0.0, 5.0),
                target: Vec3::ZERO,
                up: Vec3::Y,
                projection,
                width,
                height,
                near: 0.1,
                far: 100.0,
            };
            let reduced = half_camera(&camera);
            assert_eq!((reduced.width, reduced.height), (width.div_ceil(2), height.div_ceil(2)));
            // A reduced pixel is two frame pixels wide, and the reduced frame is centred on the
            // frame's axis: its edges lie half a frame pixel out where a side is odd.
            let scale = camera.pixels_per_unit(5.0) / reduced.pixels_per_unit(5.0);
            assert!((scale - 2.0).abs() < 1e-4, "{width}x{height} {projection:?}: {scale}");
            // Edge to edge: the centres' span and one pixel.
            let span = |c: &Camera| {
                c.unproject(c.width - 1, c.height - 1, 5.0) - c.unproject(0, 0, 5.0)
                    + Vec3::new(1.0, -1.0, 0.0) / c.pixels_per_unit(5.0)
            };
            let grown = span(&reduced) - span(&camera);
            let expected = Vec3::new((width % 2) as f32, -((height % 2) as f32), 0.0) / camera.pixels_per_unit(5.0);
            assert!(
                (grown - expected).length() < 1e-4,
                "{width}x{height}: {grown} vs {expected}"
            );
        }
    }
}

#[test]
fn the_reduced_frame_keeps_one_corner_of_each_block() {
    let (scene, camera) = box_before_wall();
    let full = render_gbuffer(&scene, &camera);
    let mut half = full.clone();
    let reduced = downsample(&full, &camera, &mut half);
    assert_eq!((half.width, half.height), (reduced.width, reduced.height));
    assert_eq!((half.width, half.height), (81, 61));
    let positions = half.position.as_ref().unwrap();
    for hy in 0..half.height {
        for hx in 0..half.width {
            let index = half.index(hx, hy);
            let kept = full.index(2 * hx, 2 * hy);
            assert_eq!(half.depth[index].to_bits(), full.depth[kept].to_bits());
            assert_eq!(half.normal[index], full.normal[kept]);
            if half.is_covered(index) {
                let expected = reduced.unproject(hx, hy, half.depth[index]);
                assert!((positions[index] - expected).length() < 1e-6);
            }
        }
    }
    // Without stored positions in, none out.
    let depth_only = full.clone().without_positions();
    downsample(&depth_only, &camera, &mut half);
    assert!(half.position.is_none());
}

/// Found by looking at a bunny on its ground: a reduced pixel that kept another corner where
/// its own was background sat off the plane of its neighbours and drew a dark line along every
/// silhouette. A slab's edge against the background stays as open as at full resolution.
#[test]
fn silhouettes_stay_open() {
    let mut scene = Scene::new("a slab seen obliquely");
    scene.boxes.push(AaBox {
        min: Vec3::new(-3.0, -0.2, -3.0),
        max: Vec3::new(3.0, 0.0, 3.0),
        color: [0.8; 3],
        inward: false,
    });
    let camera = Camera {
        eye: Vec3::new(1.3, 2.2, 4.1),
        target: Vec3::new(0.2, 0.0, 0.3),
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 50.0 },
        width: 160,
        height: 120,
        near: 0.1,
        far: 100.0,
    };
    let full = render_gbuffer(&scene, &camera);
    let radius = scene.bounding_sphere().unwrap().1;
    for preset in [Preset::Fast, Preset::Default] {
        let at_half = compute_ao(&full, &camera, radius, &half_of(preset.params())).unwrap();
        let at_full = compute_ao(&full, &camera, radius, &preset.params()).unwrap();
        // The top face (its normal, in view space), open at full resolution: so at half.
        let up = camera.view_matrix().transform_vector3(Vec3::Y);
        let top: Vec<usize> = (0..full.len())
            .filter(|&i| full.is_covered(i) && full.normal[i].dot(up) > 0.99 && at_full.data[i] > 0.999)
            .collect();
        assert!(top.len() > 3000, "{}", top.len());
        let darkest = top.iter().map(|&i| at_half.data[i]).fold(1.0, f32::min);
        assert!(darkest > 0.98, "{preset}: {darkest}");
    }
}

#[test]
fn the_upsample_takes_no_value_from_across_a_depth_edge() {
    let (scene, camera) = box_before_wall();
    let full = render_gbuffer(&scene, &camera);
    let mut half = full.clone();
    downsample(&full, &camera, &mut half);
    // The wall's values 0, the box's 1: a pixel of either surface may take only its own.
    let planted = AoImage {
        width: half.width,
        height: half.height,
        data: half.depth.iter().map(|&d| if d < 9.5 { 1.0 } else { 0.0 }).collect(),
    };
    let mut out = AoImage::filled(0, 0, 1.0);
    upsample(&planted, &half, &full, true, &mut Default::default(), &mut out);
    let mut worst: f32 = 0.0;
    for (index, &depth) in full.depth.iter().enumerate() {
        if depth.is_finite() {
            let own = if depth < 9.5 { 1.0 } else { 0.0 };
            worst = worst.max((out.data[index] - own).abs());
        } else {
            assert_eq!(out.data[index], 1.0);
        }
    }
    assert!(worst < 1e-3, "a value crossed the edge: {worst}");
    // A constant is kept exactly where every weight is finite.
    let constant = AoImage::filled(half.width, half.height, 0.625);
    upsample(&constant, &half, &full, true, &mut Default::default(), &mut out);
    for (index, &depth) in full.depth.iter().enumerate() {
        if depth.is_finite() {
            assert!((out.data[index] - 0.625).abs() < 1e-6);
        }
    }
}

#[test]
fn the_wall_beside_the_box_keeps_its_full_resolution_ao() {
    let (scene, camera) = box_before_wall();
    let full = render_gbuffer(&scene, &camera);
    let radius = scene.bounding_sphere().unwrap().1;
    // A world radius that reaches from the wall to the box's face: the wall darkens round the box.
    let params = AoParams {
        radius: RadiusMode::World(1.5),
        rotate_per_pixel: false,
        ..Preset::Default.params()
    };
    let at_full = compute_ao(&full, &camera, radius, &params).unwrap();
    let at_half = compute_ao(&full, &camera, radius, &half_of(params)).unwrap();
    // Wall pixels within 3 pixels of the box's outline.
    let near_edge = |x: u32, y: u32| {
        let wall = full.depth[full.index(x, y)] > 9.5;
        let x0 = x.saturating_sub(3);
        let y0 = y.saturating_sub(3);
        wall && (y0..(y + 4).min(full.height))
            .any(|yy| (x0..(x + 4).min(full.width)).any(|xx| full.depth[full.index(xx, yy)] < 9.5))
    };
    let (mut count, mut brighter, mut total): (usize, f32, f32) = (0, 0.0, 0.0);
    for y in 0..full.height {
        for x in 0..full.width {
            if near_edge(x, y) {
                count += 1;
                let i = full.index(x, y);
                brighter = brighter.max(at_half.data[i] - at_full.data[i]);
                total += (at_half.data[i] - at_full.data[i]).abs();
            }
        }
    }
    assert!(count > 200, "{count}");
    let darkest = at_full.data.iter().copied().fold(1.0, f32::min);
    assert!(darkest < 0.85, "the box does not shade the wall: {darkest}");
    // The box's face is open (1): a value taken from it would brighten the wall by up to 0.3.
    // What the wall does differ by is resolution: right at the edge its AO falls by 0.02 a pixel,
    // which half resolution resolves over two (0.026 brighter in the column beside the box), and
    // without the per-pixel rotation the full-resolution AO steps by 0.1 from one row to the next
    // where the box's edge lines up with the march directions, a step half resolution spreads
    // over one more row (darker there). Both are small in the mean.
    assert!(brighter <= 0.03, "the wall took the box's value: {brighter}");
    let mean = total / count as f32;
    assert!(mean <= 0.01, "mean difference {mean} over {count} pixels");
}

#[test]
fn half_resolution_stays_close_to_full_resolution_on_every_builtin_scene() {
    for name in builtin::NAMES {
        let scene = builtin::builtin(name).unwrap();
        let camera = framed(&scene, 192, 128);
        let radius = scene.bounding_sphere().unwrap().1;
        for (gbuffer, label) in [
            (render_gbuffer(&scene, &camera), "stored positions"),
            (render_gbuffer(&scene, &camera).without_positions(), "depth only"),
        ] {
            for preset in [Preset::Fast, Preset::Default] {
                let params = preset.params();
                let full = compute_ao(&gbuffer, &camera, radius, &params).unwrap();
                let half = compute_ao(&gbuffer, &camera, radius, &half_of(params)).unwrap();
                let mask: Vec<bool> = gbuffer.depth.iter().map(|d| d.is_finite()).collect();
                let metrics = compare(&half, &full, &mask);
                assert!(
                    // The lattice's bars are one or two pixels wide at this size: half
                    // resolution cannot hold them, and says so in the documentation.
                    name == "lattice" || (metrics.mae < 0.03 && metrics.bias.abs() < 0.01),
                    "{name} {label} {preset}: {metrics:?}"
                );
                for (i, (&h, &d)) in half.data.iter().zip(&gbuffer.depth).enumerate() {
                    assert!((0.0..=1.0).contains(&h), "{name}: pixel {i} = {h}");
                    if !d.is_finite() {
                        assert_eq!(h, 1.0, "{name}: background pixel {i}");
                    }
                }
            }
        }
    }
}
