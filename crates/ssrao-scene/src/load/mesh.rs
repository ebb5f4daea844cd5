//! Triangle meshes: OBJ (tobj, MTL diffuse colours), PLY (ply-rs-bw), STL (stl_io), OFF, glTF/GLB
//! (gltf, node transforms applied). Polygons are triangulated as fans; files without normals get
//! angle-weighted smooth normals that respect a crease angle.

use super::LoadError;
use crate::{Mesh, Scene, ViewHint};
use glam::{Mat4, Vec3};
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
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions {
            crease_angle_deg: 60.0,
            recompute_normals: false,
            color: [0.8, 0.8, 0.8],
        }
    }
}

/// Angle-weighted vertex normals (Thurmer & Wuthrich 1998) with a crease angle: each triangle
/// corner averages the normals of the triangles around its vertex that lie within the crease
/// angle of its own face, weighted by their corner angles. Corners are unshared afterwards, so
/// creases stay sharp. Degenerate triangles are dropped.
pub fn smooth_normals(positions: &[Vec3], triangles: &[[u32; 3]], crease_angle_deg: f32, color: [f32; 3]) -> Mesh {
    let cos_crease = crease_angle_deg.clamp(0.0, 180.0).to_radians().cos();
    let mut faces = Vec::with_capacity(triangles.len());
    for tri in triangles {
        let [a, b, c] = tri.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        if n.length_squared() > 0.0 && n.is_finite() {
            faces.push((*tri, n.normalize()));
        }
    }
    let corner_angle = |p: Vec3, q: Vec3, r: Vec3| (q - p).angle_between(r - p);
    let mut incident: Vec<Vec<(u32, f32)>> = vec![Vec::new(); positions.len()];
    for (f, (tri, _)) in faces.iter().enumerate() {
        for k in 0..3 {
            let (p, q, r) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            let angle = corner_angle(positions[p as usize], positions[q as usize], positions[r as usize]);
            incident[p as usize].push((f as u32, if angle.is_finite() { angle } else { 0.0 }));
        }
    }
    let mut mesh = Mesh {
        color,
        ..Default::default()
    };
    mesh.positions.reserve(faces.len() * 3);
    for (tri, face_normal) in &faces {
        let base = mesh.positions.len() as u32;
        for &v in tri {
            let mut sum = Vec3::ZERO;
            for &(g, weight) in &incident[v as usize] {
                let other = faces[g as usize].1;
                if other.dot(*face_normal) >= cos_crease - 1e-6 {
                    sum += other * weight;
                }
            }
            mesh.positions.push(positions[v as usize]);
            mesh.normals.push(sum.try_normalize().unwrap_or(*face_normal));
        }
        mesh.triangles.push([base, base + 1, base + 2]);
    }
    mesh
}

/// A mesh from positions and triangles, with the file's normals when usable.
fn build_mesh(
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    triangles: Vec<[u32; 3]>,
    color: [f32; 3],
    options: &MeshOptions,
) -> Mesh {
    match normals {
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
            }
        }
        _ => smooth_normals(&positions, &triangles, options.crease_angle_deg, color),
    }
}

fn check_indices(path: &Path, triangles: &[[u32; 3]], vertex_count: usize) -> Result<(), LoadError> {
    if let Some(bad) = triangles.iter().flatten().find(|&&i| i as usize >= vertex_count) {
        return Err(LoadError::new(
            path,
            format!("face refers to vertex {bad}, but there are only {vertex_count} vertices"),
        ));
    }
    Ok(())
}

