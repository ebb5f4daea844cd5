//! Ray-scene intersection through a bounding volume hierarchy (obvhs' compressed-wide BVH) over
//! every primitive of a [`Scene`]: spheres, boxes and mesh triangles.

use glam::{Vec3, Vec3A};
use obvhs::{aabb::Aabb, cwbvh::CwBvh, ray::RayHit, Boundable, BvhBuildParams};
use ssrao_core::{bend_to_eye, face_eye};
use ssrao_scene::{AaBox, Cylinder, Mesh, Scene, Sphere, Volume};
use std::time::Duration;

/// A ray `origin + t * dir`, `dir` unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub origin: Vec3,
    /// Unit direction.
    pub dir: Vec3,
}

/// The nearest intersection along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter.
    pub t: f32,
    /// Unit shading normal, facing against the ray.
    pub normal: Vec3,
    /// Linear RGB albedo.
    pub color: [f32; 3],
}

/// One primitive of the scene, by index.
#[derive(Clone, Copy, Debug)]
enum Primitive {
    Sphere(u32),
    Cylinder(u32),
    Box(u32),
    Triangle { mesh: u32, triangle: u32 },
    Volume(u32),
}

/// A primitive with its bounds, as the BVH builder wants it.
struct Bounded {
    aabb: Aabb,
}

impl Boundable for Bounded {
    fn aabb(&self) -> Aabb {
        self.aabb
    }
}

/// Intersects rays with a scene through a BVH built once.
pub struct Tracer<'a> {
    scene: &'a Scene,
    primitives: Vec<Primitive>,
    bvh: Option<CwBvh>,
    /// The BVH is built and traversed in world units times this power of two, chosen so the
    /// scene's extent is about 1: obvhs' node test ignores the first `1e-4` of every ray, which
    /// in world units would hide a whole scene a few micrometres across (or millimetres in
    /// metres). Scaling by a power of two is exact, so hits are unchanged.
    to_bvh_units: f32,
}

/// Primitives that share one box centre, past which [`break_ties`] widens their boxes.
const TIED_CENTRES: usize = 8;

/// Widens the boxes of primitives that share a centre (duplicated points, concentric shells) by
/// a pseudo-random 0 to 1e-5 of the scene's extent on each side. Among equal centres obvhs'
/// PLOC builder finds equal merge costs and, taking the last of equals, merges such a group one
/// primitive at a time: a chain, built in quadratic time (10,000 coincident spheres took 3 s,
/// 40,000 over a minute) and deeper than its 32-entry traversal stack, which then loses hits.
/// Widened boxes still bound their primitives, so hits are unchanged; scenes without such
/// groups are left exactly as they were.
fn break_ties(bounds: &mut [Bounded]) {
    let centre_bits = |b: &Bounded| {
        let centre = (b.aabb.min + b.aabb.max) * 0.5;
        [centre.x, centre.y, centre.z].map(f32::to_bits)
    };
    let mut order: Vec<u32> = (0..bounds.len() as u32).collect();
    order.sort_unstable_by_key(|&i| centre_bits(&bounds[i as usize]));
    let mut tied = Vec::new();
    for group in order.chunk_by(|&a, &b| centre_bits(&bounds[a as usize]) == centre_bits(&bounds[b as usize])) {
        if group.len() >= TIED_CENTRES {
            tied.extend_from_slice(group);
        }
    }
    if tied.is_empty() {
        return;
    }
    let (min, max) = bounds
        .iter()
        .fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(min, max), b| {
            (min.min(b.aabb.min), max.max(b.aabb.max))
        });
    let scale = 1e-5 * (max - min).max_element().max(f32::MIN_POSITIVE);
    // A fixed hash of the index (splitmix64): the same scene always builds the same tree.
    let unit = |seed: u64| {
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    for i in tied {
        let seed = 6 * i as u64;
        let low = Vec3A::new(unit(seed), unit(seed + 1), unit(seed + 2)) * scale;
        let high = Vec3A::new(unit(seed + 3), unit(seed + 4), unit(seed + 5)) * scale;
        let b = &mut bounds[i as usize];
        b.aabb = Aabb::new(b.aabb.min - low, b.aabb.max + high);
    }
}

