//! Invariants of the AO kernel on ray-cast built-in scenes.

use glam::Vec3;
use ssrao_core::kernel::{compute_ao_with_simd, SimdLevel};
use ssrao_core::*;
use ssrao_scene::builtin;
use ssrao_trace::render_gbuffer;

/// Asserts that every SIMD level this CPU has (the levels above it fall back to the widest it
/// has) gives the scalar path's image bit for bit, and its counters; returns the scalar image.
fn assert_every_level_matches_scalar(
    g: &GBuffer,
    camera: &Camera,
    radius: f32,
    params: &AoParams,
    context: &str,
) -> AoImage {
    let (scalar, scalar_stats) = ssrao_core::kernel::compute_ao_scalar(g, camera, radius, params).unwrap();
    for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
        let (fast, fast_stats) = compute_ao_with_simd(g, camera, radius, params, level).unwrap();
        assert_eq!(fast_stats, scalar_stats, "{context} {level:?}: {params:?}");
        let pairs = || fast.data.iter().zip(&scalar.data);
        if let Some(i) = pairs().position(|(a, b)| a.to_bits() != b.to_bits()) {
            let differing = pairs().filter(|(a, b)| a.to_bits() != b.to_bits()).count();
            panic!(
                "{context} {level:?}: pixel {i} {} vs {} ({differing} pixels differ) for {params:?}",
                fast.data[i], scalar.data[i]
            );
        }
    }
    scalar
}

fn framed(scene: &ssrao_scene::Scene, width: u32, height: u32) -> Camera {
    scene
        .default_camera(Projection::Perspective { fov_y_deg: 45.0 }, width, height)
        .unwrap()
}

fn variants() -> Vec<AoParams> {
    let mut out: Vec<AoParams> = Preset::ALL.iter().map(|p| p.params()).collect();
    // Variants of the note's estimator (the presets cover the horizon integral too).
    let base = Preset::Seed.params();
    out.push(AoParams {
        normalization: Normalization::Steps,
        occlusion_factor: 4.0,
        ..base
    });
    out.push(AoParams {
        term: OcclusionTerm::OccluderNormal,
        mapping: OutputMapping::Linear,
        occlusion_factor: 3.0,
        ..base
    });
    out.push(AoParams {
        space: ComputeSpace::Screen,
        normals: NormalSource::Depth,
        step_growth: 0.05,
        ..base
    });
    out.push(AoParams {
        radius: RadiusMode::ViewFraction(0.1),
        min_cos_angle: -0.5,
        occlusion_factor: 10.0,
        ..base
    });
    out
}

#[test]
fn values_stay_in_unit_range_and_background_is_open() {
    for name in builtin::NAMES {
        let scene = builtin::builtin(name).unwrap();
        let camera = framed(&scene, 96, 64);
        let gb = render_gbuffer(&scene, &camera);
        assert!(gb.covered_count() > 500, "{name}: scene not in view");
        let radius = scene.bounding_sphere().unwrap().1;
        let mut darkest = 1.0f32;
        for params in variants() {
            let ao = compute_ao(&gb, &camera, radius, &params).unwrap();
            for (i, &v) in ao.data.iter().enumerate() {
                assert!((0.0..=1.0).contains(&v), "{name}: pixel {i} = {v} for {params:?}");
                if !gb.is_covered(i) {
                    assert_eq!(v, 1.0);
                }
                darkest = darkest.min(v);
            }
            let blurred = blur_ao(&ao, &gb, &BlurParams::default());
            assert!(blurred.data.iter().all(|v| (0.0..=1.0).contains(v)));
        }
        assert!(darkest < 0.9, "{name}: no occlusion found at all (darkest {darkest})");
    }
}

