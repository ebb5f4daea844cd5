//! Pass 1 on the GPU against the CPU ray-cast G-buffer, golden images per geometry kind, and
//! the per-vertex variant against its CPU twin.

mod common;

use common::*;
use ssrao_core::{vertex_ao, BlurParams, GBuffer, Preset, Projection};
use ssrao_wgpu::{FrameSource, RenderOptions};
use std::path::PathBuf;

/// Pixels on a silhouette: any 4-neighbour differs in coverage or in depth by more than 2 %.
fn on_silhouette(gb: &GBuffer, x: u32, y: u32) -> bool {
    let d = gb.depth[gb.index(x, y)];
    let neighbours = [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)];
    neighbours.iter().any(|&(dx, dy)| {
        let (qx, qy) = (x as i32 + dx, y as i32 + dy);
        if qx < 0 || qy < 0 || qx >= gb.width as i32 || qy >= gb.height as i32 {
            return false;
        }
        let q = gb.depth[gb.index(qx as u32, qy as u32)];
        q.is_finite() != d.is_finite() || (d.is_finite() && (q - d).abs() > 0.02 * d)
    })
}

/// Pass 1 of the GPU pipeline for `scene` seen by `camera`, read back.
fn raster_gbuffer(
    renderer: &mut ssrao_wgpu::Renderer,
    scene: &ssrao_scene::Scene,
    camera: &ssrao_core::Camera,
) -> GBuffer {
    let (_, bounding_radius) = scene.bounding_sphere().unwrap();
    let uploaded = renderer.upload(scene).unwrap();
    renderer
        .render(
            FrameSource::Scene(&uploaded),
            camera,
            bounding_radius,
            &RenderOptions::default(),
        )
        .unwrap();
    renderer.read_frame().unwrap().gbuffer
}

fn check_gbuffer(kind: &str, projection: Projection) {
    let Some(mut renderer) = renderer() else { return };
    let scene = scene(kind);
    let camera = camera(&scene, 256, 192, projection);
    let traced = ssrao_trace::render_gbuffer(&scene, &camera);
    let raster = raster_gbuffer(&mut renderer, &scene, &camera);
    let (mut considered, mut agree) = (0usize, 0usize);
    for y in 0..camera.height {
        for x in 0..camera.width {
            let i = traced.index(x, y);
            if !traced.is_covered(i) && !raster.is_covered(i) {
                continue;
            }
            if on_silhouette(&traced, x, y) || on_silhouette(&raster, x, y) {
                continue;
            }
            considered += 1;
            let (dc, dg) = (traced.depth[i], raster.depth[i]);
            let depth_ok = dc.is_finite() && dg.is_finite() && (dc - dg).abs() <= 1e-3 * dc;
            let normal_ok = traced.normal[i].dot(raster.normal[i]) >= 0.99;
            // The GPU stores albedo in 8 bits; interpolated vertex colours may round either way.
            let albedo_error = (0..3)
                .map(|c| (traced.albedo[i][c] - raster.albedo[i][c]).abs())
                .fold(0.0f32, f32::max);
            let albedo_ok = albedo_error <= 1.5 / 255.0;
            if depth_ok && normal_ok && albedo_ok {
                agree += 1;
            }
        }
    }
    let fraction = agree as f64 / considered.max(1) as f64;
    eprintln!("{kind} {projection:?}: {agree}/{considered} pixels agree");
    assert!(considered > 500, "{kind}: too few covered pixels ({considered})");
    assert!(
        fraction >= 0.99,
        "{kind} {projection:?}: only {:.2}% agree",
        fraction * 100.0
    );
}

#[test]
fn raster_gbuffer_matches_ray_cast_mesh() {
    check_gbuffer("mesh", perspective());
    check_gbuffer("colored-mesh", perspective());
    check_gbuffer("inside-out-mesh", perspective());
    check_gbuffer("fence", perspective());
    check_gbuffer("room", perspective());
}

/// Cut-out masks: the rasteriser discards the texels the ray caster passes through, so both see
/// the cards behind and the ground through the same holes.
#[test]
fn raster_gbuffer_matches_ray_cast_cut_out_cards() {
    let Some(mut renderer) = renderer() else { return };
    check_gbuffer("masked-cards", perspective());
    // The holes are there: without the mask, every pixel inside a card's outline would be the card.
    let scene = scene("masked-cards");
    let camera = camera(&scene, 256, 192, perspective());
    let opaque = {
        let mut opaque = scene.clone();
        opaque.meshes.iter_mut().for_each(|mesh| mesh.mask = None);
        opaque
    };
    let (cut, whole) = (
        raster_gbuffer(&mut renderer, &scene, &camera),
        raster_gbuffer(&mut renderer, &opaque, &camera),
    );
    let through = (0..cut.depth.len())
        .filter(|&i| cut.depth[i] > whole.depth[i] * 1.01)
        .count();
    eprintln!("{through} pixels see through the holes");
    assert!(through > 2000, "{through} pixels see through the holes");
}

/// Every raster normal faces the eye, as the CPU's do (`ssrao_core::face_eye`): the teddy
/// bear's smooth normals along its silhouettes, and every normal of the bear wound inside out,
/// which the mesh shader once wrote facing away (an AO image black all over).
#[test]
fn raster_normals_face_the_eye() {
    let Some(mut renderer) = renderer() else { return };
    for kind in ["mesh", "inside-out-mesh"] {
        let scene = scene(kind);
        let camera = camera(&scene, 256, 192, perspective());
        let raster = raster_gbuffer(&mut renderer, &scene, &camera);
        let (mut covered, mut least) = (0, f32::INFINITY);
        for y in 0..camera.height {
            for x in 0..camera.width {
                let i = raster.index(x, y);
                if raster.is_covered(i) {
                    covered += 1;
                    least = least.min(-raster.normal[i].dot(camera.view_ray(x, y).1));
                }
            }
        }
        assert!(covered > 5000, "{kind}: {covered} covered pixels");
        assert!(
            least >= ssrao_core::MIN_EYE_COS - 2e-3,
            "{kind}: a normal faces away from the eye (cosine {least})"
        );
    }
}

