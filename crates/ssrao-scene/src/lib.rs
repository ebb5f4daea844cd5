//! # ssrao-scene
//!
//! What ssrao renders: a [`Scene`] of analytic shapes (spheres, axis-aligned boxes) and triangle
//! meshes, with colours, a bounding sphere (the note's adaptive radius needs it) and a default
//! view. Built-in scenes live in [`builtin`].

pub mod builtin;
pub mod load;

pub use load::{load, LoadError, LoadOptions};

use glam::Vec3;
use ssrao_core::{Camera, Projection};

/// A sphere (atoms are spheres too).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Centre, world space.
    pub center: Vec3,
    /// Radius, world units.
    pub radius: f32,
    /// Linear RGB albedo.
    pub color: [f32; 3],
}

/// An axis-aligned box. With `inward` the box is seen from inside (a room): its faces' normals
/// point into the box and rays starting inside hit the far wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AaBox {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
    /// Linear RGB albedo.
    pub color: [f32; 3],
    /// Seen from inside.
    pub inward: bool,
}

/// An indexed triangle mesh with per-vertex normals.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions, world space.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals (same length as `positions`).
    pub normals: Vec<Vec3>,
    /// Triangles as vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// Linear RGB albedo of the whole mesh.
    pub color: [f32; 3],
}

/// Suggested camera for a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ViewHint {
    /// Frame the bounding sphere from this direction (target towards eye).
    Framing {
        /// Direction from the target towards the eye.
        direction: Vec3,
        /// Up vector.
        up: Vec3,
    },
    /// A fixed eye and target (e.g. inside a room).
    LookAt {
        /// Eye position.
        eye: Vec3,
        /// Point looked at.
        target: Vec3,
        /// Up vector.
        up: Vec3,
    },
}

/// Everything to render.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Name shown in logs.
    pub name: String,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// Boxes.
    pub boxes: Vec<AaBox>,
    /// Triangle meshes.
    pub meshes: Vec<Mesh>,
    /// Default view.
    pub view: ViewHint,
}

impl Scene {
    /// An empty scene with a default front view.
    pub fn new(name: impl Into<String>) -> Scene {
        Scene {
            name: name.into(),
            spheres: Vec::new(),
            boxes: Vec::new(),
            meshes: Vec::new(),
            view: ViewHint::Framing {
                direction: Vec3::Z,
                up: Vec3::Y,
            },
        }
    }

    /// Axis-aligned bounds of everything in the scene, or `None` when it is empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for s in &self.spheres {
            min = min.min(s.center - s.radius);
            max = max.max(s.center + s.radius);
        }
        for b in &self.boxes {
            min = min.min(b.min);
            max = max.max(b.max);
        }
        for m in &self.meshes {
            for &p in &m.positions {
                min = min.min(p);
                max = max.max(p);
            }
        }
        (min.x <= max.x).then_some((min, max))
    }

    /// Bounding sphere (centre, radius): centred on the bounds, radius to the farthest point of
    /// any primitive. `None` for an empty scene.
    pub fn bounding_sphere(&self) -> Option<(Vec3, f32)> {
        let (min, max) = self.bounds()?;
        let c = (min + max) * 0.5;
        let mut r: f32 = 0.0;
        for s in &self.spheres {
            r = r.max(c.distance(s.center) + s.radius);
        }
        for b in &self.boxes {
            for i in 0..8 {
                let corner = Vec3::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                );
                r = r.max(c.distance(corner));
            }
        }
        for m in &self.meshes {
            for &p in &m.positions {
                r = r.max(c.distance(p));
            }
        }
        Some((c, r.max(1e-6)))
    }

    /// The scene's own camera: its fixed look-at view, or a framing of the bounding sphere from
    /// its preferred direction. `None` for an empty scene.
    pub fn default_camera(&self, projection: Projection, width: u32, height: u32) -> Option<Camera> {
        let (center, radius) = self.bounding_sphere()?;
        Some(match self.view {
            ViewHint::Framing { direction, up } => {
                Camera::framing(center, radius, direction, up, projection, width, height)
            }
            ViewHint::LookAt { eye, target, up } => look_at(eye, target, up, center, radius, projection, width, height),
        })
    }

    /// Number of primitives, for logs.
    pub fn primitive_count(&self) -> usize {
        self.spheres.len() + self.boxes.len() + self.meshes.iter().map(|m| m.triangles.len()).sum::<usize>()
    }
}

/// A camera at `eye` looking at `target`, with clip planes and (orthographic) extent chosen from
/// the bounding sphere `(center, radius)` so the whole scene is inside the view volume.
#[allow(clippy::too_many_arguments)]
pub fn look_at(
    eye: Vec3,
    target: Vec3,
    up: Vec3,
    center: Vec3,
    radius: f32,
    projection: Projection,
    width: u32,
    height: u32,
) -> Camera {
    let distance = eye.distance(center);
    let aspect = width as f32 / height.max(1) as f32;
    let projection = match projection {
        Projection::Orthographic { .. } => Projection::Orthographic {
            half_height: radius * 1.05 / aspect.min(1.0),
        },
        p => p,
    };
    Camera {
        eye,
        target,
        up,
        projection,
        near: (distance - radius * 1.5).max(radius * 1e-3),
        far: distance + radius * 1.5,
        width,
        height,
    }
}