fn aabb(min: Vec3, max: Vec3) -> Aabb {
    Aabb::new(Vec3A::from(min), Vec3A::from(max))
}

impl<'a> Tracer<'a> {
    /// Builds the BVH over every primitive of `scene`.
    pub fn new(scene: &'a Scene) -> Tracer<'a> {
        let mut primitives = Vec::new();
        let mut bounds = Vec::new();
        for (i, s) in scene.spheres.iter().enumerate() {
            primitives.push(Primitive::Sphere(i as u32));
            bounds.push(Bounded {
                aabb: aabb(s.center - s.radius, s.center + s.radius),
            });
        }
        for (i, c) in scene.cylinders.iter().enumerate() {
            primitives.push(Primitive::Cylinder(i as u32));
            bounds.push(Bounded {
                aabb: aabb(c.a.min(c.b) - c.radius, c.a.max(c.b) + c.radius),
            });
        }
        for (i, b) in scene.boxes.iter().enumerate() {
            primitives.push(Primitive::Box(i as u32));
            bounds.push(Bounded {
                aabb: aabb(b.min, b.max),
            });
        }
        for (m, mesh) in scene.meshes.iter().enumerate() {
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
                primitives.push(Primitive::Triangle {
                    mesh: m as u32,
                    triangle: t as u32,
                });
                bounds.push(Bounded {
                    aabb: aabb(a.min(b).min(c), a.max(b).max(c)),
                });
            }
        }
        for (i, v) in scene.volumes.iter().enumerate() {
            let (lo, hi) = v.bounds();
            primitives.push(Primitive::Volume(i as u32));
            bounds.push(Bounded { aabb: aabb(lo, hi) });
        }
        let extent = bounds
            .iter()
            .map(|b| b.aabb.max - b.aabb.min)
            .filter(|e| e.is_finite())
            .fold(0.0f32, |largest, e| largest.max(e.max_element()));
        let to_bvh_units = bvh_scale(extent);
        for b in &mut bounds {
            b.aabb = Aabb::new(b.aabb.min * to_bvh_units, b.aabb.max * to_bvh_units);
        }
        break_ties(&mut bounds);
        let bvh = (!bounds.is_empty()).then(|| {
            obvhs::cwbvh::builder::build_cwbvh(&bounds, BvhBuildParams::medium_build(), &mut Duration::default())
        });
        Tracer {
            scene,
            primitives,
            bvh,
            to_bvh_units,
        }
    }

    /// The scene it traces.
    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// Number of primitives in the BVH.
    pub fn primitive_count(&self) -> usize {
        self.primitives.len()
    }

    fn primitive_hit(&self, primitive: Primitive, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        match primitive {
            Primitive::Sphere(i) => sphere(&self.scene.spheres[i as usize], ray, t_min, t_max),
            Primitive::Cylinder(i) => cylinder(&self.scene.cylinders[i as usize], ray, t_min, t_max),
            Primitive::Box(i) => aabox(&self.scene.boxes[i as usize], ray, t_min, t_max),
            Primitive::Triangle { mesh, triangle } => {
                mesh_triangle(&self.scene.meshes[mesh as usize], triangle as usize, ray, t_min, t_max)
            }
            Primitive::Volume(i) => isosurface(&self.scene.volumes[i as usize], ray, t_min, t_max),
        }
    }

    /// The ray parameter of [`Tracer::primitive_hit`] alone: occlusion rays skip the normals
    /// (interpolated and turned to the eye for triangles, a gradient for volumes) and colours.
    fn primitive_t(&self, primitive: Primitive, ray: &Ray, t_min: f32, t_max: f32) -> Option<f32> {
        match primitive {
            Primitive::Triangle { mesh, triangle: index } => {
                let m = &self.scene.meshes[mesh as usize];
                let [a, b, c] = m.triangles[index as usize].map(|i| m.positions[i as usize]);
                triangle(a, b, c, ray, t_min, t_max)
                    .filter(|&(_, u, v)| m.covers(index as usize, u, v))
                    .map(|(t, _, _)| t)
            }
            Primitive::Volume(i) => {
                isosurface_crossing(&self.scene.volumes[i as usize], ray, t_min, t_max).map(|(t, _)| t)
            }
            other => self.primitive_hit(other, ray, t_min, t_max).map(|hit| hit.t),
        }
    }

