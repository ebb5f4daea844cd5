//! The shared builder of the mesh loaders: options, smooth normals with a crease angle,
//! triangulation of polygons, index checks, and the scene a file's meshes make.

use crate::load::common::framing_direction;
use crate::load::LoadError;
use crate::{AlphaMask, ColorTexture, Mesh, Scene, ViewHint};
use glam::{DVec3, Vec3};
use std::path::Path;

/// Options of the mesh loaders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Faces meeting at more than this angle (degrees) keep separate normals; 0 gives flat
    /// shading, 180 smooths everything.
    pub crease_angle_deg: f32,
    /// Recompute normals even when the file has them.
    pub recompute_normals: bool,
    /// Colour of meshes whose file gives none.
    pub color: [f32; 3],
    /// Radius of the spheres a point cloud is shown as, where the file gives none (a PLY file
    /// without faces, an `.xyz` list of bare coordinates); `None`: half the median spacing.
    pub point_radius: Option<f32>,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            crease_angle_deg: 60.0,
            recompute_normals: false,
            color: [0.8, 0.8, 0.8],
            point_radius: None,
        }
    }
}

/// Angle-weighted vertex normals (Thurmer & Wuthrich 1998) with a crease angle: each triangle
/// corner averages the normals of the triangles around its vertex that lie within the crease
/// angle of its own face, weighted by their corner angles. Corners are unshared afterwards, so
/// creases stay sharp. Degenerate triangles are dropped.
pub fn smooth_normals(positions: &[Vec3], triangles: &[[u32; 3]], crease_angle_deg: f32, color: [f32; 3]) -> Mesh {
    smooth_normals_with_colors(positions, &[], &[], triangles, crease_angle_deg, color)
}

/// The most triangles round a vertex whose corners there are smoothed: the corners of a vertex
/// with more keep their triangles' normals. The crease test compares each corner with every
/// other round the vertex, so a vertex of valence k costs k^2: 61,000 triangles fanned round one
/// corner of a 90 KB file took seconds. Smooth meshes stay far below it (a UV sphere of 512
/// segments has 512 at its poles).
const MAX_SMOOTHED_VALENCE: usize = 512;

/// [`smooth_normals`] of a mesh with per-vertex colours and texture coordinates
/// (`vertex_colors`, `vertex_uvs`: each empty or one per position), carried to the unshared
/// corners.
fn smooth_normals_with_colors(
    positions: &[Vec3],
    vertex_colors: &[[f32; 3]],
    vertex_uvs: &[glam::Vec2],
    triangles: &[[u32; 3]],
    crease_angle_deg: f32,
    color: [f32; 3],
) -> Mesh {
    let cos_crease = crease_angle_deg.clamp(0.0, 180.0).to_radians().cos();
    let mut faces = Vec::with_capacity(triangles.len());
    for tri in triangles {
        // Face normals and corner angles in f64: in f32 the squared length of a cross product
        // (the fourth power of the edges) underflows for edges under 1e-10 and overflows above
        // 1e9, so the normals would depend on the file's units.
        let [a, b, c] = tri.map(|i| positions[i as usize].as_dvec3());
        let n = (b - a).cross(c - a);
        if n.length_squared() > 0.0 && n.is_finite() {
            faces.push((*tri, n.normalize().as_vec3()));
        }
    }
    let corner_angle =
        |p: Vec3, q: Vec3, r: Vec3| (q.as_dvec3() - p.as_dvec3()).angle_between(r.as_dvec3() - p.as_dvec3()) as f32;
    // Each vertex's incident faces and corner angles, in face order, as one array with an
    // offset per vertex (a vector per vertex is an allocation per vertex: slow for millions).
    let mut first_incident = vec![0u32; positions.len() + 1];
    for (tri, _) in &faces {
        for &v in tri {
            first_incident[v as usize + 1] += 1;
        }
    }
    for v in 0..positions.len() {
        first_incident[v + 1] += first_incident[v];
    }
    let mut filled = first_incident.clone();
    let mut incident = vec![(0u32, 0f32); faces.len() * 3];
    for (f, (tri, _)) in faces.iter().enumerate() {
        for k in 0..3 {
            let (p, q, r) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let angle = corner_angle(positions[p as usize], positions[q as usize], positions[r as usize]);
            let slot = &mut filled[p as usize];
            incident[*slot as usize] = (f as u32, if angle.is_finite() { angle } else { 0.0 });
            *slot += 1;
        }
    }
    let incident_to = |v: u32| &incident[first_incident[v as usize] as usize..first_incident[v as usize + 1] as usize];
    let mut mesh = Mesh {
        color,
        ..Default::default()
    };
    mesh.positions.reserve(faces.len() * 3);
    for (tri, face_normal) in &faces {
        let base = mesh.positions.len() as u32;
        for &v in tri {
            let mut sum = Vec3::ZERO;
            let around = incident_to(v);
            // The crease test is quadratic in a vertex's valence: past MAX_SMOOTHED_VALENCE
            // (a fan of thousands of triangles round one corner, as a malformed polygon makes)
            // the corner keeps its triangle's normal.
            if around.len() <= MAX_SMOOTHED_VALENCE {
                for &(g, weight) in around {
                    let other = faces[g as usize].1;
                    if other.dot(*face_normal) >= cos_crease - 1e-6 {
                        sum += other * weight;
                    }
                }
            }
            mesh.positions.push(positions[v as usize]);
            mesh.normals.push(sum.try_normalize().unwrap_or(*face_normal));
            if let Some(&c) = vertex_colors.get(v as usize) {
                mesh.colors.push(c);
            }
            if let Some(&uv) = vertex_uvs.get(v as usize) {
                mesh.uvs.push(uv);
            }
        }
        mesh.triangles.push([base, base + 1, base + 2]);
    }
    mesh
}

