//! Triangle meshes: OBJ (tobj, MTL diffuse colours), PLY (ply-rs-bw), STL (stl_io), OFF, glTF/GLB
//! (gltf, node transforms applied). Polygons are triangulated as fans; files without normals get
//! angle-weighted smooth normals that respect a crease angle.

use super::LoadError;
use crate::{AlphaMask, ColorTexture, Mesh, Scene, ViewHint};
use glam::{DVec3, Mat4, Vec3};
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
            for &(g, weight) in incident_to(v) {
                let other = faces[g as usize].1;
                if other.dot(*face_normal) >= cos_crease - 1e-6 {
                    sum += other * weight;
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
pub(super) fn build_mesh(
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
pub(super) struct Surface {
    uvs: Vec<glam::Vec2>,
    mask: Option<std::sync::Arc<AlphaMask>>,
    texture: Option<std::sync::Arc<ColorTexture>>,
}

/// [`build_mesh`] of a mesh with textures at its texture coordinates (without usable ones, one
/// per position, the textures are dropped: the mesh is opaque and of its colour).
pub(super) fn build_textured_mesh(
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

/// An sRGB colour of `full_scale` (255 for 8 bits, 1 for fractions; as PLY, OFF and OBJ files
/// store them) in linear RGB.
pub(super) fn srgb_to_linear(rgb: [f32; 3], full_scale: f32) -> [f32; 3] {
    rgb.map(|c| ssrao_core::shading::srgb_to_linear(c / full_scale))
}

pub(super) fn check_indices(path: &Path, triangles: &[[u32; 3]], vertex_count: usize) -> Result<(), LoadError> {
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
pub(super) fn mesh_scene(path: &Path, meshes: Vec<Mesh>, offset: DVec3) -> Scene {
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

/// Where a mesh is first seen from: in front (+z), a little above and to the right; but a flat
/// mesh (one side under a quarter of the next shortest: a terrain, a floor plan, a plate, a
/// facade) from the side of its thin axis, since along its plane it would be seen edge-on.
pub(super) fn framing_direction(bounds: Option<(Vec3, Vec3)>) -> Vec3 {
    const FRONT: Vec3 = Vec3::new(0.3, 0.35, 1.0);
    let Some((min, max)) = bounds else {
        return FRONT;
    };
    let extent = (max - min).to_array();
    let thin = (0..3).min_by(|&a, &b| extent[a].total_cmp(&extent[b])).unwrap_or(2);
    let next = (0..3)
        .filter(|&a| a != thin)
        .map(|a| extent[a])
        .fold(f32::INFINITY, f32::min);
    if extent[thin] >= 0.25 * next || !next.is_finite() {
        return FRONT;
    }
    match thin {
        // A y-up terrain or floor: an aerial view, 40 degrees above it.
        1 => Vec3::new(0.3, 1.0, 1.0),
        // A facade in the yz plane: from +x.
        0 => Vec3::new(1.0, 0.35, 0.3),
        // Flat in z (a plate, or a z-up terrain): the front view already faces it.
        _ => FRONT,
    }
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
/// (self-intersecting, or too flat to have a plane) is fanned.
pub(super) fn triangulate_polygon(positions: &[Vec3], polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    // Ear clipping is quadratic: very large polygons are fanned.
    const MAX_CLIPPED: usize = 4096;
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
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (left[(i + m - 1) % m], left[i], left[(i + 1) % m]);
            if cross(flat[a], flat[b], flat[c]) <= 0.0 {
                return false;
            }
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

/// Text in UTF-16 (with its byte-order mark, as some Windows exporters write it) or UTF-8, where
/// bytes that are not UTF-8 (Latin-1 comments and names from old exporters) become U+FFFD: only
/// the ASCII keywords and numbers matter.
fn decode_text(bytes: &[u8]) -> String {
    let utf16 = |units: Vec<u16>| String::from_utf16_lossy(&units);
    match bytes {
        [0xFE, 0xFF, rest @ ..] => utf16(rest.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()),
        [0xFF, 0xFE, rest @ ..] => utf16(rest.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()),
        [0xEF, 0xBB, 0xBF, rest @ ..] => String::from_utf8_lossy(rest).into_owned(),
        _ => String::from_utf8_lossy(bytes).into_owned(),
    }
}

/// OBJ through tobj, from bytes (so `.obj.gz` works too), materials from the `mtllib` files
/// beside it.
pub(super) fn load_obj(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    // Polygons are triangulated here (`triangulate_polygon`): tobj fans them.
    let load_options = tobj::LoadOptions {
        triangulate: false,
        single_index: true,
        ..Default::default()
    };
    // tobj rejects a `usemtl` without a name; it selects no material, so the line is dropped.
    let mut text = decode_text(bytes);
    if text.lines().any(|line| line.trim() == "usemtl") {
        text = text
            .lines()
            .filter(|line| line.trim() != "usemtl")
            .flat_map(|line| [line, "\n"])
            .collect();
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let parse = |text: &str| {
        tobj::load_obj_buf(&mut text.as_bytes(), &load_options, |mtl| {
            tobj::load_mtl(base.join(mtl))
        })
    };
    let (models, materials) = match parse(&text) {
        // tobj indexes the colours by vertex, so a file where only some `v` lines have one (files
        // joined together) fails; those without one take the mesh colour instead.
        Err(tobj::LoadError::FaceColorOutOfBounds) => parse(&with_every_vertex_colored(&text, options.color)),
        parsed => parsed,
    }
    .map_err(|e| LoadError::new(path, format!("OBJ: {e}")))?;
    // A missing or broken MTL file is not fatal: the meshes get the default colour.
    let materials = materials.unwrap_or_default();
    // tobj reads f64 (its `use_f64` feature), so files far from the origin are recentred before
    // their coordinates become f32.
    let point = |p: &[f64]| DVec3::new(p[0], p[1], p[2]);
    let offset = super::far_offset(models.iter().flat_map(|m| m.mesh.positions.chunks_exact(3).map(point)));
    let has_faces = models.iter().any(|model| !model.mesh.indices.is_empty());
    let mut textures = super::textures::TextureCache::default();
    // Texture names are relative to the MTL file, which is relative to the OBJ file; the MTL
    // files of one OBJ are in its folder in practice. A `map_Kd` is the colour (Kd aside, as
    // Blender reads it) and, with alpha, the cut-out mask unless a `map_d` gives one.
    // Each material's `map_d` and `map_Kd` files, found once (a file of thousands of groups
    // shares a few materials).
    let maps: Vec<(Option<std::path::PathBuf>, Option<std::path::PathBuf>)> = materials
        .iter()
        .map(|material| {
            let path = |name: &Option<String>| name.as_deref().and_then(|n| super::textures::texture_path(base, n));
            (path(&material.dissolve_texture), path(&material.diffuse_texture))
        })
        .collect();
    // The material of a model that has texture coordinates.
    let textured_material = |m: &tobj::Mesh| {
        m.material_id
            .filter(|&i| i < maps.len() && m.texcoords.len() == m.positions.len() / 3 * 2)
    };
    let surface_of = |textures: &super::textures::TextureCache, material: usize| {
        let (map_d, map_kd) = &maps[material];
        let mask = match map_d {
            Some(map_d) => textures.mask_file(map_d, true),
            None => map_kd.as_ref().and_then(|map_kd| textures.mask_file(map_kd, false)),
        };
        let texture = map_kd.as_ref().and_then(|map_kd| textures.color_file(map_kd));
        (mask, texture)
    };
    // The textures of the materials that textured models use, decoded in parallel first.
    {
        use super::textures::{ImageJob, ImageSource, MaskRule};
        let mut jobs = Vec::new();
        for material in models.iter().filter_map(|model| textured_material(&model.mesh)) {
            let (map_d, map_kd) = maps[material].clone();
            let kd_masks = if map_d.is_none() {
                vec![MaskRule::File { luminance: false }]
            } else {
                Vec::new()
            };
            if let Some(map_d) = map_d {
                let masks = vec![MaskRule::File { luminance: true }];
                ImageJob {
                    source: ImageSource::File(map_d),
                    color: false,
                    masks,
                }
                .merge_into(&mut jobs);
            }
            if let Some(map_kd) = map_kd {
                ImageJob {
                    source: ImageSource::File(map_kd),
                    color: true,
                    masks: kd_masks,
                }
                .merge_into(&mut jobs);
            }
        }
        textures.prefetch(jobs, &[], base);
    }
    let mut meshes = Vec::new();
    for model in models {
        let m = &model.mesh;
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|p| (point(p) - offset).as_vec3())
            .collect();
        let normals = (!m.normals.is_empty()).then(|| m.normals.chunks_exact(3).map(|n| point(n).as_vec3()).collect());
        // `face_arities` is empty when every face is a triangle.
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(m.indices.len() / 3);
        if m.face_arities.is_empty() {
            triangles.extend(m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
        } else {
            let mut next = 0usize;
            for &arity in &m.face_arities {
                let Some(polygon) = m.indices.get(next..next + arity as usize) else {
                    return Err(LoadError::new(path, "OBJ: a face has fewer indices than its corners"));
                };
                next += arity as usize;
                triangulate_polygon(&positions, polygon, &mut triangles);
            }
        }
        check_indices(path, &triangles, positions.len())?;
        let color = m
            .material_id
            .and_then(|i| materials.get(i))
            .and_then(|mat| mat.diffuse)
            .map(|diffuse| diffuse.map(|c| c as f32))
            .unwrap_or(options.color);
        // `v x y z r g b`, as MeshLab and scanners write it.
        let colors = m
            .vertex_color
            .chunks_exact(3)
            .map(|c| srgb_to_linear([c[0] as f32, c[1] as f32, c[2] as f32], 1.0))
            .collect();
        // OBJ's v runs up the image; textures take it down.
        let (mask, texture) = textured_material(m)
            .map(|material| surface_of(&textures, material))
            .unwrap_or_default();
        let surface = Surface {
            uvs: m
                .texcoords
                .chunks_exact(2)
                .map(|t| glam::Vec2::new(t[0] as f32, 1.0 - t[1] as f32))
                .collect(),
            mask,
            texture,
        };
        // A textured OBJ material is the texture's colour (Kd is often a placeholder).
        let color = if surface.texture.is_some() { [1.0; 3] } else { color };
        meshes.push(build_textured_mesh(
            positions, normals, colors, triangles, color, surface, options,
        ));
    }
    if !has_faces {
        // No faces (tobj keeps no model then): `v` lines alone are a point cloud.
        return obj_points(path, &text, options);
    }
    Ok(mesh_scene(path, meshes, offset))
}

/// The `v x y z [r g b]` lines of an OBJ file without faces, as a point cloud; a line that does
/// not parse is an error naming it.
fn obj_points(path: &Path, text: &str, options: &MeshOptions) -> Result<Scene, LoadError> {
    let (mut positions, mut colors) = (Vec::new(), Vec::new());
    for (number, line) in text.lines().enumerate() {
        let mut fields = line.split_whitespace();
        if fields.next() != Some("v") {
            continue;
        }
        let values: Vec<f64> = fields
            .map(|f| f.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect::<Option<_>>()
            .filter(|v: &Vec<f64>| v.len() >= 3)
            .ok_or_else(|| LoadError::at_line(path, number + 1, format!("OBJ: '{}' is not a vertex", line.trim())))?;
        positions.push(DVec3::new(values[0], values[1], values[2]));
        if values.len() >= 6 {
            colors.push(srgb_to_linear(
                [values[3] as f32, values[4] as f32, values[5] as f32],
                1.0,
            ));
        }
    }
    if positions.is_empty() {
        return Err(LoadError::new(path, "the file holds no geometry"));
    }
    let colors = if colors.len() == positions.len() {
        colors
    } else {
        Vec::new()
    };
    super::points::point_scene(path, &positions, None, colors, options.point_radius, options.color)
}

/// `text` with `color` (linear RGB) appended to the `v` lines that have no colour, in the file's
/// sRGB; a `v x y z w` line becomes `v x/w y/w z/w r g b`, as tobj reads it.
fn with_every_vertex_colored(text: &str, color: [f32; 3]) -> String {
    let srgb = color.map(ssrao_core::shading::linear_to_srgb);
    let mut out = String::with_capacity(text.len() + text.len() / 4);
    for line in text.lines() {
        let mut words = line.split_whitespace();
        let values = (words.next() == Some("v"))
            .then(|| words.map(str::parse::<f32>).collect::<Result<Vec<_>, _>>().ok())
            .flatten();
        // w = 0 stays as it is, for tobj to reject.
        let position = match values.as_deref() {
            Some(&[x, y, z]) => Some([x, y, z]),
            Some(&[x, y, z, w]) if w != 0.0 => Some([x / w, y / w, z / w]),
            _ => None,
        };
        match position {
            Some(p) => out.push_str(&format!(
                "v {} {} {} {} {} {}",
                p[0], p[1], p[2], srgb[0], srgb[1], srgb[2]
            )),
            None => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

/// The solids of an STL file, each as stl_io reads it: a binary file whole (recognised by its
/// size, 84 bytes + 50 per triangle, as one may start with `solid` too); an ASCII file split at
/// its `solid` lines (stl_io reads only the first of several), each first line rewritten as
/// `solid ascii` (stl_io takes neither `solid` then a tab nor a bare `solid` for ASCII).
fn stl_solids(bytes: &[u8]) -> Vec<std::borrow::Cow<'_, [u8]>> {
    let binary_size = bytes
        .get(80..84)
        .map(|n| 84 + 50 * u32::from_le_bytes([n[0], n[1], n[2], n[3]]) as u64);
    if !bytes.starts_with(b"solid") || binary_size == Some(bytes.len() as u64) {
        return vec![std::borrow::Cow::Borrowed(bytes)];
    }
    let mut starts = Vec::new();
    let mut line_start = 0;
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        if line.trim_ascii_start().starts_with(b"solid") {
            starts.push(line_start);
        }
        line_start += line.len();
    }
    starts.push(bytes.len());
    starts
        .windows(2)
        .map(|range| {
            let solid = &bytes[range[0]..range[1]];
            let first_line_end = solid.iter().position(|&b| b == b'\n').unwrap_or(solid.len());
            let mut out = b"solid ascii".to_vec();
            out.extend_from_slice(&solid[first_line_end..]);
            std::borrow::Cow::Owned(out)
        })
        .collect()
}

pub(super) fn load_stl(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for solid in stl_solids(bytes) {
        let stl = stl_io::read_stl(&mut std::io::Cursor::new(&solid[..]))
            .map_err(|e| LoadError::new(path, format!("STL: {e}")))?;
        let base = positions.len() as u32;
        positions.extend(stl.vertices.iter().map(|v| Vec3::from(v.0)));
        triangles.extend(stl.faces.iter().map(|f| f.vertices.map(|i| base + i as u32)));
    }
    check_indices(path, &triangles, positions.len())?;
    Ok(mesh_scene(
        path,
        vec![build_mesh(
            positions,
            None,
            Vec::new(),
            triangles,
            options.color,
            options,
        )],
        DVec3::ZERO,
    ))
}

/// A PLY header with every line that is not a header keyword turned into a comment, as
/// tolerant readers treat it (Blender 2.4 wrote the source file's name on a line of its own).
/// The body, ASCII or binary, is untouched.
fn ply_with_clean_header(bytes: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    const KEYWORDS: [&str; 7] = [
        "ply",
        "format",
        "comment",
        "obj_info",
        "element",
        "property",
        "end_header",
    ];
    let Some(end) = bytes.windows(10).position(|w| w == b"end_header") else {
        return std::borrow::Cow::Borrowed(bytes);
    };
    let header = String::from_utf8_lossy(&bytes[..end]);
    let stray = |line: &str| {
        let keyword = line.split_whitespace().next().unwrap_or("");
        !keyword.is_empty() && !KEYWORDS.contains(&keyword)
    };
    if !header.lines().any(stray) {
        return std::borrow::Cow::Borrowed(bytes);
    }
    let mut out = Vec::with_capacity(bytes.len() + 64);
    for line in header.lines() {
        if stray(line) {
            out.extend_from_slice(b"comment ");
        }
        out.extend_from_slice(line.trim_end_matches('\r').as_bytes());
        out.push(b'\n');
    }
    out.extend_from_slice(&bytes[end..]);
    std::borrow::Cow::Owned(out)
}

/// A PLY vertex as the loader needs it, filled by the parser without a map per element (a
/// `DefaultElement` costs a hash map per vertex and face: seconds for a few million triangles).
#[derive(Default)]
struct PlyVertex {
    /// x, y, z (in f64: survey scans store doubles far from the origin), nx, ny, nz.
    values: [f64; 6],
    /// Which of `values` the vertex holds, one bit each.
    present: u8,
    /// red, green, blue, then diffuse_red, diffuse_green, diffuse_blue, each with the full scale
    /// of its type (255 for 8 bits, 65535 for 16, 1 for floats; 0: absent).
    channels: [(f32, f32); 6],
    /// The `radius` property of a point cloud's vertex.
    radius: Option<f64>,
    /// Texture coordinates (`s t`, `u v`, `texture_u texture_v` or `texture_s texture_t`), and
    /// which of the two the vertex holds, one bit each.
    uv: [f64; 2],
    uv_present: u8,
}

impl PlyVertex {
    fn set(&mut self, name: &str, value: f64, full_scale: f32) -> ply_rs_bw::ply::PropertyAccessResult {
        let slot = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "nx" => 3,
            "ny" => 4,
            "nz" => 5,
            "radius" => {
                self.radius = Some(value);
                return ply_rs_bw::ply::PropertyAccessResult::Set;
            }
            "s" | "u" | "texture_u" | "texture_s" | "t" | "v" | "texture_v" | "texture_t" => {
                let axis = usize::from(matches!(name, "t" | "v" | "texture_v" | "texture_t"));
                self.uv[axis] = value;
                self.uv_present |= 1 << axis;
                return ply_rs_bw::ply::PropertyAccessResult::Set;
            }
            _ => {
                let channel = match name {
                    "red" => 0,
                    "green" => 1,
                    "blue" => 2,
                    "diffuse_red" => 3,
                    "diffuse_green" => 4,
                    "diffuse_blue" => 5,
                    _ => return ply_rs_bw::ply::PropertyAccessResult::Ignored,
                };
                self.channels[channel] = (value as f32, full_scale);
                return ply_rs_bw::ply::PropertyAccessResult::Set;
            }
        };
        self.values[slot] = value;
        self.present |= 1 << slot;
        ply_rs_bw::ply::PropertyAccessResult::Set
    }

    /// The colour as linear RGB, from `red`.. or else `diffuse_red`..; the scale is the red
    /// channel's. 32-bit integer channels are no colour (as they have no agreed full scale).
    fn color(&self) -> Option<[f32; 3]> {
        let channel = |k: usize| {
            [self.channels[k], self.channels[k + 3]]
                .into_iter()
                .find(|c| c.1 != 0.0)
        };
        let (red, green, blue) = (channel(0), channel(1), channel(2));
        let ((r, scale), (g, _), (b, _)) = (red?, green?, blue?);
        Some(srgb_to_linear([r, g, b], scale))
    }
}

impl ply_rs_bw::ply::PropertyAccess for PlyVertex {
    fn new() -> Self {
        PlyVertex::default()
    }
    fn set_char(&mut self, name: &str, value: i8) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 255.0)
    }
    fn set_uchar(&mut self, name: &str, value: u8) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 255.0)
    }
    fn set_short(&mut self, name: &str, value: i16) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 65535.0)
    }
    fn set_ushort(&mut self, name: &str, value: u16) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 65535.0)
    }
    fn set_int(&mut self, name: &str, value: i32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 0.0)
    }
    fn set_uint(&mut self, name: &str, value: u32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 0.0)
    }
    fn set_float(&mut self, name: &str, value: f32) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value as f64, 1.0)
    }
    fn set_double(&mut self, name: &str, value: f64) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set(name, value, 1.0)
    }
}