    /// The ray in BVH units ([`Tracer::to_bvh_units`]); the direction stays unit length, so ray
    /// parameters scale by the same factor.
    fn obvhs_ray(&self, ray: &Ray, t_min: f32, t_max: f32) -> obvhs::ray::Ray {
        let scale = self.to_bvh_units;
        obvhs::ray::Ray::new(
            Vec3A::from(ray.origin * scale),
            Vec3A::from(ray.dir),
            t_min * scale,
            t_max * scale,
        )
    }

    /// Nearest hit with `t_min < t < t_max`; its normal faces against the ray.
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let mut found = RayHit::none();
        // Keep the whole hit of the nearest primitive so far: re-evaluating the winner afterwards
        // would need a slightly larger t_max, which a marched surface can fall outside of.
        let mut nearest: Option<Hit> = None;
        let to_world = 1.0 / self.to_bvh_units;
        bvh.ray_traverse(self.obvhs_ray(ray, t_min, t_max), &mut found, |r, id| {
            let primitive = self.primitives[bvh.primitive_indices[id] as usize];
            match self.primitive_hit(primitive, ray, t_min, r.tmax * to_world) {
                Some(hit) => {
                    nearest = Some(hit);
                    hit.t * self.to_bvh_units
                }
                None => f32::INFINITY,
            }
        });
        let mut hit = nearest?;
        if hit.normal.dot(ray.dir) > 0.0 {
            hit.normal = -hit.normal;
        }
        Some(hit)
    }

    /// True if anything is hit with `t_min < t < t_max` (stops at the first hit found).
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        let Some(bvh) = self.bvh.as_ref() else { return false };
        let to_world = 1.0 / self.to_bvh_units;
        !bvh.ray_traverse_miss(self.obvhs_ray(ray, t_min, t_max), |r, id| {
            let primitive = self.primitives[bvh.primitive_indices[id] as usize];
            self.primitive_t(primitive, ray, t_min, r.tmax * to_world)
                .map_or(f32::INFINITY, |t| t * self.to_bvh_units)
        })
    }
}

/// The power of two that brings a scene extent into `[1, 2)` (1 for an empty or degenerate
/// extent), so that scaling coordinates by it is exact.
fn bvh_scale(extent: f32) -> f32 {
    if !(extent > 0.0 && extent.is_finite()) {
        return 1.0;
    }
    let exponent = (-extent.log2().floor()).clamp(-100.0, 100.0) as i32;
    2f32.powi(exponent)
}

/// Ray-sphere intersection (the numerically stable form: `b` from the offset to the centre).
pub fn sphere(s: &Sphere, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
    let oc = ray.origin - s.center;
    let b = oc.dot(ray.dir);
    // Distance^2 from the centre to the ray line, computed without cancellation.
    let perp = oc - b * ray.dir;
    let disc = s.radius * s.radius - perp.length_squared();
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let near = -b - root;
    let far = -b + root;
    let t = if near > t_min { near } else { far };
    if t <= t_min || t >= t_max {
        return None;
    }
    let p = ray.origin + ray.dir * t;
    Some(Hit {
        t,
        normal: (p - s.center) / s.radius,
        color: s.color,
    })
}

/// Ray intersection with the open cylinder of `c` (its lateral surface between the end points).
pub fn cylinder(c: &Cylinder, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
    let axis = c.b - c.a;
    let length = axis.length();
    if length <= 0.0 {
        return None;
    }
    let u = axis / length;
    let w = ray.origin - c.a;
    let d_perp = ray.dir - u * ray.dir.dot(u);
    let w_perp = w - u * w.dot(u);
    let a = d_perp.length_squared();
    if a <= 1e-12 {
        return None;
    }
    let b = w_perp.dot(d_perp);
    let disc = b * b - a * (w_perp.length_squared() - c.radius * c.radius);
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    for t in [(-b - root) / a, (-b + root) / a] {
        if t <= t_min || t >= t_max {
            continue;
        }
        let along = (w + ray.dir * t).dot(u);
        if (0.0..=length).contains(&along) {
            let p = ray.origin + ray.dir * t;
            let normal = (p - (c.a + u * along)) / c.radius;
            return Some(Hit {
                t,
                normal,
                color: c.color,
            });
        }
    }
    None
}