#[test]
fn mirror_symmetric_scene_gives_mirror_symmetric_ao() {
    // The default scene is symmetric under x -> -x; the camera sits on that plane.
    let scene = builtin::default_scene();
    let camera = Camera {
        eye: Vec3::new(0.0, 0.4, 9.0),
        target: Vec3::new(0.0, 1.3, 0.0),
        up: Vec3::Y,
        projection: Projection::Perspective { fov_y_deg: 45.0 },
        near: 0.1,
        far: 50.0,
        width: 80,
        height: 60,
    };
    let gb = render_gbuffer(&scene, &camera);
    for (layout, estimator) in [
        (DirectionLayout::Even, Estimator::Seed),
        (DirectionLayout::SquarePerimeter, Estimator::Seed),
        (DirectionLayout::Even, Estimator::HorizonIntegral),
        (DirectionLayout::Even, Estimator::VisibilityBitmask),
    ] {
        for directions in [4, 8, 16] {
            let params = AoParams {
                estimator,
                layout,
                directions,
                rotate_per_pixel: false,
                occlusion_factor: 3.0,
                ..Preset::Seed.params()
            };
            let ao = compute_ao(&gb, &camera, 5.0, &params).unwrap();
            let mut occluded = 0;
            for y in 0..camera.height {
                for x in 0..camera.width {
                    let a = ao.get(x, y);
                    let b = ao.get(camera.width - 1 - x, y);
                    assert!(
                        (a - b).abs() < 1e-5,
                        "{layout:?}/{directions}: ({x},{y}) {a} vs mirror {b}"
                    );
                    occluded += (a < 0.95) as u32;
                }
            }
            assert!(
                occluded > 50,
                "the symmetric image must contain occlusion to be a real test"
            );
        }
    }
}

#[test]
fn stored_and_reconstructed_positions_give_the_same_ao() {
    for name in builtin::NAMES {
        let scene = builtin::builtin(name).unwrap();
        for ortho in [false, true] {
            let mut camera = framed(&scene, 96, 64);
            if ortho {
                camera.projection = Projection::Orthographic {
                    half_height: scene.bounding_sphere().unwrap().1,
                };
                camera.near = 0.01;
                camera.far = 1000.0;
            }
            let gb = render_gbuffer(&scene, &camera);
            let depth_only = gb.clone().without_positions();
            let radius = scene.bounding_sphere().unwrap().1;
            for params in variants() {
                let a = compute_ao(&gb, &camera, radius, &params).unwrap();
                let b = compute_ao(&depth_only, &camera, radius, &params).unwrap();
                let worst = a
                    .data
                    .iter()
                    .zip(&b.data)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f32::max);
                assert!(
                    worst <= 1e-4,
                    "{name} ortho={ortho}: max |stored - reconstructed| = {worst} for {params:?}"
                );
            }
        }
    }
}

#[test]
fn author_preset_uses_8hw_minus_2_rays_and_unit_steps() {
    let p = Preset::Author.params();
    assert_eq!(directions::direction_sets(&p)[0].len(), 6);
    let mut taps = Vec::new();
    tap_distances(&p, 32.0, &mut taps);
    assert_eq!(taps, (1..=32).map(|t| t as f32).collect::<Vec<_>>());
    // Growing steps reach the radius in fewer taps, and never beyond it.
    let grow = AoParams { step_growth: 0.05, ..p };
    tap_distances(&grow, 32.0, &mut taps);
    assert!(taps.len() < 32 && *taps.last().unwrap() <= 32.0);
    assert!(taps.windows(3).all(|w| w[2] - w[1] > w[1] - w[0]));
}

#[test]
fn step_offsets_stratify_each_step_around_its_end() {
    let growing = AoParams {
        step_growth: 0.02,
        ..Preset::Seed.params()
    };
    for params in [Preset::Default.params(), growing] {
        let mut ends = Vec::new();
        tap_distances(&params, 32.0, &mut ends);
        let mut unmoved = Vec::new();
        tap_distances_jittered(&params, 32.0, 0.0, &mut unmoved);
        assert_eq!(unmoved, ends, "no offset leaves the distances as they are");
        let sets = directions::direction_sets(&params).len();
        assert_eq!(sets, directions::ROTATION_COUNT);
        let mut mean = vec![0f64; ends.len()];
        let mut firsts = Vec::new();
        for set in 0..sets {
            let mut moved = Vec::new();
            tap_distances_jittered(&params, 32.0, directions::step_jitter(sets, set), &mut moved);
            assert_eq!(moved.len(), ends.len());
            for (j, (&t, &end)) in moved.iter().zip(&ends).enumerate() {
                let step = end - if j == 0 { 0.0 } else { ends[j - 1] };
                assert!((t - end).abs() < 0.5 * step, "set {set}, sample {j}: {t} for {end}");
                mean[j] += t as f64 / sets as f64;
            }
            firsts.push(moved[0]);
        }
        // Sixteen different distances per step, centred on its end.
        firsts.sort_by(f32::total_cmp);
        assert!(firsts.windows(2).all(|w| w[1] > w[0]), "{firsts:?}");
        for (j, (&m, &end)) in mean.iter().zip(&ends).enumerate() {
            assert!(
                (m - end as f64).abs() < 1e-5 * end as f64,
                "sample {j}: mean {m} for {end}"
            );
        }
    }
    // The author's layout (one direction set) samples the same distances at every pixel.
    assert_eq!(directions::step_jitter(1, 0), 0.0);
}