/// A PLY face or triangle strip: its `vertex_indices` (or `vertex_index`) list, negative
/// indices as `u32::MAX` (a strip's restart; in a face, an index no mesh has).
#[derive(Default)]
struct PlyFace {
    indices: Vec<u32>,
    has_indices: bool,
}

impl PlyFace {
    fn is_index_list(name: &str) -> bool {
        name == "vertex_indices" || name == "vertex_index"
    }

    fn set_signed(&mut self, name: &str, values: impl Iterator<Item = i64>) -> ply_rs_bw::ply::PropertyAccessResult {
        if !PlyFace::is_index_list(name) {
            return ply_rs_bw::ply::PropertyAccessResult::Ignored;
        }
        self.indices.clear();
        self.indices
            .extend(values.map(|i| if i < 0 { u32::MAX } else { i.min(u32::MAX as i64) as u32 }));
        self.has_indices = true;
        ply_rs_bw::ply::PropertyAccessResult::Set
    }
}

impl ply_rs_bw::ply::PropertyAccess for PlyFace {
    fn new() -> Self {
        PlyFace::default()
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> ply_rs_bw::ply::BeginList<'_, u32> {
        if PlyFace::is_index_list(name) {
            self.has_indices = true;
            ply_rs_bw::ply::BeginList::Fill(&mut self.indices)
        } else {
            ply_rs_bw::ply::BeginList::UseSetter
        }
    }
    fn set_list_char(&mut self, name: &str, value: Vec<i8>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i64::from))
    }
    fn set_list_uchar(&mut self, name: &str, value: Vec<u8>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i64::from))
    }
    fn set_list_short(&mut self, name: &str, value: Vec<i16>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i64::from))
    }
    fn set_list_ushort(&mut self, name: &str, value: Vec<u16>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i64::from))
    }
    fn set_list_int(&mut self, name: &str, value: Vec<i32>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i64::from))
    }
    fn set_list_uint(&mut self, name: &str, value: Vec<u32>) -> ply_rs_bw::ply::PropertyAccessResult {
        self.set_signed(name, value.into_iter().map(i64::from))
    }
}

