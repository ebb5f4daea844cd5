//! # ssrao-scene
//!
//! What ssrao renders: a [`Scene`] of analytic shapes (spheres, axis-aligned boxes) and triangle
//! meshes, with colours, a bounding sphere (the note's adaptive radius needs it) and a default
//! view. Built-in scenes live in [`builtin`]; [`load()`] reads every file format; [`buffers`] reads
//! the depth and normal images of other renderers.

pub mod buffers;
pub mod builtin;
pub mod load;
pub mod view;

pub use load::{load, load_bytes, LoadError, LoadOptions};
pub use view::{look_at, ViewRequest, MAX_CAMERA_DISTANCE};

use glam::{DVec3, Vec3};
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

/// A cylinder between two points (a bond of a ball-and-stick molecule); open at the ends, which
/// the atoms' spheres cover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// One end of the axis.
    pub a: Vec3,
    /// The other end.
    pub b: Vec3,
    /// Radius.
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

/// Where a cut-out surface is (foliage, chains, grilles drawn as textured quads: an OBJ
/// material's `map_d`, or its `map_Kd`'s alpha; a glTF material of `alphaMode` `MASK`): one
/// flag per texel, set where the texture's alpha reaches the material's cutoff, on a square of
/// [`AlphaMask::SIZE`] texels a side resampled from the texture (so the CPU ray caster and the
/// GPU rasteriser read the same texels). Row 0 is the image's top: `uv` in image coordinates (u
/// right, v down, repeating), as glTF has them; the OBJ loader flips its v.
#[derive(Clone, Debug, PartialEq)]
pub struct AlphaMask {
    /// Texels a side.
    pub size: u32,
    /// 1 where the surface is, 0 where it is cut away; row-major, `size * size`.
    pub texels: Vec<u8>,
}

impl AlphaMask {
    /// Texels a side of every mask: a 2048-texel leaf texture keeps stems a few texels wide, at
    /// 1 MB a mask.
    pub const SIZE: u32 = 1024;

    /// The mask of an image of `width` x `height` whose alpha at texel `(x, y)` (row 0 at the
    /// top) is `alpha(x, y)`, cut at `cutoff`: the nearest texel of the image per mask texel.
    /// `None` where every texel is kept (no mask needed).
    pub fn from_alpha(width: u32, height: u32, cutoff: f32, alpha: impl Fn(u32, u32) -> f32) -> Option<AlphaMask> {
        if width == 0 || height == 0 {
            return None;
        }
        let size = Self::SIZE;
        let pick = |i: u32, extent: u32| ((((i as u64) * 2 + 1) * extent as u64) / (2 * size as u64)) as u32;
        let texels: Vec<u8> = (0..size * size)
            .map(|k| u8::from(alpha(pick(k % size, width), pick(k / size, height)) >= cutoff))
            .collect();
        texels.contains(&0).then_some(AlphaMask { size, texels })
    }

    /// Whether the surface is there at `uv` (image coordinates, repeating). The GPU's mesh
    /// shader (`gbuffer_mesh.wgsl`) computes the texel the same way.
    #[inline]
    pub fn covers(&self, uv: glam::Vec2) -> bool {
        let size = self.size as f32;
        let texel = |t: f32| (((t - t.floor()) * size) as u32).min(self.size - 1);
        self.texels[(texel(uv.y) * self.size + texel(uv.x)) as usize] != 0
    }
}

/// A colour texture (an OBJ material's `map_Kd`, a glTF base colour texture), resampled at load
/// to a square of [`ColorTexture::SIZE`] texels a side so that every texture of a scene fits one
/// GPU texture array; sampled bilinearly in linear RGB, repeating, with `uv` in image
/// coordinates (row 0 at the top) as [`AlphaMask`] takes them.
#[derive(Clone, Debug, PartialEq)]
pub struct ColorTexture {
    /// Texels a side.
    pub size: u32,
    /// sRGB-encoded RGB (the fourth byte unused), row-major, `size * size`.
    pub texels: Vec<[u8; 4]>,
}