#[test]
fn simd_and_scalar_paths_agree_bit_for_bit() {
    for name in builtin::NAMES {
        let scene = builtin::builtin(name).unwrap();
        let camera = framed(&scene, 120, 80);
        let gb = render_gbuffer(&scene, &camera);
        let radius = scene.bounding_sphere().unwrap().1;
        let mut params_list = variants();
        params_list.push(AoParams {
            directions: 13,
            ..Preset::Seed.params()
        });
        params_list.push(AoParams {
            layout: DirectionLayout::SquarePerimeter,
            directions: 24,
            ..Preset::Seed.params()
        });
        // Fixed steps (tables of different lengths side by side), 4 and 12 directions (padded
        // lanes, two pieces per pixel), Eq. 2's normalisation.
        params_list.push(AoParams {
            step_px: 1.5,
            steps: 12,
            directions: 4,
            ..Preset::Seed.params()
        });
        params_list.push(AoParams {
            directions: 12,
            normalization: Normalization::Steps,
            ..Preset::Seed.params()
        });
        // The bitmask's lane path: padded lanes (12 directions), another occluder depth, growing
        // steps, and a radius that leaves most pixels near an edge (bounded marches).
        params_list.push(AoParams {
            directions: 12,
            depth_ratio: 0.7,
            ..Preset::Default.params()
        });
        params_list.push(AoParams {
            step_growth: 0.05,
            radius: RadiusMode::ViewFraction(0.3),
            max_radius_px: 200.0,
            ..Preset::Default.params()
        });
        // The horizon integral without the thickness assumption, and with 12 directions.
        params_list.push(AoParams {
            thickness: 0.0,
            ..Preset::Horizon.params()
        });
        params_list.push(AoParams {
            directions: 12,
            thickness: 3.0,
            ..Preset::Horizon.params()
        });
        for params in params_list {
            for g in [gb.clone(), gb.clone().without_positions()] {
                assert_every_level_matches_scalar(&g, &camera, radius, &params, name);
            }
        }
    }
}

#[test]
fn reused_image_and_cached_tables_give_fresh_results() {
    // One image reused across sizes and parameter sets (tables are cached per parameters and
    // width): each frame must equal a fresh computation.
    let scene = builtin::default_scene();
    let radius = scene.bounding_sphere().unwrap().1;
    let mut image = AoImage::filled(3, 3, 0.0);
    for (width, height, preset) in [
        (96, 64, Preset::Seed),
        (64, 48, Preset::Default),
        (96, 64, Preset::Seed),
        (80, 60, Preset::Fast),
    ] {
        let camera = framed(&scene, width, height);
        let gb = render_gbuffer(&scene, &camera);
        let params = preset.params();
        let stats = compute_ao_into(&gb, &camera, radius, &params, &mut image).unwrap();
        let (fresh, fresh_stats) = ssrao_core::kernel::compute_ao_scalar(&gb, &camera, radius, &params).unwrap();
        assert_eq!(stats, fresh_stats);
        assert_eq!(image, fresh, "{width}x{height} {preset:?}");
    }
}

#[test]
fn guard_band_adds_the_occluders_outside_the_frame() {
    // The room's default view has the ceiling crease just above the frame.
    let scene = builtin::room();
    let radius = scene.bounding_sphere().unwrap().1;
    let (width, height, margin) = (160, 100, 24);
    let camera = framed(&scene, width, height);
    let guarded = camera.with_guard_band(margin);
    for radius_mode in [RadiusMode::ObjectFraction(0.1), RadiusMode::ViewFraction(0.03)] {
        let params = AoParams {
            radius: radius_mode,
            ..Preset::Default.params()
        };
        check_guard_band(&scene, &camera, &guarded, radius, margin, &params);
    }
}