#[test]
fn impostor_gbuffer_matches_ray_cast_spheres_and_cylinders() {
    check_gbuffer("molecule", perspective());
    check_gbuffer("ball-and-stick", perspective());
    check_gbuffer("default", Projection::Orthographic { half_height: 1.0 });
}

/// A million atoms through the impostor pipeline (the scale case), on the software driver too.
#[test]
fn a_million_atom_lattice_renders_like_the_ray_cast() {
    check_gbuffer("lattice", perspective());
}

#[test]
fn raymarched_gbuffer_matches_ray_cast_volume() {
    check_gbuffer("volume", perspective());
    check_gbuffer("cut-volume", perspective());
    check_gbuffer("bright-volume", perspective());
}

/// Golden AO images of the GPU pipeline, one per geometry kind (regenerate with SSRAO_BLESS=1).
/// A different GPU may rasterise edges differently, so the check is on the mean difference and
/// on 99% of pixels, not on every pixel.
#[test]
fn golden_images_per_geometry_kind() {
    let Some(mut renderer) = renderer() else { return };
    for kind in ["mesh", "molecule", "volume"] {
        let scene = scene(kind);
        let camera = camera(&scene, 128, 96, perspective());
        let (_, bounding_radius) = scene.bounding_sphere().unwrap();
        let uploaded = renderer.upload(&scene).unwrap();
        let options = RenderOptions {
            params: Preset::Default.params(),
            ..RenderOptions::default()
        };
        renderer
            .render(FrameSource::Scene(&uploaded), &camera, bounding_radius, &options)
            .unwrap();
        let ao = renderer.read_frame().unwrap().ao;
        let pixels: Vec<u8> = ao
            .data
            .iter()
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/golden/gpu-{kind}-ao-128x96.png"));
        if std::env::var_os("SSRAO_BLESS").is_some() {
            image::GrayImage::from_raw(128, 96, pixels.clone())
                .unwrap()
                .save(&path)
                .unwrap();
        }
        let golden = image::open(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (SSRAO_BLESS=1 writes it)", path.display()))
            .to_luma8();
        let diffs: Vec<i32> = golden
            .as_raw()
            .iter()
            .zip(&pixels)
            .map(|(&a, &b)| (a as i32 - b as i32).abs())
            .collect();
        let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
        let close = diffs.iter().filter(|&&d| d <= 8).count() as f64 / diffs.len() as f64;
        let darkest = *pixels.iter().min().unwrap();
        assert!(
            darkest < 200,
            "{kind}: the AO image has no occlusion at all (min {darkest})"
        );
        assert!(
            mean < 1.0 && close >= 0.99,
            "{kind}: mean |diff| {mean:.3}, {:.2}% within 8",
            close * 100.0
        );
    }
}

#[test]
fn per_vertex_variant_matches_its_cpu_twin() {
    let Some(mut renderer) = renderer() else { return };
    let scene = scene("mesh");
    let camera = camera(&scene, 128, 96, perspective());
    let (_, bounding_radius) = scene.bounding_sphere().unwrap();
    let uploaded = renderer.upload(&scene).unwrap();
    let params = Preset::Seed.params();
    let options = RenderOptions {
        params,
        blur: BlurParams {
            radius: 0,
            ..BlurParams::default()
        },
        per_vertex: true,
        ..RenderOptions::default()
    };
    renderer
        .render(FrameSource::Scene(&uploaded), &camera, bounding_radius, &options)
        .unwrap();
    let frame = renderer.read_frame().unwrap();
    let gpu = renderer.read_vertex_ao().unwrap();
    // The same vertices in the same order as the upload: meshes, then the ground's box faces.
    let view = camera.view_matrix();
    let mut points = Vec::new();
    for mesh in &scene.meshes {
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            points.push((view.transform_point3(*p), view.transform_vector3(*n)));
        }
    }
    assert!(gpu.len() >= points.len());
    let cpu = vertex_ao(&frame.gbuffer, &camera, bounding_radius, &params, &points).unwrap();
    let within = cpu
        .iter()
        .zip(&gpu)
        .filter(|(c, g)| (*c - *g).abs() <= 2.0 / 255.0)
        .count();
    let occluded = cpu.iter().filter(|&&c| c < 0.9).count();
    eprintln!("per-vertex: {within}/{} within 2/255, {occluded} occluded", cpu.len());
    assert!(occluded > 10, "the test mesh should have occluded vertices");
    assert!(within as f64 >= 0.999 * cpu.len() as f64);
    // The interpolated image differs from the per-pixel one only where meshes are, and is
    // darker where the per-pixel AO is.
    let per_pixel = {
        let options = RenderOptions {
            per_vertex: false,
            ..options
        };
        renderer
            .render(FrameSource::Scene(&uploaded), &camera, bounding_radius, &options)
            .unwrap();
        renderer.read_frame().unwrap().ao_raw
    };
    let mean = |img: &ssrao_core::AoImage| img.data.iter().sum::<f32>() / img.data.len() as f32;
    let (mv, mp) = (mean(&frame.ao_raw), mean(&per_pixel));
    assert!((mv - mp).abs() < 0.05, "per-vertex mean {mv} vs per-pixel {mp}");
    assert!(
        frame.ao_raw.data != per_pixel.data,
        "the per-vertex image equals the per-pixel one"
    );
}
