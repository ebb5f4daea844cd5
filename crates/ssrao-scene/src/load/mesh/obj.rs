//! OBJ with MTL (tobj): diffuse colours, colour textures and cut-out masks; a file of vertices
//! without faces is a point cloud.

use super::build::{
    build_textured_mesh, check_indices, decode_text, mesh_scene, triangulate_polygon, MeshOptions, Surface,
};
use crate::load::common::srgb_to_linear;
use crate::load::LoadError;
use crate::Scene;
use glam::{DVec3, Vec3};
use std::path::Path;

/// OBJ through tobj, from bytes (so `.obj.gz` works too), materials from the `mtllib` files
/// beside it (where `references` allows them).
pub(crate) fn load_obj(
    path: &Path,
    bytes: &[u8],
    options: &MeshOptions,
    references: crate::load::References,
) -> Result<Scene, LoadError> {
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
    // A material library outside the folder refuses the file (tobj's callback can only say it
    // failed: the reason is kept here).
    let refused = std::cell::RefCell::new(None);
    let parse = |text: &str| {
        tobj::load_obj_buf(&mut text.as_bytes(), &load_options, |mtl| {
            let mtl = match crate::load::referenced_file(path, mtl, references) {
                Ok(mtl) => mtl,
                Err(message) => {
                    refused.borrow_mut().get_or_insert(message);
                    return Err(tobj::LoadError::OpenFileFailed);
                }
            };
            // A material library that is a FIFO or a device is taken as missing (not read).
            match crate::load::not_a_regular_file(&mtl) {
                Some(_) => Err(tobj::LoadError::OpenFileFailed),
                None => tobj::load_mtl(mtl),
            }
        })
    };
    let (models, materials) = match parse(&text) {
        // tobj indexes the colours by vertex, so a file where only some `v` lines have one (files
        // joined together) fails; those without one take the mesh colour instead.
        Err(tobj::LoadError::FaceColorOutOfBounds) => parse(&with_every_vertex_colored(&text, options.color)),
        parsed => parsed,
    }
    .map_err(|e| LoadError::new(path, format!("OBJ: {e}")))?;
    if let Some(message) = refused.into_inner() {
        return Err(LoadError::new(path, format!("OBJ material library {message}")));
    }
    // A missing or broken MTL file is not fatal: the meshes get the default colour.
    let materials = materials.unwrap_or_default();
    // tobj reads f64 (its `use_f64` feature), so files far from the origin are recentred before
    // their coordinates become f32.
    let point = |p: &[f64]| DVec3::new(p[0], p[1], p[2]);
    let offset =
        crate::load::common::far_offset(models.iter().flat_map(|m| m.mesh.positions.chunks_exact(3).map(point)));
    let has_faces = models.iter().any(|model| !model.mesh.indices.is_empty());
    let mut textures = crate::load::textures::TextureCache::default();
    // Texture names are relative to the MTL file, which is relative to the OBJ file; the MTL
    // files of one OBJ are in its folder in practice. A `map_Kd` is the colour (Kd aside, as
    // Blender reads it) and, with alpha, the cut-out mask unless a `map_d` gives one.
    // Each material's `map_d` and `map_Kd` files, found once (a file of thousands of groups
    // shares a few materials).
    let maps: Vec<(Option<std::path::PathBuf>, Option<std::path::PathBuf>)> = materials
        .iter()
        .map(|material| {
            let texture = |name: &Option<String>| match name.as_deref() {
                Some(name) => crate::load::textures::texture_path(path, name, references)
                    .map_err(|message| LoadError::new(path, format!("OBJ texture {message}"))),
                None => Ok(None),
            };
            Ok((
                texture(&material.dissolve_texture)?,
                texture(&material.diffuse_texture)?,
            ))
        })
        .collect::<Result<_, LoadError>>()?;
    // The material of a model that has texture coordinates.
    let textured_material = |m: &tobj::Mesh| {
        m.material_id
            .filter(|&i| i < maps.len() && m.texcoords.len() == m.positions.len() / 3 * 2)
    };
    let surface_of = |textures: &crate::load::textures::TextureCache, material: usize| {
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
        use crate::load::textures::{ImageJob, ImageSource, MaskRule};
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
        textures.prefetch(jobs, &[], path.parent().unwrap_or(Path::new(".")));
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
    crate::load::points::point_scene(path, &positions, None, colors, options.point_radius, options.color)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A file with faces is a mesh even when every face has zero area: an error, not a point
    /// cloud of its corners.
    #[test]
    fn an_obj_whose_faces_all_have_zero_area_is_not_a_point_cloud() {
        let text = "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\n";
        let scene = load_obj(
            Path::new("line.obj"),
            text.as_bytes(),
            &MeshOptions::default(),
            Default::default(),
        )
        .unwrap();
        assert!(scene.spheres.is_empty() && scene.meshes.is_empty(), "{}", scene.name);
    }
}