/// An element the loader does not use (materials, edges, ...): read past, nothing kept.
struct PlySkipped;

impl ply_rs_bw::ply::PropertyAccess for PlySkipped {
    fn new() -> Self {
        PlySkipped
    }
}

pub(super) fn load_ply(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    let ply_error = |e: &dyn std::fmt::Display| LoadError::new(path, format!("PLY: {e}"));
    let cleaned = ply_with_clean_header(bytes);
    let mut reader = ply_rs_bw::parser::Reader::new(std::io::BufReader::new(&cleaned[..]));
    let header = ply_rs_bw::parser::Parser::<PlySkipped>::new()
        .read_header(&mut reader)
        .map_err(|e| ply_error(&e))?;
    let (mut vertices, mut faces, mut strips) = (None, Vec::new(), Vec::new());
    // Elements are read in the header's order, each with the record type it needs.
    for element in header.elements.values() {
        match element.name.as_str() {
            "vertex" => {
                vertices = Some(
                    ply_rs_bw::parser::Parser::<PlyVertex>::new()
                        .read_payload_for_element(&mut reader, element, &header)
                        .map_err(|e| ply_error(&e))?,
                )
            }
            "face" | "tristrips" => {
                let read = ply_rs_bw::parser::Parser::<PlyFace>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| ply_error(&e))?;
                if element.name == "face" {
                    faces = read;
                } else {
                    strips = read;
                }
            }
            _ => {
                ply_rs_bw::parser::Parser::<PlySkipped>::new()
                    .read_payload_for_element(&mut reader, element, &header)
                    .map_err(|e| ply_error(&e))?;
            }
        }
    }
    let vertices = vertices.ok_or_else(|| LoadError::new(path, "PLY has no 'vertex' element"))?;
    let mut positions = Vec::with_capacity(vertices.len());
    let mut normals = Vec::with_capacity(vertices.len());
    let mut colors = Vec::with_capacity(vertices.len());
    let mut radii = Vec::new();
    // Texture coordinates, v running up the image as MeshLab writes them (flipped here).
    let mut uvs = Vec::new();
    for (i, v) in vertices.iter().enumerate() {
        if let Some(color) = v.color() {
            colors.push(color);
        }
        if v.uv_present == 0b11 {
            uvs.push(glam::Vec2::new(v.uv[0] as f32, 1.0 - v.uv[1] as f32));
        }
        if let Some(radius) = v.radius {
            radii.push(radius);
        }
        if v.present & 0b111 != 0b111 {
            return Err(LoadError::new(path, format!("PLY vertex {i} lacks numeric x, y, z")));
        }
        positions.push(DVec3::new(v.values[0], v.values[1], v.values[2]));
        if v.present & 0b111000 == 0b111000 {
            normals.push(DVec3::new(v.values[3], v.values[4], v.values[5]).as_vec3());
        }
    }
    drop(vertices);
    if faces.is_empty() && strips.is_empty() {
        // Vertices alone: a point cloud (a scan, particles), shown as spheres.
        let radii = (radii.len() == positions.len()).then(|| radii.iter().map(|&r| r as f32).collect());
        return super::points::point_scene(path, &positions, radii, colors, options.point_radius, options.color);
    }
    let offset = super::far_offset(positions.iter().copied());
    let positions = super::shifted(&positions, offset);
    let mut triangles = Vec::with_capacity(faces.len());
    for face in &faces {
        if !face.has_indices {
            return Err(LoadError::new(path, "PLY face lacks an integer 'vertex_indices' list"));
        }
        triangulate_polygon(&positions, &face.indices, &mut triangles);
    }
    drop(faces);
    // Older Stanford scans store triangle strips instead, restarted at each -1.
    for strip in &strips {
        if !strip.has_indices {
            return Err(LoadError::new(
                path,
                "PLY tristrips lack an integer 'vertex_indices' list",
            ));
        }
        for run in strip.indices.split(|&i| i == u32::MAX) {
            for k in 0..run.len().saturating_sub(2) {
                let [a, b, c] = [run[k], run[k + 1], run[k + 2]];
                triangles.push(if k % 2 == 0 { [a, b, c] } else { [b, a, c] });
            }
        }
    }
    check_indices(path, &triangles, positions.len())?;
    let normals = (normals.len() == positions.len()).then_some(normals);
    // The texture a `comment TextureFile name` line names (MeshLab's, as other tools read it):
    // the colour, and a cut-out mask where it has alpha.
    let texture_file = header
        .comments
        .iter()
        .find_map(|c| c.trim().strip_prefix("TextureFile"))
        .and_then(|name| super::textures::texture_path(path.parent().unwrap_or(Path::new(".")), name));
    let surface = match texture_file {
        Some(file) if uvs.len() == positions.len() => {
            use super::textures::{ImageJob, ImageSource, MaskRule};
            let mut textures = super::textures::TextureCache::default();
            let job = ImageJob {
                source: ImageSource::File(file.clone()),
                color: true,
                masks: vec![MaskRule::File { luminance: false }],
            };
            textures.prefetch(vec![job], &[], Path::new("."));
            Surface {
                mask: textures.mask_file(&file, false),
                texture: textures.color_file(&file),
                uvs,
            }
        }
        _ => Surface::default(),
    };
    let color = if surface.texture.is_some() {
        [1.0; 3]
    } else {
        options.color
    };
    Ok(mesh_scene(
        path,
        vec![build_textured_mesh(
            positions, normals, colors, triangles, color, surface, options,
        )],
        offset,
    ))
}

