//! glTF and GLB (gltf): node transforms, `KHR_mesh_quantization`, `COLOR_0`, base colour
//! textures with `KHR_texture_transform`, cut-out (`MASK`) materials.

use super::build::{build_textured_mesh, check_indices, mesh_scene, MeshOptions, Surface};
use crate::load::LoadError;
use crate::Scene;
use glam::{DVec3, Mat4, Vec3};
use std::path::Path;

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

pub(crate) fn load_gltf(
    path: &Path,
    bytes: &[u8],
    options: &MeshOptions,
    references: crate::load::References,
) -> Result<Scene, LoadError> {
    match gltf::Gltf::from_slice(bytes) {
        Ok(gltf) => {
            if let Some(message) = undecoded_extension(gltf.document.extensions_required()) {
                return Err(LoadError::new(path, message));
            }
            gltf_scene(path, gltf, options, references)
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
            // A refusal (a reference outside the folder, a graph too big to place) is reported
            // as it is: the schema's complaint would hide it.
            let lenient = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let gltf = gltf::Gltf::from_slice_without_validation(bytes).ok()?;
                if let Err(refusal) = check_document(path, &gltf.document, references) {
                    return Some(Err(refusal));
                }
                gltf_scene(path, gltf, options, references)
                    .ok()
                    .filter(|scene| !scene.meshes.is_empty())
                    .map(Ok)
            }));
            lenient.ok().flatten().unwrap_or_else(|| {
                Err(LoadError::new(
                    path,
                    format!("glTF: {}", gltf::Error::Validation(errors)),
                ))
            })
        }
    }
}

/// The file a glTF URI names, resolved as the gltf crate resolves it (`file:` URIs as they are,
/// relative ones percent-decoded against `base`); `None` for embedded `data:` and other schemes.
fn uri_file(base: &Path, uri: &str) -> Option<std::path::PathBuf> {
    if let Some(rest) = uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")) {
        return Some(rest.into());
    }
    if uri.contains(':') {
        return None;
    }
    Some(base.join(&*urlencoding::decode(uri).ok()?))
}

/// Refuses a glTF file whose buffers or images name a file that is not a regular file (a FIFO
/// would block the load, `/dev/zero` never end it) or one `references` does not allow.
fn check_references(
    path: &Path,
    base: &Path,
    document: &gltf::Document,
    references: crate::load::References,
) -> Result<(), LoadError> {
    let buffers = document.buffers().filter_map(|buffer| match buffer.source() {
        gltf::buffer::Source::Uri(uri) => Some(uri),
        gltf::buffer::Source::Bin => None,
    });
    let images = document.images().filter_map(|image| match image.source() {
        gltf::image::Source::Uri { uri, .. } => Some(uri),
        gltf::image::Source::View { .. } => None,
    });
    for uri in buffers.chain(images) {
        let Some(file) = uri_file(base, uri) else { continue };
        if crate::load::check_reference(path, &file, references).is_err() {
            return Err(LoadError::new(
                path,
                format!("glTF: {}", crate::load::outside(path, uri)),
            ));
        }
        if let Some(kind) = crate::load::not_a_regular_file(&file) {
            return Err(LoadError::new(
                path,
                format!("glTF: '{uri}' names {kind}: data is read from regular files only"),
            ));
        }
    }
    Ok(())
}

/// The nodes drawn from: the default scene's, the first scene's, or (without scenes) all.
fn roots(document: &gltf::Document) -> Vec<gltf::Node<'_>> {
    match document.default_scene().or_else(|| document.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        None => document.nodes().collect(),
    }
}

/// What is checked before anything is read or placed: the files the document names, and the
/// size of its node graph.
fn check_document(
    path: &Path,
    document: &gltf::Document,
    references: crate::load::References,
) -> Result<(), LoadError> {
    check_references(path, path.parent().unwrap_or(Path::new(".")), document, references)?;
    check_instances(path, document, &roots(document))
}

/// The most triangles the nodes of a glTF file may place, instances counted (about 4 GB once
/// built), and the most node instances (each a transform and a stack entry).
const MAX_PLACED_TRIANGLES: u64 = 50_000_000;
const MAX_NODE_INSTANCES: u64 = 1 << 24;

