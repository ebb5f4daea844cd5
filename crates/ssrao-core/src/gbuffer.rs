//! The G-buffer: what pass 1 of the note stores per pixel.

use crate::camera::Camera;
use glam::Vec3;
use rayon::prelude::*;

/// Per-pixel geometry of one frame, row-major, row 0 at the top.
///
/// Background pixels (no geometry) have `depth == f32::INFINITY`; [`GBuffer::is_covered`] is the
/// coverage test. Positions and normals are in view space (see [`crate::camera`]).
#[derive(Clone, Debug, PartialEq)]
pub struct GBuffer {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear view depth (`-z_view`), `INFINITY` where nothing was hit.
    pub depth: Vec<f32>,
    /// View-space positions: the note's multiple-render-target path. `None` is the depth-only
    /// path, where the AO kernel reconstructs positions from depth and the inverse projection.
    pub position: Option<Vec<Vec3>>,
    /// Unit view-space normals facing the camera (zero for background).
    pub normal: Vec<Vec3>,
    /// Linear RGB albedo in `[0, 1]`.
    pub albedo: Vec<[f32; 3]>,
}

impl GBuffer {
    /// An all-background G-buffer with stored positions.
    pub fn new(width: u32, height: u32) -> GBuffer {
        let n = width as usize * height as usize;
        GBuffer {
            width,
            height,
            depth: vec![f32::INFINITY; n],
            position: Some(vec![Vec3::ZERO; n]),
            normal: vec![Vec3::ZERO; n],
            albedo: vec![[1.0; 3]; n],
        }
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True when the buffer has no pixels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row-major index of pixel `(x, y)`.
    #[inline]
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// True where geometry was hit.
    #[inline]
    pub fn is_covered(&self, index: usize) -> bool {
        self.depth[index].is_finite()
    }

    /// Number of covered pixels.
    pub fn covered_count(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }

    /// The same buffer without stored positions (the note's depth-only path).
    pub fn without_positions(mut self) -> GBuffer {
        self.position = None;
        self
    }

    /// The `width` x `height` window whose top-left pixel is `(left, top)` (clamped to the
    /// buffer): a guard band ([`Camera::with_guard_band`]) cut back to the frame. View-space
    /// values are unchanged, as the guard band keeps every pixel's ray.
    pub fn crop(&self, left: u32, top: u32, width: u32, height: u32) -> GBuffer {
        let (left, top, width, height) = clamp_window(self.width, self.height, left, top, width, height);
        GBuffer {
            width,
            height,
            depth: crop_window(&self.depth, self.width, left, top, width, height),
            position: self
                .position
                .as_ref()
                .map(|p| crop_window(p, self.width, left, top, width, height)),
            normal: crop_window(&self.normal, self.width, left, top, width, height),
            albedo: crop_window(&self.albedo, self.width, left, top, width, height),
        }
    }

    /// View-space position of a covered pixel: stored, or unprojected from depth.
    #[inline]
    pub fn position_at(&self, camera: &Camera, x: u32, y: u32) -> Vec3 {
        let index = self.index(x, y);
        match &self.position {
            Some(positions) => positions[index],
            None => camera.unproject(x, y, self.depth[index]),
        }
    }

    /// Normals estimated from depth alone (for renderers that provide no normals): at each pixel
    /// the central difference is replaced by the one-sided difference with the smaller depth
    /// jump on each axis, so silhouettes do not bend the normal of the nearer surface.
    pub fn normals_from_depth(&self, camera: &Camera) -> Vec<Vec3> {
        let (w, h) = (self.width, self.height);
        let mut out = vec![Vec3::ZERO; self.len()];
        for y in 0..h {
            for x in 0..w {
                let i = self.index(x, y);
                if !self.is_covered(i) {
                    continue;
                }
                let p = self.position_at(camera, x, y);
                let pick = |a: Option<(u32, u32)>, b: Option<(u32, u32)>, sign_a: f32| {
                    let da = a
                        .filter(|&(ax, ay)| self.is_covered(self.index(ax, ay)))
                        .map(|(ax, ay)| self.position_at(camera, ax, ay) - p);
                    let db = b
                        .filter(|&(bx, by)| self.is_covered(self.index(bx, by)))
                        .map(|(bx, by)| p - self.position_at(camera, bx, by));
                    match (da, db) {
                        (Some(da), Some(db)) => {
                            if da.z.abs() <= db.z.abs() {
                                Some(da * sign_a)
                            } else {
                                Some(db * sign_a)
                            }
                        }
                        (Some(d), None) | (None, Some(d)) => Some(d * sign_a),
                        (None, None) => None,
                    }
                };
                let right = if x + 1 < w { Some((x + 1, y)) } else { None };
                let left = if x > 0 { Some((x - 1, y)) } else { None };
                let down = if y + 1 < h { Some((x, y + 1)) } else { None };
                let up = if y > 0 { Some((x, y - 1)) } else { None };
                let dx = pick(right, left, 1.0);
                // Rows grow downwards, so "up" in view space is the previous row.
                let dy = pick(up, down, 1.0);
                let toward_camera = if camera.is_perspective() {
                    (-p).normalize_or_zero()
                } else {
                    Vec3::Z
                };
                let n = match (dx, dy) {
                    (Some(dx), Some(dy)) => dx.cross(dy).normalize_or_zero(),
                    _ => toward_camera,
                };
                out[i] = if n.dot(toward_camera) < 0.0 { -n } else { n };
            }
        }
        out
    }
}

/// The least cosine between a G-buffer normal that is interpolated or estimated (mesh vertex
/// normals, volume gradients, another renderer's normals) and the direction to the eye: about
/// 87 degrees. Such a normal can face away from the eye at a silhouette although its surface
/// faces it (a smooth normal over coarse facets); every estimator assumes a normal that faces
/// the eye, and the old remedy, negating it, turned it into the surface (black pixels along
/// the silhouettes of smooth meshes). Small, so that the tangent plane of a convex silhouette
/// stays above the surface's own samples.
pub const MIN_EYE_COS: f32 = 0.05;

/// `normal` turned to face the eye as a G-buffer holds it, for a surface seen along the unit
/// `ray` (from the eye) whose geometric normal is `geometric` (either sign, any length): first
/// onto the eye's side of that surface (a back face, or a mesh wound inside out, has its normal
/// negated), then [`bend_to_eye`]. A zero `geometric` takes the eye's side of `normal` itself.
/// The CPU ray caster, the mesh G-buffer shader (`gbuffer_mesh.wgsl`) and `ssrao ao` call it.
pub fn face_eye(normal: Vec3, geometric: Vec3, ray: Vec3) -> Vec3 {
    let reference = if geometric == Vec3::ZERO { -ray } else { geometric };
    let eye_side = if reference.dot(ray) > 0.0 {
        -reference
    } else {
        reference
    };
    let oriented = if normal.dot(eye_side) < 0.0 { -normal } else { normal };
    bend_to_eye(oriented, ray)
}

/// `normal` (unit, on the eye's side of its surface) seen along the unit `ray`, turned towards
/// the eye where its cosine with the direction to the eye is less than [`MIN_EYE_COS`], to that
/// cosine: the smallest turn, in the plane of the normal and the ray, so a silhouette keeps its
/// outward direction. The ray's opposite where the normal has no other direction.
pub fn bend_to_eye(normal: Vec3, ray: Vec3) -> Vec3 {
    let away = normal.dot(ray);
    if away <= -MIN_EYE_COS {
        return normal;
    }
    match (normal - ray * away).try_normalize() {
        Some(across) => across * (1.0 - MIN_EYE_COS * MIN_EYE_COS).sqrt() - ray * MIN_EYE_COS,
        None => -ray,
    }
}

/// `(left, top, width, height)` of a window clamped to an `image_width` x `image_height` image.
pub(crate) fn clamp_window(
    image_width: u32,
    image_height: u32,
    left: u32,
    top: u32,
    width: u32,
    height: u32,
) -> (u32, u32, u32, u32) {
    let left = left.min(image_width);
    let top = top.min(image_height);
    (left, top, width.min(image_width - left), height.min(image_height - top))
}

/// The `width` x `height` window at `(left, top)` of a row-major image `stride` pixels wide (the
/// window must lie inside the image): how guard-banded buffers of any pixel type are cut back.
pub fn crop_window<T: Copy>(data: &[T], stride: u32, left: u32, top: u32, width: u32, height: u32) -> Vec<T> {
    let mut out = Vec::with_capacity(width as usize * height as usize);
    for y in top..top + height {
        let start = y as usize * stride as usize + left as usize;
        out.extend_from_slice(&data[start..start + width as usize]);
    }
    out
}

/// Linear depth (`INFINITY` for background) of a `width`-wide row-major image smoothed by a
/// bilateral filter: a Gaussian of `radius_px / 2` pixels over a `2 radius_px + 1` window,
/// weighted by a Gaussian of the depth difference with a width of `relative_sigma` times the
/// pixel's depth, so that noise is averaged out while silhouettes (depth jumps of several
/// percent) stay sharp. Background stays background and does not blend in. For the noisy depth
/// of depth cameras, whose noise the march would take for occluders rising above the tangent
/// plane (`ssrao ao --depth-denoise`).
pub fn denoise_depth(depth: &[f32], width: u32, radius_px: u32, relative_sigma: f32) -> Vec<f32> {
    let width = width as usize;
    if width == 0 || radius_px == 0 {
        return depth.to_vec();
    }
    let height = depth.len() / width;
    let radius = radius_px as i64;
    let spatial = -0.5 / (0.5 * radius_px as f32).powi(2);
    let mut out = depth.to_vec();
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, smoothed) in row.iter_mut().enumerate() {
            let centre = depth[y * width + x];
            if !centre.is_finite() {
                continue;
            }
            let range = -0.5 / (relative_sigma * centre).powi(2);
            let (mut sum, mut weights) = (0.0f64, 0.0f64);
            for dy in -radius..=radius {
                let qy = y as i64 + dy;
                if qy < 0 || qy >= height as i64 {
                    continue;
                }
                for dx in -radius..=radius {
                    let qx = x as i64 + dx;
                    if qx < 0 || qx >= width as i64 {
                        continue;
                    }
                    let q = depth[qy as usize * width + qx as usize];
                    if !q.is_finite() {
                        continue;
                    }
                    let difference = q - centre;
                    let weight = (spatial * (dx * dx + dy * dy) as f32 + range * difference * difference).exp() as f64;
                    sum += weight * q as f64;
                    weights += weight;
                }
            }
            *smoothed = (sum / weights) as f32;
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye_cos(normal: Vec3, ray: Vec3) -> f32 {
        -normal.dot(ray)
    }

    #[test]
    fn denoising_keeps_a_ramp_and_a_step_and_smooths_noise() {
        // A ramp in x (a tilted plane) with a step of 10% at x = 10, and background at x = 15.
        let (width, height) = (20u32, 9u32);
        let clean: Vec<f32> = (0..width * height)
            .map(|i| {
                let x = (i % width) as f32;
                if x >= 15.0 {
                    f32::INFINITY
                } else {
                    4.0 + 0.01 * x + if x >= 10.0 { 0.4 } else { 0.0 }
                }
            })
            .collect();
        let smoothed = denoise_depth(&clean, width, 3, 0.01);
        for (i, (&a, &b)) in clean.iter().zip(&smoothed).enumerate() {
            let x = i as u32 % width;
            if !a.is_finite() {
                assert!(b.is_infinite(), "background at {i} became {b}");
            } else if (3..7).contains(&x) {
                // Away from the step and the edges the ramp is kept (the window is symmetric).
                assert!((a - b).abs() < 1e-5, "ramp at {i}: {a} -> {b}");
            } else {
                // The step is 10% of the depth, ten range widths: nothing crosses it.
                assert!((a - b).abs() < 0.02, "step side at {i}: {a} -> {b}");
            }
        }
        // Alternating noise of 0.1% on a flat depth is mostly averaged out.
        let noisy: Vec<f32> = (0..width * height)
            .map(|i| {
                4.0 + if (i % width + i / width) % 2 == 0 {
                    0.004
                } else {
                    -0.004
                }
            })
            .collect();
        let smoothed = denoise_depth(&noisy, width, 3, 0.01);
        let centre = smoothed[(4 * width + 10) as usize];
        assert!((centre - 4.0).abs() < 0.0005, "noise left: {centre}");
    }

    #[test]
    fn a_normal_facing_the_eye_is_kept() {
        let ray = Vec3::new(0.3, -0.2, -1.0).normalize();
        let normal = Vec3::new(0.2, 0.5, 0.8).normalize();
        assert!(eye_cos(normal, ray) > MIN_EYE_COS);
        assert_eq!(face_eye(normal, normal, ray), normal);
        assert_eq!(face_eye(normal, -normal * 3.0, ray), normal);
        assert_eq!(face_eye(normal, Vec3::ZERO, ray), normal);
    }

    #[test]
    fn a_back_face_normal_is_negated() {
        let ray = Vec3::NEG_Z;
        let outward = Vec3::new(0.0, 0.6, 0.8);
        // A face wound inside out: its normal and its geometric normal both point away.
        assert_eq!(face_eye(-outward, -outward, ray), outward);
        // No geometry known: the normal's own side of the eye decides.
        assert_eq!(face_eye(-outward, Vec3::ZERO, ray), outward);
    }

    /// At a silhouette of a smooth mesh the interpolated normal faces a little away from the eye
    /// while the facet faces it: the normal is bent, keeping its outward direction, not negated
    /// into the surface (the black silhouette pixels of coarse smooth meshes).
    #[test]
    fn a_silhouette_normal_is_bent_not_negated() {
        let ray = Vec3::NEG_Z;
        let facet = Vec3::new(0.0, 0.97, 0.25);
        for away in [0.0f32, 0.02, 0.1, 0.3, 0.9] {
            let interpolated = Vec3::new(0.0, (1.0 - away * away).sqrt(), -away);
            let n = face_eye(interpolated, facet, ray);
            assert!((n.length() - 1.0).abs() < 1e-6, "away {away}: not unit: {n}");
            let cos = eye_cos(n, ray);
            assert!(
                (cos - MIN_EYE_COS).abs() < 1e-6,
                "away {away}: eye cosine {cos}, expected {MIN_EYE_COS}"
            );
            assert!(n.y > 0.99, "away {away}: lost its outward direction: {n}");
            assert_eq!(n.x, 0.0, "away {away}: left the plane of the normal and the ray: {n}");
        }
        // A normal facing exactly away has no direction left but the eye's.
        assert_eq!(bend_to_eye(Vec3::Z * -1.0, ray), Vec3::Z);
    }
}