pub(super) fn load_off(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "OFF file is not text"))?;
    // Line by line, comments and blank lines left out: a vertex line holds x y z and maybe a
    // normal, a colour or texture coordinates (NOFF, COFF, STOFF), a face line its size, the
    // indices and maybe a colour; what follows the numbers read is ignored.
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(n, line)| {
            (
                n + 1,
                line.split('#')
                    .next()
                    .unwrap_or("")
                    .split_whitespace()
                    .collect::<Vec<_>>(),
            )
        })
        .filter(|(_, tokens)| !tokens.is_empty());
    let last_line = text.lines().count().max(1);
    let (header_line, mut header) = lines.next().ok_or_else(|| LoadError::new(path, "empty OFF file"))?;
    let keyword = header.remove(0);
    // ModelNet's files run the counts into the keyword: `OFF490 518 0`.
    let (keyword, glued) = match keyword.find("OFF") {
        Some(at) if at + 3 < keyword.len() => (&keyword[..at + 3], Some(&keyword[at + 3..])),
        _ => (keyword, None),
    };
    if !keyword.ends_with("OFF") {
        return Err(LoadError::at_line(
            path,
            header_line,
            format!("expected an OFF header, found '{keyword}'"),
        ));
    }
    if keyword.contains('4') || header.first() == Some(&"BINARY") {
        return Err(LoadError::at_line(
            path,
            header_line,
            "binary and 4D OFF files are not supported (3D text OFF only)",
        ));
    }
    let number = |line: usize, token: &str, what: &str| -> Result<f64, LoadError> {
        token
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| LoadError::at_line(path, line, format!("expected {what}, found '{token}'")))
    };
    let count = |line: usize, v: f64, what: &str| -> Result<usize, LoadError> {
        if v < 0.0 || v.fract() != 0.0 || v > 1e9 {
            return Err(LoadError::at_line(path, line, format!("bad {what} {v}")));
        }
        Ok(v as usize)
    };
    let mut next_line = |what: &str| {
        lines
            .next()
            .ok_or_else(|| LoadError::at_line(path, last_line, format!("file ends before {what}")))
    };
    let (counts_line, counts) = match (glued, header.is_empty()) {
        (Some(first), _) => (header_line, std::iter::once(first).chain(header).collect::<Vec<_>>()),
        (None, false) => (header_line, header),
        (None, true) => next_line("the vertex and face counts")?,
    };
    if counts.len() < 2 {
        return Err(LoadError::at_line(
            path,
            counts_line,
            "expected the vertex and face counts (and the edge count)",
        ));
    }
    let vertex_count = count(
        counts_line,
        number(counts_line, counts[0], "the vertex count")?,
        "vertex count",
    )?;
    let face_count = count(
        counts_line,
        number(counts_line, counts[1], "the face count")?,
        "face count",
    )?;
    // A vertex line reads `x y z [nx ny nz] [r g b [a]] [s t]` as the keyword's N and C say;
    // colours are integers to 255 or fractions of 1.
    let color_at = if keyword.contains('N') { 6 } else { 3 };
    let colored = keyword.contains('C');
    let mut positions = Vec::with_capacity(vertex_count);
    let mut colors = Vec::new();
    for _ in 0..vertex_count {
        let (line, tokens) = next_line("a vertex")?;
        if tokens.len() < 3 {
            return Err(LoadError::at_line(path, line, "expected a vertex coordinate: x y z"));
        }
        let xyz: Vec<f64> = tokens[..3]
            .iter()
            .map(|t| number(line, t, "a vertex coordinate"))
            .collect::<Result<_, _>>()?;
        positions.push(DVec3::new(xyz[0], xyz[1], xyz[2]));
        if let Some(rgb) = tokens.get(color_at..color_at + 3).filter(|_| colored) {
            let rgb: Vec<f32> = rgb
                .iter()
                .map(|t| number(line, t, "a colour component").map(|v| v as f32))
                .collect::<Result<_, _>>()?;
            let full_scale = if rgb.iter().any(|&c| c > 1.0) { 255.0 } else { 1.0 };
            colors.push(srgb_to_linear([rgb[0], rgb[1], rgb[2]], full_scale));
        }
    }
    let offset = super::far_offset(positions.iter().copied());
    let positions = super::shifted(&positions, offset);
    let mut triangles = Vec::with_capacity(face_count * 2);
    for _ in 0..face_count {
        let (line, tokens) = next_line("a face")?;
        let corners = count(line, number(line, tokens[0], "a face size")?, "face size")?;
        if tokens.len() < 1 + corners {
            return Err(LoadError::at_line(
                path,
                line,
                format!(
                    "a face of {corners} corners needs {corners} vertex indices, found {}",
                    tokens.len() - 1
                ),
            ));
        }
        let mut polygon = Vec::with_capacity(corners);
        for token in &tokens[1..=corners] {
            let index = count(line, number(line, token, "a vertex index")?, "vertex index")?;
            if index >= vertex_count {
                return Err(LoadError::at_line(
                    path,
                    line,
                    format!("vertex index {index} out of range (0..{vertex_count})"),
                ));
            }
            polygon.push(index as u32);
        }
        triangulate_polygon(&positions, &polygon, &mut triangles);
    }
    Ok(mesh_scene(
        path,
        vec![build_mesh(positions, None, colors, triangles, options.color, options)],
        offset,
    ))
}

