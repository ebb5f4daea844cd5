//! Built-in scenes: they need no file and are made of analytic shapes.

use crate::{AaBox, Scene, Sphere, ViewHint};
use glam::Vec3;

/// Names of the built-in scenes, the first being the default.
pub const NAMES: [&str; 5] = ["default", "sphere-on-plane", "room", "slabs", "lattice"];

const GREY: [f32; 3] = [0.8, 0.8, 0.8];
const WARM: [f32; 3] = [0.85, 0.55, 0.35];
const BLUE: [f32; 3] = [0.35, 0.55, 0.85];
const GREEN: [f32; 3] = [0.45, 0.75, 0.45];

/// A built-in scene by name.
pub fn builtin(name: &str) -> Option<Scene> {
    match name {
        "default" => Some(default_scene()),
        "sphere-on-plane" => Some(sphere_on_plane()),
        "room" => Some(room()),
        "slabs" => Some(slabs(1.0)),
        "lattice" => Some(lattice(100)),
        _ => None,
    }
}

/// The author's default scene: four overlapping unit spheres at (-1,1,0), (0,1,1), (1,1,0),
/// (0,1,-1) and a thin 7 x 0.2 x 7 slab centred at (0,2.2,0), 0.1 above the spheres' tops. Seen
/// from slightly below the slab, so both the slab's underside and the spheres show contact shadows.
pub fn default_scene() -> Scene {
    let mut scene = Scene::new("default");
    for (c, color) in [
        (Vec3::new(-1.0, 1.0, 0.0), WARM),
        (Vec3::new(0.0, 1.0, 1.0), BLUE),
        (Vec3::new(1.0, 1.0, 0.0), GREEN),
        (Vec3::new(0.0, 1.0, -1.0), GREY),
    ] {
        scene.spheres.push(Sphere {
            center: c,
            radius: 1.0,
            color,
        });
    }
    scene.boxes.push(AaBox {
        min: Vec3::new(-3.5, 2.1, -3.5),
        max: Vec3::new(3.5, 2.3, 3.5),
        color: GREY,
        inward: false,
    });
    scene.view = ViewHint::Framing {
        direction: Vec3::new(0.5, -0.6, 1.0),
        up: Vec3::Y,
    };
    scene
}

/// A unit sphere resting on a square ground slab.
pub fn sphere_on_plane() -> Scene {
    let mut scene = Scene::new("sphere-on-plane");
    scene.spheres.push(Sphere {
        center: Vec3::new(0.0, 1.0, 0.0),
        radius: 1.0,
        color: WARM,
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(-4.0, -0.2, -4.0),
        max: Vec3::new(4.0, 0.0, 4.0),
        color: GREY,
        inward: false,
    });
    scene.view = ViewHint::Framing {
        direction: Vec3::new(0.3, 0.7, 1.0),
        up: Vec3::Y,
    };
    scene
}

/// A 6 x 3 x 6 box room seen from inside, with a crate in a corner, a sphere on the floor and a
/// cube floating above the floor: corners, creases, contact and a gap.
pub fn room() -> Scene {
    let mut scene = Scene::new("room");
    scene.boxes.push(AaBox {
        min: Vec3::new(-3.0, 0.0, -3.0),
        max: Vec3::new(3.0, 3.0, 3.0),
        color: GREY,
        inward: true,
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(1.8, 0.0, -3.0),
        max: Vec3::new(3.0, 1.2, -1.8),
        color: WARM,
        inward: false,
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(-0.5, 0.9, -1.0),
        max: Vec3::new(0.5, 1.9, 0.0),
        color: BLUE,
        inward: false,
    });
    scene.spheres.push(Sphere {
        center: Vec3::new(-1.6, 0.6, -1.6),
        radius: 0.6,
        color: GREEN,
    });
    scene.view = ViewHint::LookAt {
        eye: Vec3::new(-1.2, 2.0, 2.8),
        target: Vec3::new(0.6, 0.8, -2.0),
        up: Vec3::Y,
    };
    scene
}