/// The triangles that can be seen: without those of zero area (which a polygon's fan
/// triangulation makes of repeated corners) and each place covered once (files that repeat a
/// face, by index or by position as in STL, would stack coplanar copies: z-fighting on the GPU,
/// and a degenerate, very deep BVH on the CPU).
fn visible_triangles(positions: &[Vec3], triangles: Vec<[u32; 3]>) -> Vec<[u32; 3]> {
    use std::hash::BuildHasher;
    let corners = |tri: &[u32; 3]| {
        let mut corners = tri.map(|i| positions[i as usize].to_array().map(f32::to_bits));
        corners.sort_unstable();
        corners
    };
    let mut triangles = triangles;
    triangles.retain(|tri| {
        // In f64: the squared area of a triangle of f32 corners neither underflows nor
        // overflows there, so a mesh modelled in metres at a micrometre scale (or in millimetres
        // at a kilometre one) keeps its triangles.
        let [a, b, c] = tri.map(|i| positions[i as usize].as_dvec3());
        let area = (b - a).cross(c - a);
        area.is_finite() && area.length_squared() > 0.0
    });
    // Copies found by sorting a 64-bit hash of each triangle's corners, then comparing the
    // corners within each run of equal hashes: sequential memory traffic, where a hash set of
    // millions of triangles misses the cache on every insert (40% of loading such a mesh).
    let hasher = foldhash::quality::FixedState::with_seed(0x55_5a_0a_0e);
    let mut keyed: Vec<(u64, u32)> = triangles
        .iter()
        .enumerate()
        .map(|(index, tri)| (hasher.hash_one(corners(tri)), index as u32))
        .collect();
    keyed.sort_unstable();
    let mut copy = vec![false; triangles.len()];
    for run in keyed.chunk_by(|a, b| a.0 == b.0).filter(|run| run.len() > 1) {
        // Sorted by corners, then file order: each triangle whose predecessor has its corners is
        // a copy, and the first in the file of each is kept (n log n even for a file of one
        // triangle repeated a million times).
        let mut members: Vec<([[u32; 3]; 3], u32)> = run
            .iter()
            .map(|&(_, index)| (corners(&triangles[index as usize]), index))
            .collect();
        members.sort_unstable();
        for pair in members.windows(2) {
            if pair[0].0 == pair[1].0 {
                copy[pair[1].1 as usize] = true;
            }
        }
    }
    let mut index = 0;
    triangles.retain(|_| {
        index += 1;
        !copy[index - 1]
    });
    triangles
}

/// A mesh from positions and triangles, with the file's normals when usable and its vertex
/// colours (`colors`: one per position, or empty).
pub(crate) fn build_mesh(
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    colors: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    color: [f32; 3],
    options: &MeshOptions,
) -> Mesh {
    build_textured_mesh(
        positions,
        normals,
        colors,
        triangles,
        color,
        Surface::default(),
        options,
    )
}

/// A mesh's texture coordinates (one per position) and the textures they index.
#[derive(Default)]
pub(crate) struct Surface {
    pub(crate) uvs: Vec<glam::Vec2>,
    pub(crate) mask: Option<std::sync::Arc<AlphaMask>>,
    pub(crate) texture: Option<std::sync::Arc<ColorTexture>>,
}