/// Refuses a node graph with a cycle, and one that places more than [`MAX_NODE_INSTANCES`]
/// nodes or [`MAX_PLACED_TRIANGLES`] triangles: a node may be listed as a child more than once
/// (or by several parents), so 25 levels of a node listing one child twice place its mesh 2^25
/// times. The number of times each node is placed is counted over the graph in topological
/// order, before anything is placed.
fn check_instances(path: &Path, document: &gltf::Document, roots: &[gltf::Node]) -> Result<(), LoadError> {
    let count = document.nodes().len();
    let mut parents = vec![0usize; count];
    for node in document.nodes() {
        for child in node.children() {
            parents[child.index()] += 1;
        }
    }
    // Placements of each node as f64: exact to 2^53, and past the limits they only grow.
    let mut placed = vec![0f64; count];
    for root in roots {
        placed[root.index()] += 1.0;
    }
    let nodes: Vec<gltf::Node> = document.nodes().collect();
    let mut ready: Vec<usize> = (0..count).filter(|&n| parents[n] == 0).collect();
    let mut ordered = 0;
    while let Some(n) = ready.pop() {
        ordered += 1;
        for child in nodes[n].children() {
            placed[child.index()] += placed[n];
            parents[child.index()] -= 1;
            if parents[child.index()] == 0 {
                ready.push(child.index());
            }
        }
    }
    if ordered < count {
        let node = (0..count).find(|&n| parents[n] > 0).unwrap_or(0);
        return Err(LoadError::new(
            path,
            format!("glTF: node {node} is its own ancestor (the node hierarchy has a cycle)"),
        ));
    }
    let instances: f64 = placed.iter().sum();
    let triangles: f64 = nodes
        .iter()
        .filter_map(|node| Some(placed[node.index()] * mesh_triangle_bound(&node.mesh()?) as f64))
        .sum();
    if instances > MAX_NODE_INSTANCES as f64 || triangles > MAX_PLACED_TRIANGLES as f64 {
        return Err(LoadError::new(
            path,
            format!(
                "glTF: the node graph places {instances:.0} nodes and up to {triangles:.0} triangles \
                 (nodes listed as children more than once are placed once per listing); ssrao places \
                 at most {MAX_NODE_INSTANCES} nodes and {MAX_PLACED_TRIANGLES} triangles"
            ),
        ));
    }
    Ok(())
}

/// At least the number of triangles `mesh` holds, from its accessors' counts.
fn mesh_triangle_bound(mesh: &gltf::Mesh) -> u64 {
    mesh.primitives()
        .map(|primitive| {
            let count = primitive
                .indices()
                .or_else(|| primitive.get(&gltf::Semantic::Positions))
                .map_or(0, |accessor| accessor.count() as u64);
            match primitive.mode() {
                gltf::mesh::Mode::Triangles => count / 3,
                gltf::mesh::Mode::TriangleStrip | gltf::mesh::Mode::TriangleFan => count.saturating_sub(2),
                _ => 0,
            }
        })
        .sum()
}

/// The triangles of every node's meshes, placed by the node's world transform.
fn gltf_scene(
    path: &Path,
    gltf: gltf::Gltf,
    options: &MeshOptions,
    references: crate::load::References,
) -> Result<Scene, LoadError> {
    let base = path.parent().unwrap_or(Path::new("."));
    check_document(path, &gltf.document, references)?;
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| LoadError::new(path, format!("glTF buffers: {e}")))?;
    let mut meshes = Vec::new();
    let mut textures = crate::load::textures::TextureCache::default();
    // The base colour textures of every material a primitive uses, decoded in parallel first
    // (images no material uses never are), and only what is made of them kept: decoded, a
    // scene's textures would take gigabytes.
    {
        use crate::load::textures::{ImageJob, ImageSource, MaskRule};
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
                let cutoff = material.alpha_cutoff().unwrap_or(crate::load::textures::DEFAULT_CUTOFF);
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
    let roots = roots(&gltf.document);
    let mut stack: Vec<(gltf::Node, Mat4)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children() {
            stack.push((child, world));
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
                    let cutoff = material.alpha_cutoff().unwrap_or(crate::load::textures::DEFAULT_CUTOFF);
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