impl ColorTexture {
    /// Texels a side: 4 MB a texture on the GPU, detail enough for a figure of a scanned object.
    pub const SIZE: u32 = 1024;

    /// Linear RGB at `uv` (image coordinates, repeating): the four nearest texels decoded from
    /// sRGB, then weighted bilinearly. `gbuffer_mesh.wgsl` `texture_color` computes the same.
    pub fn sample(&self, uv: glam::Vec2) -> [f32; 3] {
        let size = self.size as f32;
        let axis = |t: f32| {
            let x = (t - t.floor()) * size - 0.5;
            let low = x.floor();
            let first = (low as i32).rem_euclid(self.size as i32) as u32;
            (first, (first + 1) % self.size, x - low)
        };
        let ((x0, x1, fx), (y0, y1, fy)) = (axis(uv.x), axis(uv.y));
        let texel = |x: u32, y: u32| {
            let [r, g, b, _] = self.texels[(y * self.size + x) as usize];
            glam::Vec3::new(srgb_byte(r), srgb_byte(g), srgb_byte(b))
        };
        let top = texel(x0, y0) * (1.0 - fx) + texel(x1, y0) * fx;
        let bottom = texel(x0, y1) * (1.0 - fx) + texel(x1, y1) * fx;
        (top * (1.0 - fy) + bottom * fy).to_array()
    }
}

/// An sRGB byte in linear RGB.
fn srgb_byte(value: u8) -> f32 {
    static TABLE: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|i| ssrao_core::shading::srgb_to_linear(i as f32 / 255.0)))[value as usize]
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
    /// Linear RGB albedo of the whole mesh, where `colors` is empty.
    pub color: [f32; 3],
    /// Linear RGB albedo per vertex (same length as `positions`; interpolated across each
    /// triangle), or empty.
    pub colors: Vec<[f32; 3]>,
    /// Texture coordinates of `mask` and `texture` per vertex (same length as `positions`), or
    /// empty.
    pub uvs: Vec<glam::Vec2>,
    /// The mesh's cut-out mask, shared by the meshes of one material; `None`: opaque
    /// everywhere (also when `uvs` is empty).
    pub mask: Option<std::sync::Arc<AlphaMask>>,
    /// The mesh's colour texture, which multiplies `color` (or `colors`); `None`: untextured.
    pub texture: Option<std::sync::Arc<ColorTexture>>,
}

impl Mesh {
    /// Whether the surface of triangle `triangle` is there at barycentrics `(u, v)` of its second
    /// and third corners: always without a mask.
    #[inline]
    pub fn covers(&self, triangle: usize, u: f32, v: f32) -> bool {
        let Some(mask) = &self.mask else { return true };
        let [a, b, c] = self.triangles[triangle].map(|i| self.uvs.get(i as usize).copied().unwrap_or_default());
        mask.covers(a * (1.0 - u - v) + b * u + c * v)
    }

    /// The colour `base` (the mesh's or its vertices' at the point) times the texture at
    /// barycentrics `(u, v)` of triangle `triangle`: `base` without a texture.
    #[inline]
    pub fn textured(&self, triangle: usize, u: f32, v: f32, base: [f32; 3]) -> [f32; 3] {
        let Some(texture) = &self.texture else { return base };
        let [a, b, c] = self.triangles[triangle].map(|i| self.uvs.get(i as usize).copied().unwrap_or_default());
        let color = texture.sample(a * (1.0 - u - v) + b * u + c * v);
        [base[0] * color[0], base[1] * color[1], base[2] * color[2]]
    }
}

/// How many voxels [`Volume::visit_surface_points`] looks at, at most (about): a 128^3 volume in
/// full, larger ones in strides.
pub const SURFACE_POINT_VOXELS: usize = 1 << 21;