/// The first of `required` (a file's `extensionsRequired`) that encodes geometry ssrao does not
/// decode, as the error to report.
fn undecoded_extension<'a>(mut required: impl Iterator<Item = &'a str>) -> Option<String> {
    const UNDECODED: [&str; 2] = ["KHR_draco_mesh_compression", "EXT_meshopt_compression"];
    required.find(|e| UNDECODED.contains(e)).map(|e| {
        format!("the file's geometry needs the extension {e}, which ssrao does not decode; export it uncompressed")
    })
}

/// `uv` moved by a glTF texture's `KHR_texture_transform` (the extension's order: scale, then
/// rotation, then offset), or as it is without one. The rotation is counter-clockwise in the
/// v-down UV space, as Babylon, three.js, Blender and the extension's test model have it; the
/// GLSL listing in the extension's text rotates the other way (KhronosGroup/glTF issue 1563).
fn texture_transform(transform: Option<&gltf::texture::TextureTransform>, uv: glam::Vec2) -> glam::Vec2 {
    let Some(t) = transform else { return uv };
    let scaled = uv * glam::Vec2::from(t.scale());
    let (sin, cos) = t.rotation().sin_cos();
    glam::Vec2::new(cos * scaled.x + sin * scaled.y, -sin * scaled.x + cos * scaled.y) + glam::Vec2::from(t.offset())
}