/// [`build_mesh`] of a mesh with textures at its texture coordinates (without usable ones, one
/// per position, the textures are dropped: the mesh is opaque and of its colour).
pub(crate) fn build_textured_mesh(
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    colors: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    color: [f32; 3],
    surface: Surface,
    options: &MeshOptions,
) -> Mesh {
    let triangles = visible_triangles(&positions, triangles);
    let colors = if colors.len() == positions.len() && colors.iter().flatten().all(|c| c.is_finite()) {
        colors
    } else {
        Vec::new()
    };
    let usable = (surface.mask.is_some() || surface.texture.is_some())
        && surface.uvs.len() == positions.len()
        && surface.uvs.iter().all(|uv| uv.is_finite());
    let surface = if usable { surface } else { Surface::default() };
    let uvs = surface.uvs;
    let mut mesh = match normals {
        Some(normals)
            if !options.recompute_normals
                && normals.len() == positions.len()
                && normals.iter().all(|n| n.is_finite() && n.length_squared() > 0.0) =>
        {
            Mesh {
                positions,
                normals: normals.into_iter().map(|n| n.normalize()).collect(),
                triangles,
                color,
                colors,
                uvs,
                mask: None,
                texture: None,
            }
        }
        _ => smooth_normals_with_colors(&positions, &colors, &uvs, &triangles, options.crease_angle_deg, color),
    };
    mesh.mask = surface.mask;
    mesh.texture = surface.texture;
    mesh
}

pub(crate) fn check_indices(path: &Path, triangles: &[[u32; 3]], vertex_count: usize) -> Result<(), LoadError> {
    if let Some(bad) = triangles.iter().flatten().find(|&&i| i as usize >= vertex_count) {
        return Err(LoadError::new(
            path,
            format!("face refers to vertex {bad}, but there are only {vertex_count} vertices"),
        ));
    }
    Ok(())
}

/// A scene of `meshes` named after `path`; `offset` is where its origin lies in the file's
/// coordinates ([`Scene::offset`]).
pub(crate) fn mesh_scene(path: &Path, meshes: Vec<Mesh>, offset: DVec3) -> Scene {
    let mut scene = Scene::new(
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    scene.meshes = meshes.into_iter().filter(|m| !m.triangles.is_empty()).collect();
    scene.view = ViewHint::Framing {
        direction: framing_direction(scene.bounds()),
        up: Vec3::Y,
    };
    scene.offset = offset;
    scene
}

/// Fan triangulation of a polygon.
fn fan(polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..polygon.len().saturating_sub(1) {
        out.push([polygon[0], polygon[k], polygon[k + 1]]);
    }
}

/// Triangles of a polygon of `positions`, in its winding: a fan when it is convex (every
/// triangle of the file's own quads and convex n-gons as before), ear clipping in its plane when
/// it is not, since a fan then covers its notches and holes (an L-shaped floor, a ring cut
/// open, as CAD and modelling programs export n-gons). A polygon no ear can be cut from
/// (self-intersecting, or too flat to have a plane) is fanned, and so is one whose ears take more
/// than [`EAR_TESTS_PER_CORNER_SQUARED`] `n²` corner tests to find.
pub(crate) fn triangulate_polygon(positions: &[Vec3], polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    // Ear clipping tests every corner against each candidate ear: cubic in the worst case, so
    // very large polygons are fanned and the tests are counted against a quadratic budget (a
    // fuzzed VTK polygon of thousands of corners took seconds before).
    const MAX_CLIPPED: usize = 1024;
    let n = polygon.len();
    // In f64, whatever the file's units (see `visible_triangles`).
    let at = |k: usize| {
        positions
            .get(polygon[k] as usize)
            .copied()
            .unwrap_or(Vec3::ZERO)
            .as_dvec3()
    };
    // Newell's normal: the polygon's area vector, robust for non-planar and concave polygons.
    let normal: DVec3 = (0..n).map(|k| at(k).cross(at((k + 1) % n))).sum();
    if n <= 3 || n > MAX_CLIPPED || !(normal.is_finite() && normal.length_squared() > 0.0) {
        return fan(polygon, out);
    }
    // 2D coordinates in the plane, counter-clockwise seen along `normal`.
    let (u, v) = normal.normalize().any_orthonormal_pair();
    let flat: Vec<[f64; 2]> = (0..n).map(|k| [at(k).dot(u), at(k).dot(v)]).collect();
    let cross = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let convex = (0..n).all(|k| cross(flat[k], flat[(k + 1) % n], flat[(k + 2) % n]) >= 0.0);
    if convex {
        return fan(polygon, out);
    }
    let mut left: Vec<usize> = (0..n).collect();
    let start = out.len();
    let mut tests_left = EAR_TESTS_PER_CORNER_SQUARED * n * n;
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (left[(i + m - 1) % m], left[i], left[(i + 1) % m]);
            if cross(flat[a], flat[b], flat[c]) <= 0.0 {
                return false;
            }
            // Out of budget: no ear, so the polygon is fanned.
            if tests_left < m {
                return false;
            }
            tests_left -= m;
            // No other corner inside or on the triangle (a shared position is not "other").
            left.iter().all(|&k| {
                k == a
                    || k == b
                    || k == c
                    || flat[k] == flat[a]
                    || flat[k] == flat[b]
                    || flat[k] == flat[c]
                    || cross(flat[a], flat[b], flat[k]) < 0.0
                    || cross(flat[b], flat[c], flat[k]) < 0.0
                    || cross(flat[c], flat[a], flat[k]) < 0.0
            })
        });
        let Some(i) = ear else {
            out.truncate(start);
            return fan(polygon, out);
        };
        let (a, b, c) = (left[(i + m - 1) % m], left[i], left[(i + 1) % m]);
        out.push([polygon[a], polygon[b], polygon[c]]);
        left.remove(i);
    }
    out.push([polygon[left[0]], polygon[left[1]], polygon[left[2]]]);
}