fn mesh_scene(path: &Path, meshes: Vec<Mesh>) -> Scene {
    let mut scene = Scene::new(
        path.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    scene.meshes = meshes.into_iter().filter(|m| !m.triangles.is_empty()).collect();
    scene.view = ViewHint::Framing {
        direction: Vec3::new(0.3, 0.35, 1.0),
        up: Vec3::Y,
    };
    scene
}

/// Fan triangulation of a polygon.
fn fan(polygon: &[u32], out: &mut Vec<[u32; 3]>) {
    for k in 1..polygon.len().saturating_sub(1) {
        out.push([polygon[0], polygon[k], polygon[k + 1]]);
    }
}

pub(super) fn load_obj(path: &Path, options: &MeshOptions) -> Result<Scene, LoadError> {
    let load_options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, materials) =
        tobj::load_obj(path, &load_options).map_err(|e| LoadError::new(path, format!("OBJ: {e}")))?;
    // A missing or broken MTL file is not fatal: the meshes get the default colour.
    let materials = materials.unwrap_or_default();
    let mut meshes = Vec::new();
    for model in models {
        let m = &model.mesh;
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|p| Vec3::new(p[0], p[1], p[2]))
            .collect();
        let normals =
            (!m.normals.is_empty()).then(|| m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2])).collect());
        let triangles: Vec<[u32; 3]> = m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        check_indices(path, &triangles, positions.len())?;
        let color = m
            .material_id
            .and_then(|i| materials.get(i))
            .and_then(|mat| mat.diffuse)
            .unwrap_or(options.color);
        meshes.push(build_mesh(positions, normals, triangles, color, options));
    }
    Ok(mesh_scene(path, meshes))
}

pub(super) fn load_stl(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    let mut cursor = std::io::Cursor::new(bytes);
    let stl = stl_io::read_stl(&mut cursor).map_err(|e| LoadError::new(path, format!("STL: {e}")))?;
    let positions: Vec<Vec3> = stl.vertices.iter().map(|v| Vec3::from(v.0)).collect();
    let triangles: Vec<[u32; 3]> = stl.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect();
    check_indices(path, &triangles, positions.len())?;
    Ok(mesh_scene(
        path,
        vec![build_mesh(positions, None, triangles, options.color, options)],
    ))
}

pub(super) fn load_ply(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    use ply_rs_bw::ply::Property;
    let parser = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
    let ply = parser
        .read_ply(&mut std::io::Cursor::new(bytes))
        .map_err(|e| LoadError::new(path, format!("PLY: {e}")))?;
    let scalar = |p: Option<&Property>| -> Option<f32> {
        Some(match p? {
            Property::Float(v) => *v,
            Property::Double(v) => *v as f32,
            Property::Int(v) => *v as f32,
            Property::UInt(v) => *v as f32,
            Property::Short(v) => *v as f32,
            Property::UShort(v) => *v as f32,
            Property::Char(v) => *v as f32,
            Property::UChar(v) => *v as f32,
            _ => return None,
        })
    };
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| LoadError::new(path, "PLY has no 'vertex' element"))?;
    let mut positions = Vec::with_capacity(vertices.len());
    let mut normals = Vec::with_capacity(vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let p = (scalar(v.get("x")), scalar(v.get("y")), scalar(v.get("z")));
        let (Some(x), Some(y), Some(z)) = p else {
            return Err(LoadError::new(path, format!("PLY vertex {i} lacks numeric x, y, z")));
        };
        positions.push(Vec3::new(x, y, z));
        if let (Some(nx), Some(ny), Some(nz)) = (scalar(v.get("nx")), scalar(v.get("ny")), scalar(v.get("nz"))) {
            normals.push(Vec3::new(nx, ny, nz));
        }
    }
    let mut triangles = Vec::new();
    for face in ply.payload.get("face").map(|f| f.as_slice()).unwrap_or(&[]) {
        let list = face.get("vertex_indices").or_else(|| face.get("vertex_index"));
        let polygon: Vec<u32> = match list {
            Some(Property::ListInt(v)) => v.iter().map(|&i| i.max(-1) as u32).collect(),
            Some(Property::ListUInt(v)) => v.clone(),
            Some(Property::ListShort(v)) => v.iter().map(|&i| i.max(-1) as u32).collect(),
            Some(Property::ListUShort(v)) => v.iter().map(|&i| i as u32).collect(),
            Some(Property::ListChar(v)) => v.iter().map(|&i| i.max(-1) as u32).collect(),
            Some(Property::ListUChar(v)) => v.iter().map(|&i| i as u32).collect(),
            _ => return Err(LoadError::new(path, "PLY face lacks an integer 'vertex_indices' list")),
        };
        fan(&polygon, &mut triangles);
    }
    check_indices(path, &triangles, positions.len())?;
    let normals = (normals.len() == positions.len()).then_some(normals);
    Ok(mesh_scene(
        path,
        vec![build_mesh(positions, normals, triangles, options.color, options)],
    ))
}