/// Two parallel square slabs `gap` apart (the analytic case of two parallel planes), seen from
/// between them.
pub fn slabs(gap: f32) -> Scene {
    let mut scene = Scene::new("slabs");
    let half = 6.0;
    scene.boxes.push(AaBox {
        min: Vec3::new(-half, -0.1, -half),
        max: Vec3::new(half, 0.0, half),
        color: GREY,
        inward: false,
    });
    scene.boxes.push(AaBox {
        min: Vec3::new(-half, gap, -half),
        max: Vec3::new(half, gap + 0.1, half),
        color: BLUE,
        inward: false,
    });
    scene.view = ViewHint::LookAt {
        eye: Vec3::new(0.0, gap * 0.5, half * 0.9),
        target: Vec3::new(0.0, gap * 0.5, 0.0),
        up: Vec3::Y,
    };
    scene
}

/// A synthetic molecule of `n`^3 atoms (1 M for `lattice`): spheres of radius 0.6 on a cubic
/// lattice of spacing 1, so neighbours overlap like bonded atoms, each row slightly jittered
/// (deterministically) so the surface is not a perfect grid, coloured by octant. The scale test
/// of the impostor pipeline.
pub fn lattice(n: u32) -> Scene {
    let mut scene = Scene::new("lattice");
    let half = (n as f32 - 1.0) * 0.5;
    scene.spheres.reserve((n * n * n) as usize);
    for k in 0..n {
        for j in 0..n {
            // A fixed hash of the row: reproducible jitter without a random-number dependency.
            let hash = (j.wrapping_mul(73_856_093) ^ k.wrapping_mul(19_349_663)) % 1000;
            let shift = hash as f32 / 1000.0 * 0.3 - 0.15;
            for i in 0..n {
                let center = Vec3::new(i as f32 - half + shift, j as f32 - half, k as f32 - half);
                let color = match (center.x > 0.0, center.y > 0.0, center.z > 0.0) {
                    (true, true, _) => WARM,
                    (false, true, _) => BLUE,
                    (_, false, true) => GREEN,
                    _ => GREY,
                };
                scene.spheres.push(Sphere {
                    center,
                    radius: 0.6,
                    color,
                });
            }
        }
    }
    scene.molecule = Some(crate::MoleculeInfo {
        atoms: scene.spheres.len(),
        chains: 1,
    });
    scene.view = ViewHint::Framing {
        direction: Vec3::new(0.6, 0.5, 1.0),
        up: Vec3::Y,
    };
    scene
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_exists_and_has_a_bounding_sphere() {
        for name in NAMES {
            let scene = builtin(name).expect(name);
            let (_, r) = scene.bounding_sphere().unwrap();
            // The lattice is 100 atoms on a side: its half diagonal plus an atom radius.
            let expected = if name == "lattice" { 1.0..100.0 } else { 1.0..20.0 };
            assert!(expected.contains(&r), "{name}: {r}");
        }
        assert!(builtin("nope").is_none());
        let lattice = lattice(100);
        assert_eq!(lattice.spheres.len(), 1_000_000);
        let (_, r) = lattice.bounding_sphere().unwrap();
        assert!((r - (49.5f32 * 3f32.sqrt() + 0.75)).abs() < 1.0, "{r}");
    }

    #[test]
    fn ground_touches_the_lowest_point() {
        let mut scene = Scene::new("ball");
        scene.spheres.push(Sphere {
            center: Vec3::new(1.0, 2.0, 3.0),
            radius: 1.0,
            color: GREY,
        });
        scene.add_ground(1.5, GREY);
        let ground = scene.boxes[0];
        assert!((ground.max.y - 1.0).abs() < 1e-6 && ground.min.y < 1.0);
        assert!(ground.min.x < 0.0 && ground.max.x > 2.0);
        let mut z_up = Scene::new("z");
        z_up.spheres.push(Sphere {
            center: Vec3::ZERO,
            radius: 1.0,
            color: GREY,
        });
        z_up.view = ViewHint::Framing {
            direction: Vec3::Y,
            up: Vec3::Z,
        };
        z_up.add_ground(1.5, GREY);
        assert!((z_up.boxes[0].max.z + 1.0).abs() < 1e-6);
    }

    #[test]
    fn default_scene_matches_the_authors() {
        let s = default_scene();
        assert_eq!(s.spheres.len(), 4);
        let slab = s.boxes[0];
        assert!((slab.max - slab.min - Vec3::new(7.0, 0.2, 7.0)).length() < 1e-6);
        assert!(((slab.min + slab.max) * 0.5 - Vec3::new(0.0, 2.2, 0.0)).length() < 1e-6);
        let top = s.spheres.iter().map(|s| s.center.y + s.radius).fold(0.0, f32::max);
        assert!((slab.min.y - top - 0.1).abs() < 1e-6);
    }
}