/// A scalar volume shown as the isosurface `value = iso` (inside where `value >= iso`).
/// Voxel `(i, j, k)` sits at `origin + (i, j, k) * spacing`, x fastest in `data`.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    /// Voxel counts along x, y, z.
    pub dims: [usize; 3],
    /// Voxel spacing, world units.
    pub spacing: Vec3,
    /// Position of voxel (0, 0, 0).
    pub origin: Vec3,
    /// Values, `data[i + dims[0] * (j + dims[1] * k)]`.
    pub data: Vec<f32>,
    /// Isovalue.
    pub iso: f32,
    /// Linear RGB albedo of the surface.
    pub color: [f32; 3],
}

impl Volume {
    /// World-space bounds of the voxel centres.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let extent = Vec3::new(
            (self.dims[0] - 1) as f32,
            (self.dims[1] - 1) as f32,
            (self.dims[2] - 1) as f32,
        ) * self.spacing;
        (self.origin, self.origin + extent)
    }

    /// Calls `visit` with the position of each voxel on the isosurface's solid side (at or above
    /// the isovalue) that has a neighbour off it or lies on the grid's edge: the surface to
    /// frame, not the volume's box. Past [`SURFACE_POINT_VOXELS`] voxels the grid is walked in
    /// strides (a stride's error in position, a fraction of a percent of the volume's side).
    pub fn visit_surface_points(&self, mut visit: impl FnMut(Vec3)) {
        let [nx, ny, nz] = self.dims;
        let voxels = (nx * ny * nz) as f64;
        let stride = ((voxels / SURFACE_POINT_VOXELS as f64).cbrt().ceil() as usize).max(1);
        let solid = |i: usize, j: usize, k: usize| self.voxel(i, j, k) >= self.iso;
        for k in (0..nz).step_by(stride) {
            for j in (0..ny).step_by(stride) {
                for i in (0..nx).step_by(stride) {
                    if !solid(i, j, k) {
                        continue;
                    }
                    let edge = i < stride
                        || j < stride
                        || k < stride
                        || i + stride >= nx
                        || j + stride >= ny
                        || k + stride >= nz;
                    let open = edge
                        || !solid(i - stride, j, k)
                        || !solid(i + stride, j, k)
                        || !solid(i, j - stride, k)
                        || !solid(i, j + stride, k)
                        || !solid(i, j, k - stride)
                        || !solid(i, j, k + stride);
                    if open {
                        visit(self.origin + Vec3::new(i as f32, j as f32, k as f32) * self.spacing);
                    }
                }
            }
        }
    }

    /// Value at voxel `(i, j, k)`.
    #[inline]
    pub fn voxel(&self, i: usize, j: usize, k: usize) -> f32 {
        self.data[i + self.dims[0] * (j + self.dims[1] * k)]
    }

    /// Trilinear interpolation at world point `p` (clamped to the voxel grid).
    pub fn sample(&self, p: Vec3) -> f32 {
        let g = ((p - self.origin) / self.spacing).max(Vec3::ZERO);
        let max = Vec3::new(
            (self.dims[0] - 1) as f32,
            (self.dims[1] - 1) as f32,
            (self.dims[2] - 1) as f32,
        );
        let g = g.min(max);
        let base = g.floor().min((max - 1.0).max(Vec3::ZERO));
        let f = g - base;
        let (i, j, k) = (base.x as usize, base.y as usize, base.z as usize);
        let (i1, j1, k1) = (
            (i + 1).min(self.dims[0] - 1),
            (j + 1).min(self.dims[1] - 1),
            (k + 1).min(self.dims[2] - 1),
        );
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let c00 = lerp(self.voxel(i, j, k), self.voxel(i1, j, k), f.x);
        let c10 = lerp(self.voxel(i, j1, k), self.voxel(i1, j1, k), f.x);
        let c01 = lerp(self.voxel(i, j, k1), self.voxel(i1, j, k1), f.x);
        let c11 = lerp(self.voxel(i, j1, k1), self.voxel(i1, j1, k1), f.x);
        lerp(lerp(c00, c10, f.y), lerp(c01, c11, f.y), f.z)
    }

    /// Gradient of the interpolated field at `p`: Sobel-weighted central differences. Each
    /// axis's difference, one voxel either side, is averaged over the 3 x 3 neighbours across
    /// that axis (one voxel apart, weights 1-2-1), from 27 trilinear samples. The plain central
    /// difference follows the trilinear field's kink at every voxel plane, which shows as bands
    /// along the slices of anisotropic scans and as a cell pattern in the AO; the smoothing
    /// across the axis keeps the normals smooth there (`gradient_sobel_smooths_a_sliced_sphere`
    /// measures it).
    pub fn gradient(&self, p: Vec3) -> Vec3 {
        let h = self.spacing;
        // samples[k][j][i]: the field at p + (i - 1, j - 1, k - 1) voxels.
        let mut samples = [[[0.0f32; 3]; 3]; 3];
        for (k, plane) in samples.iter_mut().enumerate() {
            for (j, row) in plane.iter_mut().enumerate() {
                for (i, value) in row.iter_mut().enumerate() {
                    let offset = Vec3::new(i as f32 - 1.0, j as f32 - 1.0, k as f32 - 1.0);
                    *value = self.sample(p + offset * h);
                }
            }
        }
        const WEIGHTS: [f32; 3] = [0.25, 0.5, 0.25];
        let mut g = Vec3::ZERO;
        for a in 0..3 {
            for b in 0..3 {
                let w = WEIGHTS[a] * WEIGHTS[b];
                g.x += w * (samples[a][b][2] - samples[a][b][0]);
                g.y += w * (samples[a][2][b] - samples[a][0][b]);
                g.z += w * (samples[2][a][b] - samples[0][a][b]);
            }
        }
        g / (2.0 * h)
    }

    /// Number of voxels.
    pub fn voxel_count(&self) -> usize {
        self.dims.iter().product()
    }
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