pub(super) fn load_off(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "OFF file is not text"))?;
    // Tokens with their line numbers, comments removed.
    let mut tokens = text.lines().enumerate().flat_map(|(n, line)| {
        line.split('#')
            .next()
            .unwrap_or("")
            .split_whitespace()
            .map(move |t| (n + 1, t))
    });
    let last_line = text.lines().count().max(1);
    let (line, header) = tokens.next().ok_or_else(|| LoadError::new(path, "empty OFF file"))?;
    if !header.ends_with("OFF") {
        return Err(LoadError::at_line(
            path,
            line,
            format!("expected an OFF header, found '{header}'"),
        ));
    }
    let mut next_number = |what: &str| -> Result<(usize, f64), LoadError> {
        let (line, token) = tokens
            .next()
            .ok_or_else(|| LoadError::at_line(path, last_line, format!("file ends before {what}")))?;
        token
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(|v| (line, v))
            .ok_or_else(|| LoadError::at_line(path, line, format!("expected {what}, found '{token}'")))
    };
    let count = |(line, v): (usize, f64), what: &str| -> Result<usize, LoadError> {
        if v < 0.0 || v.fract() != 0.0 || v > 1e9 {
            return Err(LoadError::at_line(path, line, format!("bad {what} {v}")));
        }
        Ok(v as usize)
    };
    let vertex_count = count(next_number("the vertex count")?, "vertex count")?;
    let face_count = count(next_number("the face count")?, "face count")?;
    next_number("the edge count")?;
    let mut positions = Vec::with_capacity(vertex_count);
    for _ in 0..vertex_count {
        let x = next_number("a vertex coordinate")?.1 as f32;
        let y = next_number("a vertex coordinate")?.1 as f32;
        let z = next_number("a vertex coordinate")?.1 as f32;
        positions.push(Vec3::new(x, y, z));
    }
    let mut triangles = Vec::with_capacity(face_count * 2);
    for _ in 0..face_count {
        let corners = count(next_number("a face size")?, "face size")?;
        let mut polygon = Vec::with_capacity(corners);
        for _ in 0..corners {
            let (line, v) = next_number("a vertex index")?;
            let index = count((line, v), "vertex index")?;
            if index >= vertex_count {
                return Err(LoadError::at_line(
                    path,
                    line,
                    format!("vertex index {index} out of range (0..{vertex_count})"),
                ));
            }
            polygon.push(index as u32);
        }
        // Faces are read as a token stream: per-face colour values after the indices are not
        // supported (they would be read as the next face's size).
        fan(&polygon, &mut triangles);
    }
    Ok(mesh_scene(
        path,
        vec![build_mesh(positions, None, triangles, options.color, options)],
    ))
}

pub(super) fn load_gltf(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
    let base = path.parent().unwrap_or(Path::new("."));
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| LoadError::new(path, format!("glTF: {e}")))?;
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| LoadError::new(path, format!("glTF buffers: {e}")))?;
    let mut meshes = Vec::new();
    let scene = gltf.document.default_scene().or_else(|| gltf.document.scenes().next());
    let roots: Vec<gltf::Node> = match scene {
        Some(s) => s.nodes().collect(),
        None => gltf.document.nodes().collect(),
    };
    let mut stack: Vec<(gltf::Node, Mat4)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children() {
            stack.push((child, world));
        }
        let Some(mesh) = node.mesh() else { continue };
        let normal_matrix = world.inverse().transpose();
        for primitive in mesh.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else {
                continue;
            };
            let positions: Vec<Vec3> = positions.map(|p| world.transform_point3(Vec3::from(p))).collect();
            let normals: Option<Vec<Vec3>> = reader
                .read_normals()
                .map(|n| n.map(|n| normal_matrix.transform_vector3(Vec3::from(n))).collect());
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            let triangles: Vec<[u32; 3]> = indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
            check_indices(path, &triangles, positions.len())?;
            let c = primitive.material().pbr_metallic_roughness().base_color_factor();
            meshes.push(build_mesh(positions, normals, triangles, [c[0], c[1], c[2]], options));
        }
    }
    Ok(mesh_scene(path, meshes))
}