/// Why the gltf crate failed on a file, where the reason is one ssrao can name better than its
/// schema error: glTF 1.0 (a different schema) and compressed geometry. Read from the JSON, so
/// only on the failure path.
fn gltf_unsupported(bytes: &[u8]) -> Option<String> {
    const UPGRADE: &str = "ssrao reads glTF 2.0; convert the file (e.g. with Blender or gltf-pipeline)";
    let json = if bytes.starts_with(b"glTF") {
        let version = bytes.get(4..8).map(|v| u32::from_le_bytes([v[0], v[1], v[2], v[3]]));
        if version != Some(2) {
            return Some(format!(
                "binary glTF version {} is not supported: {UPGRADE}",
                version.unwrap_or(0)
            ));
        }
        // The JSON chunk: length at byte 12, type at 16, data from 20.
        let length = bytes
            .get(12..16)
            .map(|v| u32::from_le_bytes([v[0], v[1], v[2], v[3]]) as usize)?;
        bytes.get(20..20usize.checked_add(length)?)?
    } else {
        bytes
    };
    let root: serde_json::Value = serde_json::from_slice(json).ok()?;
    if let Some(version) = root.pointer("/asset/version").and_then(|v| v.as_str()) {
        if !version.starts_with('2') {
            return Some(format!("glTF {version} is not supported: {UPGRADE}"));
        }
    }
    undecoded_extension(
        root.get("extensionsRequired")?
            .as_array()?
            .iter()
            .filter_map(|e| e.as_str()),
    )
}