/// What a molecule file held (for logs and the viewer's HUD).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MoleculeInfo {
    /// Atoms drawn.
    pub atoms: usize,
    /// Distinct chains among them.
    pub chains: usize,
}

/// Everything to render.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Name shown in logs.
    pub name: String,
    /// Spheres.
    pub spheres: Vec<Sphere>,
    /// Cylinders.
    pub cylinders: Vec<Cylinder>,
    /// Boxes.
    pub boxes: Vec<AaBox>,
    /// Triangle meshes.
    pub meshes: Vec<Mesh>,
    /// Volumes shown as isosurfaces.
    pub volumes: Vec<Volume>,
    /// Set by the molecule loaders.
    pub molecule: Option<MoleculeInfo>,
    /// Default view.
    pub view: ViewHint,
    /// Where the scene's origin lies in the file's coordinates: a file whose coordinates sit far
    /// from the origin for their extent (survey and CAD data) is recentred on load, because f32
    /// coordinates there lose the precision AO needs; zero otherwise. Cameras given in the file's
    /// coordinates subtract it.
    pub offset: DVec3,
    /// What the loader noticed and worked round (NaN voxels, points far from the rest), for the
    /// user to read: the command line prints each after the file's name.
    pub warnings: Vec<String>,
    /// Set by the loader where a few points lie far from the rest (a mistyped coordinate): the
    /// bounding sphere of the rest, which [`Scene::framing_sphere`] returns. `None` otherwise.
    pub bulk: Option<(Vec3, f32)>,
    /// The box of [`Scene::boxes`] that [`Scene::add_ground`] added, if any: framing leaves it
    /// out, so the object fills the frame and the ground runs past its edges.
    pub ground: Option<usize>,
}

