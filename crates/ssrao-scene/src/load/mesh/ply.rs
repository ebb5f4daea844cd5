//! PLY (ply-rs-bw): vertex colours, per-vertex texture coordinates with a `TextureFile`
//! comment; a file of vertices without faces is a point cloud.

use super::build::{build_textured_mesh, check_indices, mesh_scene, triangulate_polygon, MeshOptions, Surface};
use crate::load::common::srgb_to_linear;
use crate::load::LoadError;
use crate::Scene;
use glam::DVec3;
use std::path::Path;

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

pub(crate) fn load_ply(
    path: &Path,
    bytes: &[u8],
    options: &MeshOptions,
    references: crate::load::References,
) -> Result<Scene, LoadError> {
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
        return crate::load::points::point_scene(path, &positions, radii, colors, options.point_radius, options.color);
    }
    let offset = crate::load::common::far_offset(positions.iter().copied());
    let positions = crate::load::common::shifted(&positions, offset);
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
    let texture_file = match header
        .comments
        .iter()
        .find_map(|c| c.trim().strip_prefix("TextureFile"))
    {
        Some(name) => crate::load::textures::texture_path(path, name, references)
            .map_err(|message| LoadError::new(path, format!("PLY texture {message}")))?,
        None => None,
    };
    let surface = match texture_file {
        Some(file) if uvs.len() == positions.len() => {
            use crate::load::textures::{ImageJob, ImageSource, MaskRule};
            let mut textures = crate::load::textures::TextureCache::default();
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