/// The three-component vectors of an accessor stored as integers, as `KHR_mesh_quantization`
/// allows for positions and normals (gltfpack writes them): signed or unsigned bytes and shorts,
/// normalised (`max(c / 127, -1)`, `c / 255`, `max(c / 32767, -1)`, `c / 65535`) or not.
/// `Ok(None)` for float accessors, which the gltf crate reads.
fn quantized_vec3(accessor: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Result<Option<Vec<Vec3>>, String> {
    use gltf::accessor::{DataType, Dimensions};
    let data_type = accessor.data_type();
    if data_type == DataType::F32 {
        return Ok(None);
    }
    let what = || format!("accessor {}", accessor.index());
    if accessor.dimensions() != Dimensions::Vec3 || data_type == DataType::U32 {
        return Err(format!(
            "{}: a position or normal must be 3 floats, bytes or shorts",
            what()
        ));
    }
    let (Some(view), None) = (accessor.view(), accessor.sparse()) else {
        return Err(format!("{}: sparse quantized vectors are not supported", what()));
    };
    let component = data_type.size();
    let element = 3 * component;
    let stride = view.stride().unwrap_or(element);
    let data = &buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("{}: its buffer is missing", what()))?
        .0;
    let start = view.offset() + accessor.offset();
    let count = accessor.count();
    let end = start + stride * count.saturating_sub(1) + element;
    if count > 0 && (stride < element || end > view.offset() + view.length() || end > data.len()) {
        return Err(format!("{}: its elements lie outside its buffer view", what()));
    }
    let normalized = accessor.normalized();
    let decode = |bytes: &[u8]| -> f32 {
        match data_type {
            DataType::I8 if normalized => (bytes[0] as i8 as f32 / 127.0).max(-1.0),
            DataType::I8 => bytes[0] as i8 as f32,
            DataType::U8 if normalized => bytes[0] as f32 / 255.0,
            DataType::U8 => bytes[0] as f32,
            DataType::I16 if normalized => (i16::from_le_bytes([bytes[0], bytes[1]]) as f32 / 32767.0).max(-1.0),
            DataType::I16 => i16::from_le_bytes([bytes[0], bytes[1]]) as f32,
            DataType::U16 if normalized => u16::from_le_bytes([bytes[0], bytes[1]]) as f32 / 65535.0,
            DataType::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as f32,
            DataType::U32 | DataType::F32 => unreachable!("handled above"),
        }
    };
    Ok(Some(
        (0..count)
            .map(|i| {
                let at = start + i * stride;
                Vec3::from_array(std::array::from_fn(|k| {
                    decode(&data[at + k * component..at + (k + 1) * component])
                }))
            })
            .collect(),
    ))
}

/// The triangles of a primitive's index list in its mode; points and lines have none.
fn primitive_triangles(mode: gltf::mesh::Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    use gltf::mesh::Mode;
    match mode {
        Mode::Triangles => indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        // Every other triangle of a strip is flipped back to the strip's winding.
        Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
            .map(|i| {
                let [a, b, c] = [indices[i], indices[i + 1], indices[i + 2]];
                if i % 2 == 0 {
                    [a, b, c]
                } else {
                    [b, a, c]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..indices.len().saturating_sub(1))
            .map(|i| [indices[0], indices[i], indices[i + 1]])
            .collect(),
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Vec::new(),
    }
}

pub(super) fn load_gltf(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    match gltf::Gltf::from_slice(bytes) {
        Ok(gltf) => {
            if let Some(message) = undecoded_extension(gltf.document.extensions_required()) {
                return Err(LoadError::new(path, message));
            }
            gltf_scene(path, gltf, options)
        }
        Err(error) => {
            if let Some(message) = gltf_unsupported(bytes) {
                return Err(LoadError::new(path, message));
            }
            let gltf::Error::Validation(errors) = error else {
                return Err(LoadError::new(path, format!("glTF: {error}")));
            };
            // Exporters leave out fields the schema requires but drawing does not use (accessor
            // bounds, most often); like other viewers, such files are read anyway, and only when
            // that fails too (a panic of the reader on inconsistent data included) is the
            // schema's complaint reported.
            let lenient = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let gltf = gltf::Gltf::from_slice_without_validation(bytes).ok()?;
                gltf_scene(path, gltf, options)
                    .ok()
                    .filter(|scene| !scene.meshes.is_empty())
            }));
            lenient
                .ok()
                .flatten()
                .ok_or_else(|| LoadError::new(path, format!("glTF: {}", gltf::Error::Validation(errors))))
        }
    }
}