fn check_guard_band(
    scene: &ssrao_scene::Scene,
    camera: &Camera,
    guarded: &Camera,
    radius: f32,
    margin: u32,
    params: &AoParams,
) {
    let (width, height) = (camera.width, camera.height);
    let plain = compute_ao(&render_gbuffer(scene, camera), camera, radius, params).unwrap();
    let cropped = compute_ao(
        &render_gbuffer(scene, guarded),
        guarded,
        radius,
        &params.for_guard_band(camera, guarded),
    )
    .unwrap()
    .crop(margin, margin, width, height);
    assert_eq!((cropped.width, cropped.height), (width, height));
    // Pixels farther from the edges than the pixel-radius clamp take every sample inside the
    // frame either way: the same values. The others gain the occluders outside.
    let reach = params.max_radius_px.ceil() as u32 + 1;
    let (mut interior_worst, mut edge_plain, mut edge_guarded) = (0.0f32, 0.0f32, 0.0f32);
    for y in 0..height {
        for x in 0..width {
            let (a, b) = (plain.get(x, y), cropped.get(x, y));
            if x >= reach && y >= reach && x + reach < width && y + reach < height {
                interior_worst = interior_worst.max((a - b).abs());
            } else {
                edge_plain += a;
                edge_guarded += b;
            }
        }
    }
    assert!(
        interior_worst < 1e-3,
        "{:?}: interior differs by {interior_worst}",
        params.radius
    );
    assert!(
        edge_guarded < edge_plain - 20.0,
        "{:?}: edges: {edge_plain} without the guard band, {edge_guarded} with it",
        params.radius
    );
}

#[test]
fn simd_and_scalar_horizon_integrals_agree_bit_for_bit_in_orthographic_views() {
    for name in builtin::NAMES {
        let scene = builtin::builtin(name).unwrap();
        let camera = scene
            .default_camera(Projection::Orthographic { half_height: 1.0 }, 120, 80)
            .unwrap();
        let radius = scene.bounding_sphere().unwrap().1;
        let g = render_gbuffer(&scene, &camera);
        for params in [
            Preset::Horizon.params(),
            Preset::Default.params(),
            Preset::High.params(),
        ] {
            assert_every_level_matches_scalar(&g, &camera, radius, &params, name);
        }
    }
}

#[test]
fn row_vectorised_paths_agree_bit_for_bit_on_odd_sizes_and_both_projections() {
    // The row paths take 16 pixels four columns apart (with AVX-512 or AVX2): widths that are
    // not a multiple of 4 (padding in the split layout) or of 64 (partial groups), groups that
    // split by radius slot (the room's depth range), orthographic keys and depths, one direction
    // set (no rotation), Eq. 2's normalisation, 16 directions (the most they take), each radius
    // mode (the row radii), and Eq. 3's test with and without its quick form must all give the
    // scalar path's bits. The horizon integral's and the bitmask's row paths also run on reconstructed
    // positions, with and without the thickness assumption (a depth ratio for the bitmask), and
    // with normals from depth.
    let base = Preset::Seed.params();
    let horizon = Preset::Horizon.params();
    let bitmask = Preset::Default.params();
    let params_list = [
        base,
        AoParams {
            rotate_per_pixel: false,
            ..base
        },
        AoParams {
            normalization: Normalization::Steps,
            directions: 16,
            ..base
        },
        AoParams {
            radius: RadiusMode::World(0.6),
            max_radius_px: 12.0,
            ..base
        },
        // The view-size radius, and Eq. 3's test without its quick form (a negative cosine) and
        // at zero.
        AoParams {
            radius: RadiusMode::ViewFraction(0.04),
            min_cos_angle: -0.3,
            ..base
        },
        AoParams {
            min_cos_angle: 0.0,
            ..base
        },
        horizon,
        AoParams {
            thickness: 0.0,
            rotate_per_pixel: false,
            ..horizon
        },
        AoParams {
            directions: 16,
            steps: 24,
            normals: NormalSource::Depth,
            ..horizon
        },
        AoParams {
            radius: RadiusMode::World(0.6),
            max_radius_px: 12.0,
            thickness: 2.0,
            ..horizon
        },
        bitmask,
        AoParams {
            rotate_per_pixel: false,
            depth_ratio: 1.0,
            ..bitmask
        },
        AoParams {
            directions: 16,
            steps: 24,
            normals: NormalSource::Depth,
            ..bitmask
        },
        AoParams {
            radius: RadiusMode::World(0.6),
            max_radius_px: 12.0,
            step_growth: 0.05,
            ..bitmask
        },
        AoParams {
            radius: RadiusMode::ViewFraction(0.04),
            ..bitmask
        },
        // More samples than the lane march holds: those groups go pixel by pixel.
        AoParams { steps: 80, ..bitmask },
    ];
    for name in ["room", "default", "lattice"] {
        let scene = builtin::builtin(name).unwrap();
        let radius = scene.bounding_sphere().unwrap().1;
        for (width, height) in [(203, 117), (130, 61)] {
            for projection in [
                Projection::Perspective { fov_y_deg: 50.0 },
                Projection::Orthographic { half_height: 1.5 },
            ] {
                let camera = scene.default_camera(projection, width, height).unwrap();
                let stored = render_gbuffer(&scene, &camera);
                for params in &params_list {
                    let reconstructed = stored.clone().without_positions();
                    let gbuffers = match params.estimator {
                        Estimator::HorizonIntegral | Estimator::VisibilityBitmask => vec![&stored, &reconstructed],
                        Estimator::Seed => vec![&stored],
                    };
                    for g in gbuffers {
                        // Every row path also runs with AVX2 (two halves of 8 lanes).
                        let context = format!("{name} {width}x{height} {projection:?} stored {}", g.position.is_some());
                        assert_every_level_matches_scalar(g, &camera, radius, params, &context);
                    }
                }
            }
        }
    }
}

