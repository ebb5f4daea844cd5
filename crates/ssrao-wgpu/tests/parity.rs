//! CPU <-> GPU parity: every WGSL stage against its CPU twin, on real scenes.
//!
//! Tolerance for AO: |dAO| <= 2/255 on at least 99.9% of covered pixels. Both sides place every
//! sample at the same pixel and run the same arithmetic in f32, so most pixels agree to ~1e-6;
//! what remains is (a) the GPU's looser division, sqrt and acos (a few ulp), which can flip a
//! horizon comparison between two nearly equal coefficients, and (b) the half-float normals of
//! the G-buffer — both move a handful of pixels by up to one sample's contribution. 2/255 is one
//! step of an 8-bit image either way: below what an output PNG can show.

mod common;

use common::*;
use ssrao_core::params::{ComputeSpace, NormalSource, Normalization, OcclusionTerm, RadiusMode, Resolution};
use ssrao_core::{
    blur_ao, composite, compute_ao, AoParams, BlurParams, Outline, Preset, Projection, ShadingMode, PROBES,
};
use ssrao_wgpu::{FrameSource, RenderOptions};

const TOLERANCE: f32 = 2.0 / 255.0;
const REQUIRED: f64 = 0.999;

fn variants() -> Vec<(&'static str, AoParams)> {
    let seed = Preset::Seed.params();
    vec![
        ("default (visibility bitmask)", Preset::Default.params()),
        ("horizon integral", Preset::Horizon.params()),
        ("seed", seed),
        ("author", Preset::Author.params()),
        ("fast", Preset::Fast.params()),
        (
            "seed, screen space, occluder normal, Eq. 2",
            AoParams {
                space: ComputeSpace::Screen,
                term: OcclusionTerm::OccluderNormal,
                normalization: Normalization::Steps,
                ..seed
            },
        ),
        (
            "seed, normals from depth, growing steps, view radius",
            AoParams {
                normals: NormalSource::Depth,
                step_growth: 0.05,
                radius: RadiusMode::ViewFraction(0.03),
                ..seed
            },
        ),
        (
            "visibility bitmask, deeper occluders, 12 directions",
            AoParams {
                depth_ratio: 3.0,
                directions: 12,
                ..Preset::Default.params()
            },
        ),
        (
            // The clamp binds and is scaled by the frame's height (72 / 36): both sides resolve it.
            "visibility bitmask, clamp scaled above a 36-pixel reference height",
            AoParams {
                radius: RadiusMode::ObjectFraction(0.3),
                max_radius_px: 6.0,
                clamp_reference_height: 36.0,
                ..Preset::Default.params()
            },
        ),
        (
            "horizon, world radius",
            AoParams {
                radius: RadiusMode::World(0.5),
                ..Preset::Horizon.params()
            },
        ),
        (
            "visibility bitmask, half resolution",
            AoParams {
                resolution: Resolution::Half,
                ..Preset::Default.params()
            },
        ),
        (
            "seed, half resolution, normals from depth",
            AoParams {
                resolution: Resolution::Half,
                normals: NormalSource::Depth,
                ..seed
            },
        ),
    ]
}

/// GPU AO on a CPU ray-cast G-buffer against the CPU kernel on the same (uploaded) data.
fn check_ao_parity(kind: &str, projection: Projection, stored_positions: bool) {
    check_ao_parity_at(kind, projection, stored_positions, (96, 72), variants());
}