/// The triangles of every node's meshes, placed by the node's world transform.
fn gltf_scene(path: &Path, gltf: gltf::Gltf, options: &MeshOptions) -> Result<Scene, LoadError> {
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| LoadError::new(path, format!("glTF buffers: {e}")))?;
    let mut meshes = Vec::new();
    let mut textures = super::textures::TextureCache::default();
    // The base colour textures of every material a primitive uses, decoded in parallel first
    // (images no material uses never are), and only what is made of them kept: decoded, a
    // scene's textures would take gigabytes.
    {
        use super::textures::{ImageJob, ImageSource, MaskRule};
        let mut jobs = Vec::new();
        for primitive in gltf
            .document
            .meshes()
            .flat_map(|mesh| mesh.primitives().collect::<Vec<_>>())
        {
            let material = primitive.material();
            let pbr = material.pbr_metallic_roughness();
            let Some(info) = pbr.base_color_texture() else { continue };
            let source = info.texture().source();
            let masks = if material.alpha_mode() == gltf::material::AlphaMode::Mask {
                let cutoff = material.alpha_cutoff().unwrap_or(super::textures::DEFAULT_CUTOFF);
                vec![MaskRule::Gltf {
                    factor: pbr.base_color_factor()[3],
                    cutoff,
                }]
            } else {
                Vec::new()
            };
            let source = ImageSource::Gltf(source.index(), source.source());
            ImageJob {
                source,
                color: true,
                masks,
            }
            .merge_into(&mut jobs);
        }
        textures.prefetch(jobs, &buffers, base);
    }
    let scene = gltf.document.default_scene().or_else(|| gltf.document.scenes().next());
    let roots: Vec<gltf::Node> = match scene {
        Some(s) => s.nodes().collect(),
        None => gltf.document.nodes().collect(),
    };
    // A node hierarchy is a forest: a path longer than the number of nodes has a cycle.
    let node_count = gltf.document.nodes().len();
    let mut stack: Vec<(gltf::Node, Mat4, usize)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY, 1)).collect();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > node_count {
            return Err(LoadError::new(
                path,
                format!(
                    "glTF: node {} is its own ancestor (the node hierarchy has a cycle)",
                    node.index()
                ),
            ));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children() {
            stack.push((child, world, depth + 1));
        }
        let Some(mesh) = node.mesh() else { continue };
        let normal_matrix = world.inverse().transpose();
        for primitive in mesh.primitives() {
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let quantized = |semantic: gltf::Semantic| -> Result<Option<Vec<Vec3>>, LoadError> {
                match primitive.get(&semantic) {
                    Some(accessor) => {
                        quantized_vec3(&accessor, &buffers).map_err(|e| LoadError::new(path, format!("glTF: {e}")))
                    }
                    None => Ok(None),
                }
            };
            let mut positions: Vec<Vec3> = match quantized(gltf::Semantic::Positions)? {
                Some(positions) => positions,
                None => match reader.read_positions() {
                    Some(positions) => positions.map(Vec3::from).collect(),
                    None => continue,
                },
            };
            positions.iter_mut().for_each(|p| *p = world.transform_point3(*p));
            let mut normals = match quantized(gltf::Semantic::Normals)? {
                Some(normals) => Some(normals),
                None => reader.read_normals().map(|n| n.map(Vec3::from).collect::<Vec<_>>()),
            };
            for normal in normals.iter_mut().flatten() {
                *normal = normal_matrix.transform_vector3(*normal);
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            let triangles = primitive_triangles(primitive.mode(), &indices);
            if triangles.is_empty() {
                continue;
            }
            check_indices(path, &triangles, positions.len())?;
            let c = primitive.material().pbr_metallic_roughness().base_color_factor();
            // COLOR_0 is linear and multiplies the base colour (glTF 2.0, 3.9.2).
            let colors = reader
                .read_colors(0)
                .map(|colors| {
                    colors
                        .into_rgb_f32()
                        .map(|v| [v[0] * c[0], v[1] * c[1], v[2] * c[2]])
                        .collect()
                })
                .unwrap_or_default();
            // The base colour texture multiplies the base colour. alphaMode MASK: its alpha (times
            // the factor's) cut at alphaCutoff. BLEND is drawn opaque: what a half-transparent
            // surface occludes is not defined.
            let material = primitive.material();
            let surface = material
                .pbr_metallic_roughness()
                .base_color_texture()
                .and_then(|info| {
                    // KHR_texture_transform: offset, rotation and scale of the coordinates, and
                    // which set they are.
                    let transform = info.texture_transform();
                    let set = transform
                        .as_ref()
                        .and_then(|t| t.tex_coord())
                        .unwrap_or(info.tex_coord());
                    let uvs: Vec<glam::Vec2> = reader
                        .read_tex_coords(set)?
                        .into_f32()
                        .map(|uv| texture_transform(transform.as_ref(), glam::Vec2::from(uv)))
                        .collect();
                    let index = info.texture().source().index();
                    let cutoff = material.alpha_cutoff().unwrap_or(super::textures::DEFAULT_CUTOFF);
                    let mask = (material.alpha_mode() == gltf::material::AlphaMode::Mask)
                        .then(|| textures.gltf_mask(index, c[3], cutoff))
                        .flatten();
                    Some(Surface {
                        uvs,
                        mask,
                        texture: textures.gltf_color(index),
                    })
                })
                .unwrap_or_default();
            meshes.push(build_textured_mesh(
                positions,
                normals,
                colors,
                triangles,
                [c[0], c[1], c[2]],
                surface,
                options,
            ));
        }
    }
    Ok(mesh_scene(path, meshes, DVec3::ZERO))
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

    /// A file with faces is a mesh even when every face has zero area: an error, not a point
    /// cloud of its corners.
    #[test]
    fn an_obj_whose_faces_all_have_zero_area_is_not_a_point_cloud() {
        let text = "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\n";
        let scene = load_obj(Path::new("line.obj"), text.as_bytes(), &MeshOptions::default()).unwrap();
        assert!(scene.spheres.is_empty() && scene.meshes.is_empty(), "{}", scene.name);
    }

    /// Flat meshes are first seen from the side of their thin axis, everything else from the
    /// front: a terrain from above, a facade from +x; a cube, a figure and a z-flat plate in front.
    #[test]
    fn flat_meshes_are_framed_from_their_thin_side() {
        let framed = |extent: [f32; 3]| framing_direction(Some((Vec3::ZERO, Vec3::from_array(extent))));
        let front = Vec3::new(0.3, 0.35, 1.0);
        assert_eq!(framed([10.0, 0.5, 8.0]), Vec3::new(0.3, 1.0, 1.0));
        assert_eq!(framed([0.2, 3.0, 4.0]), Vec3::new(1.0, 0.35, 0.3));
        for extent in [[1.0, 1.0, 1.0], [0.5, 1.8, 0.3], [4.0, 3.0, 0.1], [1.0, 0.3, 1.0]] {
            assert_eq!(framed(extent), front, "{extent:?}");
        }
        assert_eq!(framing_direction(None), front);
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
}
