//! Shared helpers of the GPU tests.
#![allow(dead_code)]

use ssrao_core::{AoImage, Camera, GBuffer, Projection};
use ssrao_scene::load::{load, LoadOptions};
use ssrao_scene::Scene;
use ssrao_wgpu::{GpuContext, Renderer};
use std::path::PathBuf;

/// The renderer on the first adapter. Without one the test is skipped locally, but fails under
/// CI=true: CI installs the software Vulkan driver, so a missing adapter there is a broken setup.
pub fn renderer() -> Option<Renderer> {
    match GpuContext::new() {
        Ok(ctx) => Some(Renderer::new(ctx)),
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("CI=true but no GPU adapter: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// A file of the repository, by its path from the root.
pub fn repo_file(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(relative)
}

/// Scenes of each geometry kind, from files committed in the repository.
pub fn scene(kind: &str) -> Scene {
    let options = LoadOptions::default();
    match kind {
        "mesh" => {
            let mut scene =
                load(&repo_file("tests/data/meshes/teddyBear/teddyBear.obj"), &options).expect("teddy bear loads");
            scene.add_ground(1.5, [0.8, 0.8, 0.8]);
            scene
        }
        // The teddy bear with a colour per vertex from its position (red to the right, green up,
        // blue to the front): albedo interpolated across every triangle on both paths.
        "colored-mesh" => {
            let mut scene = scene("mesh");
            let (centre, radius) = scene.bounding_sphere().unwrap();
            for mesh in &mut scene.meshes {
                mesh.colors = mesh
                    .positions
                    .iter()
                    .map(|p| {
                        (((*p - centre) / radius) * 0.5 + 0.5)
                            .clamp(glam::Vec3::ZERO, glam::Vec3::ONE)
                            .to_array()
                    })
                    .collect();
            }
            scene
        }
        // The teddy bear as a file exported inside out holds it: every triangle wound the other
        // way, every normal negated. Both G-buffers must show it as the bear.
        "inside-out-mesh" => {
            let mut scene = scene("mesh");
            for mesh in &mut scene.meshes {
                for triangle in &mut mesh.triangles {
                    triangle.swap(1, 2);
                }
                for normal in &mut mesh.normals {
                    *normal = -*normal;
                }
            }
            scene
        }
        // A sphere's distance field in a box that ends 0.525 past its centre along x: a volume cut
        // open, seen from the side of the cut, whose face both G-buffers show with its normal.
        "cut-volume" => {
            let (n, cut, spacing) = (41usize, 28usize, 0.075f32);
            let center = glam::Vec3::splat((n - 1) as f32 * spacing * 0.5);
            let mut data = Vec::with_capacity(cut * n * n);
            for k in 0..n {
                for j in 0..n {
                    for i in 0..cut {
                        data.push(1.0 - (glam::Vec3::new(i as f32, j as f32, k as f32) * spacing).distance(center));
                    }
                }
            }
            let mut scene = Scene::new("cut volume");
            scene.view = ssrao_scene::ViewHint::Framing {
                direction: glam::Vec3::new(1.0, 0.3, 0.4).normalize(),
                up: glam::Vec3::Y,
            };
            scene.volumes.push(ssrao_scene::Volume {
                dims: [cut, n, n],
                spacing: glam::Vec3::splat(spacing),
                origin: glam::Vec3::ZERO,
                data,
                iso: 0.0,
                color: [1.0; 3],
            });
            scene
        }
        // Cut-out cards (leaves, grilles) over a ground: five quads at different depths and
        // angles, their texture repeating 3 x 2 times, cut by a mask of round holes and a notch
        // (so a flipped or shifted texel would show), seen through to the cards behind.
        "masked-cards" => {
            let mask = ssrao_scene::AlphaMask::from_alpha(200, 100, 0.5, |x, y| {
                let (cx, cy) = ((x % 50) as f32 - 25.0, (y % 50) as f32 - 25.0);
                let hole = cx * cx + cy * cy < 16.0 * 16.0;
                let notch = x < 30 && y < 12;
                if hole || notch {
                    0.2
                } else {
                    0.9
                }
            })
            .map(std::sync::Arc::new)
            .expect("the mask has holes");
            // And a colour texture: smooth gradients with a sharp stripe, sampled bilinearly.
            let size = 64u32;
            let texture = std::sync::Arc::new(ssrao_scene::ColorTexture {
                size,
                texels: (0..size * size)
                    .map(|k| {
                        let (x, y) = (k % size, k / size);
                        let stripe = if (20..24).contains(&x) { 255 } else { 0 };
                        [(x * 4) as u8, (y * 4) as u8, stripe, 255]
                    })
                    .collect(),
            });
            let mut scene = Scene::new("masked cards");
            for k in 0..5 {
                let (z, turn) = (k as f32 * -0.6, k as f32 * 0.35 - 0.7);
                let (sin, cos) = turn.sin_cos();
                let corner = |u: f32, v: f32| {
                    glam::Vec3::new(
                        k as f32 * 0.3 - 0.6 + (u - 0.5) * 1.6 * cos,
                        v * 1.2,
                        z + (u - 0.5) * 1.6 * sin,
                    )
                };
                scene.meshes.push(ssrao_scene::Mesh {
                    positions: vec![corner(0.0, 0.0), corner(1.0, 0.0), corner(1.0, 1.0), corner(0.0, 1.0)],
                    normals: vec![glam::Vec3::new(-sin, 0.0, cos); 4],
                    triangles: vec![[0, 1, 2], [0, 2, 3]],
                    color: [0.3, 0.7, 0.3],
                    colors: Vec::new(),
                    uvs: [(0.0, 2.0), (3.0, 2.0), (3.0, 0.0), (0.0, 0.0)]
                        .map(|(u, v)| glam::Vec2::new(u, v))
                        .to_vec(),
                    mask: Some(mask.clone()),
                    texture: Some(texture.clone()),
                });
            }
            scene.add_ground(1.5, [0.8, 0.8, 0.8]);
            scene.view = ssrao_scene::ViewHint::LookAt {
                eye: glam::Vec3::new(0.4, 1.3, 1.9),
                target: glam::Vec3::new(0.0, 0.5, -1.2),
                up: glam::Vec3::Y,
            };
            scene
        }
        // The skull with its values times 1e25 (a unit whose squared gradient overflows f32):
        // both G-buffers must show the skull's normals.
        "bright-volume" => {
            let mut scene = scene("volume");
            for volume in &mut scene.volumes {
                volume.data.iter_mut().for_each(|v| *v *= 1e25);
                volume.iso *= 1e25;
            }
            scene
        }
        "molecule" => load(&repo_file("tests/data/molecules/1ejg_crambin.pdb"), &options).expect("crambin loads"),
        "ball-and-stick" => {
            let mut options = LoadOptions::default();
            options.molecule.style = ssrao_scene::load::MoleculeStyle::BallAndStick;
            load(&repo_file("tests/data/molecules/1ejg_crambin.pdb"), &options).expect("crambin loads")
        }
        "fence" => load(&repo_file("tests/data/meshes/fence/fence.obj"), &options).expect("fence loads"),
        "volume" => load(&repo_file("tests/data/volumes/skull_2.9.inr.gz"), &options).expect("skull loads"),
        builtin => ssrao_scene::builtin::builtin(builtin).expect("a built-in scene"),
    }
}

/// The scene's default camera at `width` x `height`.
pub fn camera(scene: &Scene, width: u32, height: u32, projection: Projection) -> Camera {
    scene
        .default_camera(projection, width, height)
        .expect("scene is not empty")
}

/// The default 45-degree perspective.
pub fn perspective() -> Projection {
    Projection::Perspective { fov_y_deg: 45.0 }
}

/// Fraction of covered pixels where the two AO images differ by at most `tolerance`, and the
/// largest difference.
pub fn agreement(a: &AoImage, b: &AoImage, gbuffer: &GBuffer, tolerance: f32) -> (f64, f32) {
    let mut covered = 0usize;
    let mut within = 0usize;
    let mut worst = 0.0f32;
    for i in 0..gbuffer.len() {
        if !gbuffer.is_covered(i) {
            continue;
        }
        covered += 1;
        let d = (a.data[i] - b.data[i]).abs();
        worst = worst.max(d);
        if d <= tolerance {
            within += 1;
        }
    }
    assert!(covered > 0, "nothing covered");
    (within as f64 / covered as f64, worst)
}