/// The corner tests ear clipping may spend on a polygon of `n` corners, per `n²`: a simple
/// polygon's ears are found in about `n²/2`, a few times that where reflex corners crowd.
const EAR_TESTS_PER_CORNER_SQUARED: usize = 8;

/// Text in UTF-16 (with its byte-order mark, as some Windows exporters write it) or UTF-8, where
/// bytes that are not UTF-8 (Latin-1 comments and names from old exporters) become U+FFFD: only
/// the ASCII keywords and numbers matter.
pub(crate) fn decode_text(bytes: &[u8]) -> String {
    let utf16 = |units: Vec<u16>| String::from_utf16_lossy(&units);
    match bytes {
        [0xFE, 0xFF, rest @ ..] => utf16(rest.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()),
        [0xFF, 0xFE, rest @ ..] => utf16(rest.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()),
        [0xEF, 0xBB, 0xBF, rest @ ..] => String::from_utf8_lossy(rest).into_owned(),
        _ => String::from_utf8_lossy(bytes).into_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mesh's triangles and smooth normals do not depend on its units: in f32 the squared
    /// area of a triangle 1e-11 across underflowed (every triangle dropped as degenerate) and
    /// that of one 1e11 across overflowed.
    #[test]
    fn triangles_and_normals_are_the_same_in_any_units() {
        // A bumpy 12 x 12 heightfield, 1 across, without normals.
        let side = 12u32;
        let positions: Vec<Vec3> = (0..side * side)
            .map(|k| {
                let (i, j) = (
                    (k % side) as f32 / (side - 1) as f32,
                    (k / side) as f32 / (side - 1) as f32,
                );
                Vec3::new(i, 0.1 * (7.0 * i).sin() * (5.0 * j).cos(), j)
            })
            .collect();
        let mut triangles = Vec::new();
        for j in 0..side - 1 {
            for i in 0..side - 1 {
                let k = j * side + i;
                triangles.push([k, k + side, k + 1]);
                triangles.push([k + 1, k + side, k + side + 1]);
            }
        }
        let build = |scale: f32| {
            let scaled = positions.iter().map(|&p| p * scale).collect();
            build_mesh(
                scaled,
                None,
                Vec::new(),
                triangles.clone(),
                [1.0; 3],
                &MeshOptions::default(),
            )
        };
        let unit = build(1.0);
        assert_eq!(unit.triangles.len(), triangles.len());
        for scale in [1e-14f32, 1e-11, 1e11, 1e14] {
            let mesh = build(scale);
            assert_eq!(mesh.triangles.len(), unit.triangles.len(), "scale {scale}");
            let worst = mesh
                .normals
                .iter()
                .zip(&unit.normals)
                .map(|(a, b)| (*a - *b).length())
                .fold(0.0, f32::max);
            assert!(worst < 1e-5, "scale {scale}: normals differ by {worst}");
        }
    }

    /// Found by the `volumes` fuzz target (a legacy VTK polygon of 61,475 corners, fanned): past
    /// `MAX_SMOOTHED_VALENCE` triangles round a vertex its corners keep their triangles' normals,
    /// and below it they are smoothed as before.
    #[test]
    fn corners_round_a_vertex_of_huge_valence_keep_their_faces_normals() {
        for (segments, smoothed) in [(64u32, true), (20_000, false)] {
            // A cone: apex 0 over a ring, its sides 10 degrees apart at most.
            let mut positions = vec![Vec3::new(0.0, 1.0, 0.0)];
            positions.extend((0..segments).map(|k| {
                let angle = k as f32 / segments as f32 * std::f32::consts::TAU;
                Vec3::new(angle.cos(), 0.0, angle.sin())
            }));
            let triangles: Vec<[u32; 3]> = (0..segments).map(|k| [0, (k + 1) % segments + 1, k + 1]).collect();
            let mesh = smooth_normals(&positions, &triangles, 60.0, [1.0; 3]);
            let (apex_normal, face_normal) = {
                let [a, b, c] = mesh.triangles[0].map(|i| i as usize);
                let face = (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
                (mesh.normals[a], face.normalize())
            };
            let differs = (apex_normal - face_normal).length() > 1e-3;
            assert_eq!(
                differs, smoothed,
                "{segments} segments: {apex_normal} vs face {face_normal}"
            );
        }
    }

    /// Each place is covered once whatever the indices or the corners' order, the first copy in
    /// file order is kept, and triangles of zero area go.
    #[test]
    fn copies_of_a_triangle_are_dropped_by_position_keeping_the_first() {
        let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        // The same four corners again under other indices (as an STL file repeats them).
        let positions: Vec<Vec3> = square.iter().chain(square.iter()).copied().collect();
        let triangles = vec![
            [0, 1, 2],
            [0, 0, 1], // zero area
            [6, 4, 5], // [0 1 2] rotated, other indices
            [0, 2, 3],
            [5, 4, 6], // [0 1 2] reversed
            [7, 4, 6], // [0 2 3]
            [4, 5, 7], // new: [0 1 3]
        ];
        assert_eq!(
            visible_triangles(&positions, triangles),
            vec![[0, 1, 2], [0, 2, 3], [4, 5, 7]]
        );
        // One triangle repeated many times (in both windings) is drawn once, the first kept.
        let repeated: Vec<[u32; 3]> = (0..50_000)
            .map(|k| if k % 2 == 0 { [1, 2, 3] } else { [3, 2, 1] })
            .collect();
        assert_eq!(visible_triangles(&positions, repeated), vec![[1, 2, 3]]);
    }

    /// The area of triangles over `positions`, in the xy plane.
    fn area(positions: &[Vec3], triangles: &[[u32; 3]]) -> f64 {
        triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Found by the `volumes` fuzz target: a VTK polygon of thousands of corners took seconds to
    /// ear-clip (cubic in the worst case). A comb of 1,000 corners (250 teeth, a reflex corner
    /// between each two) is still clipped inside its outline within the budget; past
    /// `MAX_CLIPPED` corners (1,200 here) a polygon is fanned.
    #[test]
    fn large_concave_polygons_are_clipped_within_a_quadratic_budget() {
        // Teeth 1 wide and 3 tall, 1 apart, on a spine 1 tall: counter-clockwise from the
        // bottom left, along the bottom, then back over the teeth.
        let comb = |teeth: usize| -> Vec<Vec3> {
            let right = 2.0 * teeth as f32 - 1.0;
            let mut points = vec![Vec3::ZERO, Vec3::new(right, 0.0, 0.0)];
            for t in (0..teeth).rev() {
                let x = 2.0 * t as f32;
                points.extend([Vec3::new(x + 1.0, 3.0, 0.0), Vec3::new(x, 3.0, 0.0)]);
                if t > 0 {
                    points.extend([Vec3::new(x, 1.0, 0.0), Vec3::new(x - 1.0, 1.0, 0.0)]);
                }
            }
            points
        };
        // Three for each tooth and one for each gap.
        let outline_area = |teeth: usize| (4 * teeth - 1) as f64;
        let points = comb(250);
        let polygon: Vec<u32> = (0..points.len() as u32).collect();
        let mut triangles = Vec::new();
        triangulate_polygon(&points, &polygon, &mut triangles);
        assert_eq!(triangles.len(), points.len() - 2);
        let (clipped, outline) = (area(&points, &triangles), outline_area(250));
        assert!((clipped - outline).abs() < 1e-6 * outline, "{clipped} vs {outline}");
        // A fan from the first corner sweeps across the notches: more area than the outline.
        let points = comb(300);
        let polygon: Vec<u32> = (0..points.len() as u32).collect();
        let mut triangles = Vec::new();
        triangulate_polygon(&points, &polygon, &mut triangles);
        assert_eq!(triangles.len(), points.len() - 2);
        assert!(area(&points, &triangles) > 1.01 * outline_area(300));
    }
}