/// Ray-box intersection (slab test). Outside boxes return the entry face, inward boxes the exit
/// face with the normal pointing inside.
pub fn aabox(b: &AaBox, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
    let inv = ray.dir.recip();
    let t0 = (b.min - ray.origin) * inv;
    let t1 = (b.max - ray.origin) * inv;
    let tsmall = t0.min(t1);
    let tbig = t0.max(t1);
    let t_enter = tsmall.max_element();
    let t_exit = tbig.min_element();
    if t_enter > t_exit {
        return None;
    }
    // A ray starting inside an outward box exits through it (relevant for any-hit queries from
    // surface points): report the exit then, as the surface is still in the way.
    let (t, axis_values) = if b.inward || t_enter <= t_min {
        (t_exit, tbig)
    } else {
        (t_enter, tsmall)
    };
    if t <= t_min || t >= t_max {
        return None;
    }
    let axis = if axis_values.x == t {
        0
    } else if axis_values.y == t {
        1
    } else {
        2
    };
    let mut normal = Vec3::ZERO;
    // Outward normal of the face hit; for inward boxes it is flipped to face the interior.
    normal[axis] = if ray.dir[axis] > 0.0 { -1.0 } else { 1.0 };
    if b.inward {
        normal = -normal;
    }
    Some(Hit {
        t,
        normal,
        color: b.color,
    })
}

/// `gradient` at unit length, divided by its largest component first: its squared length
/// overflows f32 for values above about 1e19 per voxel (and underflows below 1e-19), and a
/// volume's values are in whatever unit the scanner or simulation wrote. `None` for a zero
/// gradient. `gbuffer_volume.wgsl` normalises the same way.
fn unit_gradient(gradient: Vec3) -> Option<Vec3> {
    (gradient / gradient.abs().max_element()).try_normalize()
}

/// Ray-triangle intersection against triangle `index` of `m`, with the interpolated normal;
/// none where the mesh's mask cuts the triangle away (the ray goes on through the hole).
pub fn mesh_triangle(m: &Mesh, index: usize, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
    let [ia, ib, ic] = m.triangles[index].map(|i| i as usize);
    let (a, b, c) = (m.positions[ia], m.positions[ib], m.positions[ic]);
    let (t, u, v) = triangle(a, b, c, ray, t_min, t_max).filter(|&(_, u, v)| m.covers(index, u, v))?;
    let n = m.normals[ia] * (1.0 - u - v) + m.normals[ib] * u + m.normals[ic] * v;
    let geometric = (b - a).cross(c - a);
    // On the eye's side of the triangle whatever its winding, and facing the eye at a
    // silhouette (as `gbuffer_mesh.wgsl` does).
    let normal = face_eye(
        n.try_normalize().unwrap_or(geometric.normalize_or_zero()),
        geometric,
        ray.dir,
    );
    // Interpolated as the rasteriser does (`gbuffer_mesh.wgsl`), in linear RGB.
    let color = match (m.colors.get(ia), m.colors.get(ib), m.colors.get(ic)) {
        (Some(ca), Some(cb), Some(cc)) => {
            (Vec3::from(*ca) * (1.0 - u - v) + Vec3::from(*cb) * u + Vec3::from(*cc) * v).to_array()
        }
        _ => m.color,
    };
    // Times the colour texture, sampled as `gbuffer_mesh.wgsl` `texture_color` does.
    let color = m.textured(index, u, v, color);
    Some(Hit { t, normal, color })
}