#[test]
fn a_step_longer_than_the_radius_samples_nothing_on_every_path() {
    // No sample fits: every ray is empty, every pixel open. The SIMD paths march one padding
    // sample per ray (their tables once held none, and the row paths read past them).
    let scene = builtin::builtin("room").unwrap();
    let radius = scene.bounding_sphere().unwrap().1;
    let camera = framed(&scene, 96, 64);
    let stored = render_gbuffer(&scene, &camera);
    for preset in [Preset::Seed, Preset::Horizon, Preset::Default, Preset::Fast] {
        let params = AoParams {
            step_px: 1e6,
            ..preset.params()
        };
        for g in [stored.clone(), stored.clone().without_positions()] {
            let context = format!("{preset:?} stored {}", g.position.is_some());
            let scalar = assert_every_level_matches_scalar(&g, &camera, radius, &params, &context);
            assert!(scalar.data.iter().all(|&v| v == 1.0), "{context}");
        }
    }
}

#[test]
fn tiny_and_thin_frames_agree_bit_for_bit_on_every_path() {
    // Frames narrower than a group, one or two pixels tall or wide: the split layout is mostly
    // padding and every group is bounded, so every load must stay inside the layout and every ray
    // end at the image's edge as the scalar path ends it.
    let scene = builtin::builtin("room").unwrap();
    let radius = scene.bounding_sphere().unwrap().1;
    for (width, height) in [(1, 1), (2, 1), (1, 5), (3, 2), (5, 3), (17, 2), (2, 33), (70, 1)] {
        let camera = framed(&scene, width, height);
        let stored = render_gbuffer(&scene, &camera);
        for preset in [Preset::Seed, Preset::Horizon, Preset::Default, Preset::Fast] {
            let params = preset.params();
            for g in [stored.clone(), stored.clone().without_positions()] {
                let context = format!("{width}x{height} {preset:?} stored {}", g.position.is_some());
                let scalar = assert_every_level_matches_scalar(&g, &camera, radius, &params, &context);
                assert!(scalar.data.iter().all(|v| (0.0..=1.0).contains(v)), "{context}");
            }
        }
    }
}

/// The blur by its definition: every tap weighted by `blur_weight`, one pixel at a time.
fn blur_by_definition(image: &AoImage, gb: &GBuffer, params: &BlurParams) -> AoImage {
    let (w, h) = (image.width as i32, image.height as i32);
    let r = params.radius as i32;
    let mut current = image.clone();
    for horizontal in [true, false] {
        let mut next = current.clone();
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if !gb.is_covered(i) {
                    continue;
                }
                let (mut sum, mut weight) = (0.0f32, 0.0f32);
                for o in -r..=r {
                    let (qx, qy) = if horizontal { (x + o, y) } else { (x, y + o) };
                    if qx < 0 || qy < 0 || qx >= w || qy >= h {
                        continue;
                    }
                    let q = (qy * w + qx) as usize;
                    if gb.is_covered(q) {
                        let tap = ssrao_core::blur::blur_weight(
                            params,
                            o,
                            gb.depth[i],
                            gb.depth[q],
                            gb.normal[i].dot(gb.normal[q]),
                        );
                        sum += tap * current.data[q];
                        weight += tap;
                    }
                }
                if weight > 0.0 {
                    next.data[i] = sum / weight;
                }
            }
        }
        current = next;
    }
    current
}