impl Scene {
    /// An empty scene with a default front view.
    pub fn new(name: impl Into<String>) -> Scene {
        Scene {
            name: name.into(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            boxes: Vec::new(),
            meshes: Vec::new(),
            volumes: Vec::new(),
            molecule: None,
            view: ViewHint::Framing {
                direction: Vec3::Z,
                up: Vec3::Y,
            },
            offset: DVec3::ZERO,
            warnings: Vec::new(),
            bulk: None,
            ground: None,
        }
    }

    /// Moves everything by `-shift` (computed in f64, so coordinates far from the origin keep
    /// what precision they have) and adds `shift` to [`Scene::offset`].
    pub fn recentre(&mut self, shift: DVec3) {
        let moved = |p: Vec3| (p.as_dvec3() - shift).as_vec3();
        for sphere in &mut self.spheres {
            sphere.center = moved(sphere.center);
        }
        for cylinder in &mut self.cylinders {
            (cylinder.a, cylinder.b) = (moved(cylinder.a), moved(cylinder.b));
        }
        for b in &mut self.boxes {
            (b.min, b.max) = (moved(b.min), moved(b.max));
        }
        for mesh in &mut self.meshes {
            mesh.positions.iter_mut().for_each(|p| *p = moved(*p));
        }
        for volume in &mut self.volumes {
            volume.origin = moved(volume.origin);
        }
        if let ViewHint::LookAt { eye, target, .. } = &mut self.view {
            (*eye, *target) = (moved(*eye), moved(*target));
        }
        if let Some((center, _)) = &mut self.bulk {
            *center = moved(*center);
        }
        self.offset += shift;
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
        for c in &self.cylinders {
            min = min.min(c.a.min(c.b) - c.radius);
            max = max.max(c.a.max(c.b) + c.radius);
        }
        for m in &self.meshes {
            for &p in &m.positions {
                min = min.min(p);
                max = max.max(p);
            }
        }
        for v in &self.volumes {
            let (lo, hi) = v.bounds();
            min = min.min(lo);
            max = max.max(hi);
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
        for cylinder in &self.cylinders {
            r = r
                .max(c.distance(cylinder.a) + cylinder.radius)
                .max(c.distance(cylinder.b) + cylinder.radius);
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
        for v in &self.volumes {
            let (lo, hi) = v.bounds();
            r = r.max(c.distance(lo)).max(c.distance(hi));
        }
        Some((c, r.max(f32::MIN_POSITIVE)))
    }

    /// The sphere the view frames and the adaptive AO radius follows: the bounding sphere, or
    /// [`Scene::bulk`] where the loader found a few points far from the rest (one coordinate at
    /// 1e6 would otherwise shrink everything else below a pixel). `None` for an empty scene.
    pub fn framing_sphere(&self) -> Option<(Vec3, f32)> {
        self.bulk.or_else(|| self.bounding_sphere())
    }

    /// The scene's own camera: its fixed look-at view, or a framing of the
    /// [framing sphere](Scene::framing_sphere) from its preferred direction. `None` for an empty
    /// scene.
    pub fn default_camera(&self, projection: Projection, width: u32, height: u32) -> Option<Camera> {
        let (center, radius) = self.framing_sphere()?;
        Some(match self.view {
            ViewHint::Framing { direction, up } => {
                let sphere = Camera::framing(center, radius, direction, up, projection, width, height);
                self.fitted(&sphere, (center, radius), view::FRAME_FILL)
                    .unwrap_or(sphere)
            }
            ViewHint::LookAt { eye, target, up } => look_at(eye, target, up, center, radius, projection, width, height),
        })
    }

    /// Adds a ground slab under the scene: perpendicular to the view hint's up axis (the nearest
    /// coordinate axis), touching the lowest point, extending `extent` bounding radii around the
    /// centre, thickness 2% of the radius. For figures (contact shadows) and for the "object on a
    /// plane" comparisons.
    pub fn add_ground(&mut self, extent: f32, color: [f32; 3]) {
        let (Some((min, max)), Some((center, radius))) = (self.bounds(), self.bounding_sphere()) else {
            return;
        };
        let up = match self.view {
            ViewHint::Framing { up, .. } | ViewHint::LookAt { up, .. } => up,
        };
        let axis = up.abs().max_position();
        let sign = up[axis].signum();
        let half = radius * extent;
        let thickness = radius * 0.02;
        let mut lo = center - Vec3::splat(half);
        let mut hi = center + Vec3::splat(half);
        if sign >= 0.0 {
            hi[axis] = min[axis];
            lo[axis] = min[axis] - thickness;
        } else {
            lo[axis] = max[axis];
            hi[axis] = max[axis] + thickness;
        }
        self.ground = Some(self.boxes.len());
        self.boxes.push(AaBox {
            min: lo,
            max: hi,
            color,
            inward: false,
        });
    }

    /// Number of primitives, for logs.
    pub fn primitive_count(&self) -> usize {
        self.spheres.len()
            + self.cylinders.len()
            + self.boxes.len()
            + self.meshes.iter().map(|m| m.triangles.len()).sum::<usize>()
            + self.volumes.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    /// A volume of `dims` voxels of `spacing` from the origin, valued `field(position)`.
    fn volume_of(dims: [usize; 3], spacing: Vec3, field: impl Fn(Vec3) -> f32) -> Volume {
        let mut data = Vec::with_capacity(dims.iter().product());
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    data.push(field(Vec3::new(i as f32, j as f32, k as f32) * spacing));
                }
            }
        }
        Volume {
            dims,
            spacing,
            origin: Vec3::ZERO,
            data,
            iso: 0.5,
            color: [1.0; 3],
        }
    }

    #[test]
    fn gradient_is_exact_for_a_linear_field() {
        let slope = Vec3::new(0.5, -2.0, 3.0);
        let volume = volume_of([8, 8, 8], Vec3::new(1.0, 1.5, 3.0), |p| slope.dot(p));
        for p in [
            Vec3::new(3.3, 4.1, 9.7),
            Vec3::new(4.0, 6.0, 12.0),
            Vec3::new(2.5, 3.2, 6.4),
        ] {
            let g = volume.gradient(p);
            assert!((g - slope).length() < 1e-4, "{p}: {g}");
        }
    }

    /// A ball's mask (1 inside, 0 outside) sampled on 1 x 1 x 3 voxels, as a segmentation of a
    /// scan with thick slices: the normals of its isosurface against the ball's radial ones.
    #[test]
    fn gradient_sobel_smooths_a_sliced_sphere() {
        let (centre, radius) = (Vec3::new(20.0, 20.0, 21.0), 14.0);
        let volume = volume_of([41, 41, 15], Vec3::new(1.0, 1.0, 3.0), |p| {
            if p.distance(centre) <= radius {
                1.0
            } else {
                0.0
            }
        });
        // Surface points: bisection for the isovalue along rays from the centre.
        let directions = (0..400).map(|n| {
            let z = 1.0 - 2.0 * (n as f32 + 0.5) / 400.0;
            let phi = n as f32 * 2.399_963;
            Vec3::new((1.0 - z * z).sqrt() * phi.cos(), (1.0 - z * z).sqrt() * phi.sin(), z)
        });
        let central = |p: Vec3| {
            let h = volume.spacing;
            Vec3::new(
                volume.sample(p + Vec3::X * h.x) - volume.sample(p - Vec3::X * h.x),
                (volume.sample(p + Vec3::Y * h.y) - volume.sample(p - Vec3::Y * h.y)) * h.x / h.y,
                (volume.sample(p + Vec3::Z * h.z) - volume.sample(p - Vec3::Z * h.z)) * h.x / h.z,
            )
        };
        let (mut sobel_error, mut central_error, mut count) = (0.0f32, 0.0f32, 0);
        for direction in directions.filter(|d| d.z.abs() < 0.8) {
            let (mut inside, mut outside) = (0.0f32, radius + 4.0);
            for _ in 0..30 {
                let t = 0.5 * (inside + outside);
                if volume.sample(centre + direction * t) > volume.iso {
                    inside = t;
                } else {
                    outside = t;
                }
            }
            let p = centre + direction * inside;
            let angle = |g: Vec3| (-g).normalize().dot(direction).clamp(-1.0, 1.0).acos().to_degrees();
            sobel_error += angle(volume.gradient(p));
            central_error += angle(central(p));
            count += 1;
        }
        let (sobel, central) = (sobel_error / count as f32, central_error / count as f32);
        assert!(count > 200);
        assert!(
            sobel < 0.75 * central,
            "mean normal error: Sobel {sobel:.2} deg, central {central:.2} deg"
        );
    }

    /// The mask samples its image's nearest texel (row 0 at the top), repeats, and is needed
    /// only where something is cut away.
    #[test]
    fn an_alpha_mask_samples_the_nearest_texel_and_repeats() {
        // A 4 x 2 image whose texel (3, 0) alone is cut away.
        let mask = AlphaMask::from_alpha(4, 2, 0.5, |x, y| if (x, y) == (3, 0) { 0.0 } else { 1.0 }).unwrap();
        assert_eq!(mask.size, AlphaMask::SIZE);
        for (uv, covered) in [
            ((0.9, 0.1), false),
            ((0.7, 0.1), true),
            ((0.9, 0.6), true),
            ((1.9, 2.1), false),
            ((-0.1, -0.9), false),
            ((-0.3, 0.1), true),
        ] {
            assert_eq!(mask.covers(Vec2::new(uv.0, uv.1)), covered, "{uv:?}");
        }
        assert!(AlphaMask::from_alpha(4, 2, 0.5, |_, _| 0.5).is_none());
        assert!(AlphaMask::from_alpha(0, 2, 0.5, |_, _| 0.0).is_none());
        // A mesh without a mask is there everywhere; with one, where its texture coordinates say.
        let mut mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::Z; 3],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        assert!(mesh.covers(0, 0.9, 0.05));
        mesh.uvs = vec![Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        mesh.mask = Some(std::sync::Arc::new(mask));
        assert!(!mesh.covers(0, 0.9, 0.05) && mesh.covers(0, 0.1, 0.05));
    }

    /// Colour textures are sampled bilinearly in linear RGB, repeating, and multiply the base
    /// colour.
    #[test]
    fn a_color_texture_is_bilinear_in_linear_rgb_and_repeats() {
        // 2 x 2: black and white in a checker, sRGB 188 (linear 0.5) nowhere.
        let (black, white) = ([0, 0, 0, 255], [255, 255, 255, 255]);
        let texture = ColorTexture {
            size: 2,
            texels: vec![black, white, white, black],
        };
        let at = |u: f32, v: f32| texture.sample(Vec2::new(u, v));
        assert_eq!(at(0.25, 0.25), [0.0; 3]);
        assert_eq!(at(0.75, 0.25), [1.0; 3]);
        // Halfway between texel centres: the mean of linear values, not of sRGB bytes.
        assert!((at(0.5, 0.25)[0] - 0.5).abs() < 1e-6);
        // Across the edge, wrapping to the other side's texels; at the centre all four.
        assert!((at(0.0, 0.25)[1] - 0.5).abs() < 1e-6 && (at(1.0, 0.25)[1] - 0.5).abs() < 1e-6);
        assert!((at(0.5, 0.5)[2] - 0.5).abs() < 1e-6);
        assert_eq!(at(-0.25, 3.25), [1.0; 3]);
        let mut mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::Z; 3],
            triangles: vec![[0, 1, 2]],
            uvs: vec![Vec2::new(0.75, 0.25); 3],
            ..Default::default()
        };
        assert_eq!(mesh.textured(0, 0.2, 0.3, [0.5, 0.25, 1.0]), [0.5, 0.25, 1.0]);
        mesh.texture = Some(std::sync::Arc::new(texture));
        assert_eq!(mesh.textured(0, 0.2, 0.3, [0.5, 0.25, 1.0]), [0.5, 0.25, 1.0]);
        mesh.uvs = vec![Vec2::new(0.25, 0.25); 3];
        assert_eq!(mesh.textured(0, 0.2, 0.3, [0.5, 0.25, 1.0]), [0.0; 3]);
    }
}