/// First crossing of a ray into the isosurface of `v` (from `value < iso` to `value >= iso`):
/// marched at half the smallest voxel spacing with trilinear samples, then refined by bisection;
/// the normal is the negated gradient (pointing to lower values, i.e. out of the surface). A
/// ray entering the volume's box already inside the surface hits at the box, with the normal of
/// the face it enters.
pub fn isosurface(v: &Volume, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
    let (t, cut_axis) = isosurface_crossing(v, ray, t_min, t_max)?;
    let normal = match cut_axis {
        // The surface there is the box's face, where the volume is cut open: its normal, not
        // the gradient of the values beside the cut (`gbuffer_volume.wgsl` picks the same face).
        Some(axis) => {
            let mut normal = Vec3::ZERO;
            normal[axis] = -ray.dir[axis].signum();
            normal
        }
        // The gradient of trilinear samples can face away from the eye at a grazing hit.
        None => bend_to_eye(
            unit_gradient(-v.gradient(ray.origin + ray.dir * t)).unwrap_or(-ray.dir),
            ray.dir,
        ),
    };
    Some(Hit {
        t,
        normal,
        color: v.color,
    })
}

/// Where [`isosurface`] hits, without the normal (occlusion rays need no more): the ray
/// parameter, and the axis of the box face it enters when it enters already inside the surface.
fn isosurface_crossing(v: &Volume, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, Option<usize>)> {
    let (lo, hi) = v.bounds();
    let inv = ray.dir.recip();
    let t0 = (lo - ray.origin) * inv;
    let t1 = (hi - ray.origin) * inv;
    let enter = t0.min(t1).max_element().max(t_min);
    let exit = t0.max(t1).min_element().min(t_max);
    if enter > exit {
        return None;
    }
    let step = 0.5 * v.spacing.min_element();
    let inside = |t: f32| v.sample(ray.origin + ray.dir * t) >= v.iso;
    let started_outside_box = t0.min(t1).max_element() > t_min;
    let mut previous_t = enter;
    let mut previous_inside = inside(enter);
    if previous_inside && started_outside_box {
        let near = t0.min(t1);
        let axis = if near.x >= near.y && near.x >= near.z {
            0
        } else if near.y >= near.z {
            1
        } else {
            2
        };
        return Some((enter, Some(axis)));
    }
    let mut t = enter;
    while t < exit {
        t = (t + step).min(exit);
        let now_inside = inside(t);
        if now_inside && !previous_inside {
            let (mut a, mut b) = (previous_t, t);
            for _ in 0..12 {
                let m = 0.5 * (a + b);
                if inside(m) {
                    b = m;
                } else {
                    a = m;
                }
            }
            if b <= t_min || b >= t_max {
                return None;
            }
            return Some((b, None));
        }
        previous_inside = now_inside;
        previous_t = t;
    }
    None
}