#[test]
fn blur_matches_its_definition_on_real_scenes() {
    // The vectorised blur (tap by tap over whole rows, polynomial exp, powers by squaring) against
    // the weighted mean written out per pixel with the library's exp and powf.
    for name in ["room", "default", "lattice"] {
        let scene = builtin::builtin(name).unwrap();
        let camera = framed(&scene, 97, 61);
        let gb = render_gbuffer(&scene, &camera);
        let radius = scene.bounding_sphere().unwrap().1;
        let ao = compute_ao(&gb, &camera, radius, &Preset::Seed.params()).unwrap();
        for params in [
            BlurParams::for_estimator(Estimator::Seed),
            BlurParams::for_estimator(Estimator::HorizonIntegral),
            BlurParams {
                radius: 3,
                depth_sigma: 0.05,
                normal_power: 2.5,
            },
        ] {
            let fast = blur_ao(&ao, &gb, &params);
            let reference = blur_by_definition(&ao, &gb, &params);
            let worst = fast
                .data
                .iter()
                .zip(&reference.data)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-5, "{name} {params:?}: worst difference {worst}");
            // The blur must change something, or this test compares nothing.
            assert!(
                fast.data.iter().zip(&ao.data).any(|(a, b)| (a - b).abs() > 1e-3),
                "{name}"
            );
        }
    }
}

/// A frame four times taller than the clamp's reference height, box-filtered down, shows the AO
/// of the frame at the reference height (where the clamp binds in both), and with an absolute
/// clamp it does not: the reason [`AoParams::clamp_reference_height`] exists.
#[test]
fn taller_frames_scale_the_clamp_and_keep_the_look() {
    let scene = builtin::builtin("room").unwrap();
    let radius = scene.bounding_sphere().unwrap().1;
    let scaled = AoParams {
        max_radius_px: 4.0,
        clamp_reference_height: 48.0,
        radius: RadiusMode::ObjectFraction(0.3),
        ..Preset::Default.params()
    };
    let absolute = AoParams {
        clamp_reference_height: 0.0,
        ..scaled
    };
    let (width, height) = (72, 48);
    let coarse_camera = framed(&scene, width, height);
    let coarse_gb = render_gbuffer(&scene, &coarse_camera);
    let fine_camera = framed(&scene, width * 4, height * 4);
    let fine_gb = render_gbuffer(&scene, &fine_camera);
    let blur = BlurParams::for_estimator(scaled.estimator);
    let coarse = blur_ao(
        &compute_ao(&coarse_gb, &coarse_camera, radius, &scaled).unwrap(),
        &coarse_gb,
        &blur,
    );
    // Mean occlusion (1 - AO) of the coarse frame and of the fine one box-filtered down, over
    // the pixels covered in both.
    let occlusions = |params: &AoParams| {
        let fine = blur_ao(
            &compute_ao(&fine_gb, &fine_camera, radius, params).unwrap(),
            &fine_gb,
            &blur,
        );
        let (mut coarse_sum, mut fine_sum, mut count) = (0.0f64, 0.0f64, 0usize);
        for y in 0..height {
            for x in 0..width {
                let block: Vec<(u32, u32)> = (0..16).map(|k| (4 * x + k % 4, 4 * y + k / 4)).collect();
                if !coarse_gb.is_covered(coarse_gb.index(x, y))
                    || block.iter().any(|&(u, v)| !fine_gb.is_covered(fine_gb.index(u, v)))
                {
                    continue;
                }
                fine_sum += 1.0 - block.iter().map(|&(u, v)| fine.get(u, v) as f64).sum::<f64>() / 16.0;
                coarse_sum += 1.0 - coarse.get(x, y) as f64;
                count += 1;
            }
        }
        (coarse_sum / count as f64, fine_sum / count as f64, count)
    };
    // Measured: 0.032 coarse; fine 0.039 with the scaled clamp (finer geometry, a little more
    // contact occlusion), 0.007 with the absolute one (only a quarter of the radius is left).
    let (coarse_mean, fine_mean, count) = occlusions(&scaled);
    assert!(
        count > 3000 && coarse_mean > 0.02,
        "{count} pixels, mean occlusion {coarse_mean}"
    );
    let ratio = fine_mean / coarse_mean;
    assert!(
        (0.8..1.4).contains(&ratio),
        "scaled clamp: occlusion ratio fine / coarse {ratio}"
    );
    let (_, fine_mean, _) = occlusions(&absolute);
    let ratio = fine_mean / coarse_mean;
    assert!(ratio < 0.4, "absolute clamp: occlusion ratio fine / coarse {ratio}");
}
