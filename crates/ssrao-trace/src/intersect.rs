//! Ray-primitive intersection over a [`Scene`].

use glam::Vec3;
use ssrao_scene::{AaBox, Mesh, Scene, Sphere};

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
    /// Unit geometric (or interpolated) normal, facing against the ray.
    pub normal: Vec3,
    /// Linear RGB albedo.
    pub color: [f32; 3],
}

/// Intersects rays with a scene. Brute force over the analytic shapes; meshes are tested
/// triangle by triangle.
pub struct Tracer<'a> {
    scene: &'a Scene,
}

impl<'a> Tracer<'a> {
    /// A tracer over `scene`.
    pub fn new(scene: &'a Scene) -> Tracer<'a> {
        Tracer { scene }
    }

    /// Nearest hit with `t_min < t < t_max`.
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_far = t_max;
        for s in &self.scene.spheres {
            if let Some(h) = sphere(s, ray, t_min, t_far) {
                t_far = h.t;
                best = Some(h);
            }
        }
        for b in &self.scene.boxes {
            if let Some(h) = aabox(b, ray, t_min, t_far) {
                t_far = h.t;
                best = Some(h);
            }
        }
        for m in &self.scene.meshes {
            if let Some(h) = mesh(m, ray, t_min, t_far) {
                t_far = h.t;
                best = Some(h);
            }
        }
        best.map(|mut h| {
            if h.normal.dot(ray.dir) > 0.0 {
                h.normal = -h.normal;
            }
            h
        })
    }

    /// True if anything is hit with `t_min < t < t_max`.
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        self.intersect(ray, t_min, t_max).is_some()
    }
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
    let (t, axis_values) = if b.inward { (t_exit, tbig) } else { (t_enter, tsmall) };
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

/// Ray-mesh intersection, Moller-Trumbore per triangle, normals interpolated.
pub fn mesh(m: &Mesh, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
    let mut best: Option<(f32, usize, f32, f32)> = None;
    let mut t_far = t_max;
    for (ti, tri) in m.triangles.iter().enumerate() {
        let [a, b, c] = tri.map(|i| m.positions[i as usize]);
        if let Some((t, u, v)) = triangle(a, b, c, ray, t_min, t_far) {
            t_far = t;
            best = Some((t, ti, u, v));
        }
    }
    best.map(|(t, ti, u, v)| {
        let [ia, ib, ic] = m.triangles[ti].map(|i| i as usize);
        let n = m.normals[ia] * (1.0 - u - v) + m.normals[ib] * u + m.normals[ic] * v;
        let geometric = (m.positions[ib] - m.positions[ia]).cross(m.positions[ic] - m.positions[ia]);
        let normal = n.try_normalize().unwrap_or_else(|| geometric.normalize_or_zero());
        Hit {
            t,
            normal,
            color: m.color,
        }
    })
}

/// Moller-Trumbore: `(t, u, v)` with barycentrics `u, v` of vertices `b, c`.
#[inline]
pub fn triangle(a: Vec3, b: Vec3, c: Vec3, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
    let e1 = b - a;
    let e2 = c - a;
    let pvec = ray.dir.cross(e2);
    let det = e1.dot(pvec);
    if det.abs() < 1e-12 {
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