/// Moller-Trumbore: `(t, u, v)` with barycentrics `u, v` of vertices `b, c`.
#[inline]
pub fn triangle(a: Vec3, b: Vec3, c: Vec3, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
    let e1 = b - a;
    let e2 = c - a;
    let pvec = ray.dir.cross(e2);
    let det = e1.dot(pvec);
    // Only a ray exactly in the triangle's plane is refused: an absolute threshold would drop
    // every triangle of a mesh in small enough units (det scales as the area).
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let tvec = ray.origin - a;
    let u = tvec.dot(pvec) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qvec = tvec.cross(e1);
    let v = ray.dir.dot(qvec) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qvec) * inv_det;
    (t > t_min && t < t_max).then_some((t, u, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ray through a cut-out texel goes on to what is behind; closest hits and occlusion
    /// rays alike.
    #[test]
    fn rays_pass_through_the_holes_of_a_mask() {
        let mask = ssrao_scene::AlphaMask::from_alpha(2, 1, 0.5, |x, _| if x == 0 { 0.0 } else { 1.0 }).unwrap();
        let mut scene = Scene::new("card before a wall");
        for (z, mask) in [(0.0, Some(std::sync::Arc::new(mask))), (-1.0, None)] {
            scene.meshes.push(Mesh {
                positions: vec![
                    Vec3::new(0.0, 0.0, z),
                    Vec3::new(1.0, 0.0, z),
                    Vec3::new(1.0, 1.0, z),
                    Vec3::new(0.0, 1.0, z),
                ],
                normals: vec![Vec3::Z; 4],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
                uvs: vec![
                    glam::Vec2::new(0.0, 1.0),
                    glam::Vec2::new(1.0, 1.0),
                    glam::Vec2::new(1.0, 0.0),
                    glam::Vec2::new(0.0, 0.0),
                ],
                mask,
                ..Default::default()
            });
        }
        let tracer = Tracer::new(&scene);
        for (x, depth) in [(0.25, 1.0), (0.75, 0.0)] {
            let ray = Ray {
                origin: Vec3::new(x, 0.5, 1.0),
                dir: Vec3::NEG_Z,
            };
            let hit = tracer.intersect(&ray, 0.0, f32::INFINITY).map(|h| h.t - 1.0);
            assert!(hit.is_some_and(|t| (t - depth).abs() < 1e-6), "x {x}: {hit:?}");
            assert_eq!(tracer.occluded(&ray, 0.0, 1.5), depth == 0.0, "x {x}");
        }
    }

    /// A triangle is hit at the same place in any units: an absolute threshold on the
    /// determinant (which scales as the area) missed every triangle under about 1e-10 across.
    #[test]
    fn triangles_are_hit_in_any_units() {
        // Below 1e-12 the products of three lengths reach f32's subnormals.
        for scale in [1e-12f32, 1e-9, 1e-6, 1.0, 1e6, 1e12] {
            let [a, b, c] = [
                Vec3::new(-1.0, -1.0, 0.0),
                Vec3::new(1.0, -1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ]
            .map(|p| p * scale);
            let ray = Ray {
                origin: Vec3::new(0.1, 0.2, 3.0) * scale,
                dir: Vec3::new(0.0, 0.0, -1.0),
            };
            let hit = triangle(a, b, c, &ray, 0.0, f32::INFINITY).map(|(t, _, _)| t / scale);
            assert!(hit.is_some_and(|t| (t - 3.0).abs() < 1e-5), "scale {scale}: {hit:?}");
        }
    }

    /// Brute force over every primitive, for comparison with the BVH.
    fn brute(scene: &Scene, ray: &Ray) -> Option<f32> {
        let mut best: Option<f32> = None;
        let mut keep = |h: Option<Hit>| {
            if let Some(h) = h {
                if best.is_none_or(|b| h.t < b) {
                    best = Some(h.t);
                }
            }
        };
        for s in &scene.spheres {
            keep(sphere(s, ray, 0.0, f32::INFINITY));
        }
        for b in &scene.boxes {
            keep(aabox(b, ray, 0.0, f32::INFINITY));
        }
        for m in &scene.meshes {
            for i in 0..m.triangles.len() {
                keep(mesh_triangle(m, i, ray, 0.0, f32::INFINITY));
            }
        }
        best
    }

    #[test]
    fn bvh_agrees_with_brute_force() {
        let mut scene = ssrao_scene::builtin::room();
        // A small fan of triangles so meshes are exercised too.
        let mut mesh = Mesh {
            color: [0.5; 3],
            ..Default::default()
        };
        for k in 0..50 {
            let a = k as f32 * 0.12;
            let base = mesh.positions.len() as u32;
            mesh.positions.extend([
                Vec3::new(-2.0 + a, 0.1, 1.0),
                Vec3::new(-1.9 + a, 0.1, 1.2),
                Vec3::new(-1.95 + a, 0.5, 1.1),
            ]);
            mesh.normals.extend([Vec3::Z; 3]);
            mesh.triangles.push([base, base + 1, base + 2]);
        }
        scene.meshes.push(mesh);
        let tracer = Tracer::new(&scene);
        let mut state = 12345u32;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let mut hits = 0;
        for _ in 0..3000 {
            let origin = Vec3::new(rnd() * 2.5, 1.5 + rnd(), rnd() * 2.5);
            let dir = Vec3::new(rnd(), rnd(), rnd()).normalize();
            let ray = Ray { origin, dir };
            let a = tracer.intersect(&ray, 0.0, f32::INFINITY).map(|h| h.t);
            let b = brute(&scene, &ray);
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-4 * b.max(1.0), "{a} vs {b}"),
                (None, None) => {}
                other => panic!("BVH and brute force disagree: {other:?} for {ray:?}"),
            }
            hits += a.is_some() as u32;
            assert_eq!(tracer.occluded(&ray, 0.0, 0.5), b.is_some_and(|t| t < 0.5));
        }
        assert!(hits > 2500, "rays start inside the room, so nearly all hit");
    }
}