/// [`check_ao_parity`] at a frame size, for parameter sets `variants`.
fn check_ao_parity_at(
    kind: &str,
    projection: Projection,
    stored_positions: bool,
    (width, height): (u32, u32),
    variants: Vec<(&'static str, AoParams)>,
) {
    let Some(mut renderer) = renderer() else { return };
    let scene = scene(kind);
    let camera = camera(&scene, width, height, projection);
    let (_, bounding_radius) = scene.bounding_sphere().unwrap();
    let traced = ssrao_trace::render_gbuffer(&scene, &camera);
    for (name, params) in variants {
        let options = RenderOptions {
            params,
            blur: BlurParams {
                radius: 0,
                ..BlurParams::default()
            },
            stored_positions,
            ..RenderOptions::default()
        };
        renderer
            .render(FrameSource::GBuffer(&traced), &camera, bounding_radius, &options)
            .expect("GPU frame");
        let frame = renderer.read_frame().expect("readback");
        // The CPU kernel on exactly what the GPU saw (half-float normals included).
        let mut seen = frame.gbuffer.clone();
        if !stored_positions {
            seen = seen.without_positions();
        }
        let cpu = compute_ao(&seen, &camera, bounding_radius, &params).unwrap();
        let (fraction, worst) = agreement(&cpu, &frame.ao_raw, &seen, TOLERANCE);
        let mean = cpu.data.iter().sum::<f32>() / cpu.data.len() as f32;
        eprintln!(
            "{kind} / {name}: {:.4}% within 2/255, worst {worst:.5}, mean AO {mean:.3}",
            fraction * 100.0
        );
        assert!(
            fraction >= REQUIRED,
            "{kind} / {name} / {projection:?} / stored {stored_positions}: only {:.3}% of pixels \
                within 2/255 (worst {worst})",
            fraction * 100.0
        );
    }
}

#[test]
fn ao_parity_on_a_mesh() {
    check_ao_parity("mesh", perspective(), true);
}

#[test]
fn ao_parity_on_a_molecule() {
    check_ao_parity("molecule", perspective(), true);
}

#[test]
fn ao_parity_on_a_volume() {
    check_ao_parity("volume", perspective(), true);
}

/// Thin structures, where the visibility bitmask's runs break and start most often.
#[test]
fn ao_parity_on_thin_structures() {
    check_ao_parity("ball-and-stick", perspective(), true);
    check_ao_parity("fence", perspective(), true);
}

#[test]
fn ao_parity_orthographic_and_depth_only() {
    check_ao_parity("room", Projection::Orthographic { half_height: 1.0 }, false);
    check_ao_parity("default", perspective(), false);
}

/// Half resolution on frames of odd sides, which the reduced frame overhangs by half a pixel.
#[test]
fn half_resolution_parity_at_odd_sizes() {
    let half = |params: AoParams| AoParams {
        resolution: Resolution::Half,
        ..params
    };
    let variants = vec![
        ("default, half resolution", half(Preset::Default.params())),
        ("horizon, half resolution", half(Preset::Horizon.params())),
    ];
    check_ao_parity_at("mesh", perspective(), true, (75, 53), variants.clone());
    check_ao_parity_at(
        "room",
        Projection::Orthographic { half_height: 1.0 },
        false,
        (61, 47),
        variants,
    );
}

#[test]
fn blur_and_composite_parity() {
    let Some(mut renderer) = renderer() else { return };
    let scene = scene("default");
    let camera = camera(&scene, 96, 72, perspective());
    let (_, bounding_radius) = scene.bounding_sphere().unwrap();
    let traced = ssrao_trace::render_gbuffer(&scene, &camera);
    // Outlines 1 and 3 pixels wide, the jump (a tenth of the scene's diameter) such that the
    // default scene's steps draw lines of every weight, and not everywhere.
    let thin = Outline {
        depth_jump: 0.2 * bounding_radius,
        ..Outline::default_for(camera.height, bounding_radius)
    };
    let wide = Outline { width_px: 3, ..thin };
    for (shading, outline) in [
        (ShadingMode::AoOnly, Outline::NONE),
        (ShadingMode::Flat, Outline::NONE),
        (ShadingMode::Lambert, Outline::NONE),
        (ShadingMode::SphericalHarmonics(&PROBES[2]), Outline::NONE),
        (ShadingMode::AoOnly, thin),
        (ShadingMode::Lambert, wide),
    ] {
        let options = RenderOptions {
            params: Preset::Seed.params(),
            blur: BlurParams::default(),
            shading,
            background: [0.2, 0.3, 0.4],
            outline,
            ..RenderOptions::default()
        };
        renderer
            .render(FrameSource::GBuffer(&traced), &camera, bounding_radius, &options)
            .unwrap();
        let frame = renderer.read_frame().unwrap();
        // Each stage's CPU twin on the GPU's input to that stage.
        let blurred = blur_ao(&frame.ao_raw, &frame.gbuffer, &options.blur);
        let (fraction, worst) = agreement(&blurred, &frame.ao, &frame.gbuffer, 1e-4);
        assert!(fraction >= 0.999, "blur: {fraction} within 1e-4 (worst {worst})");
        let colors = composite(
            &frame.gbuffer,
            &frame.ao,
            &camera,
            shading,
            options.background,
            &outline,
        );
        let worst = colors
            .iter()
            .zip(&frame.color)
            .flat_map(|(c, g)| (0..3).map(move |k| (c[k] - g[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(
            worst < 1e-4,
            "composite {shading} {outline:?}: worst channel difference {worst}"
        );
        if outline.is_on() {
            // The lines are there, and not everywhere: the outlined composite is darker than the
            // plain one on a share of the covered pixels.
            let plain = composite(
                &frame.gbuffer,
                &frame.ao,
                &camera,
                shading,
                options.background,
                &Outline::NONE,
            );
            let drawn = (0..plain.len())
                .filter(|&i| frame.gbuffer.is_covered(i) && colors[i][1] < plain[i][1] - 0.05)
                .count();
            let share = drawn as f64 / frame.gbuffer.covered_count() as f64;
            assert!(
                (0.01..0.8).contains(&share),
                "{outline:?}: lines on {share} of the covered pixels"
            );
        }
    }
}
