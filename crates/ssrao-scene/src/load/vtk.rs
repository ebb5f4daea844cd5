//! VTK files through the vtkio crate: legacy `.vtk` (ASCII or binary) and the XML formats
//! `.vti` (image data: a volume, its first point scalar), `.vtp` (poly data: polygons and triangle
//! strips) and `.vtu` (unstructured grids: the surface cells, and the boundary of the volume
//! cells: tetrahedra, hexahedra, voxels, wedges, pyramids and their quadratic kinds by their
//! corners), as ParaView, VTK and meshio write them, and their parallel forms (`.pvti`, `.pvtp`,
//! `.pvtu`: pieces in serial files beside them). Lines and vertices are not drawn.

use super::mesh::build::{build_mesh, mesh_scene, triangulate_polygon, MeshOptions};
use super::volume::{volume_scene, VolumeOptions};
use super::{referenced_file, LoadError, References};
use crate::Scene;
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, CellType, DataSet, ElementType, Extent, IOBuffer, Piece, PieceData, VertexNumbers,
};

/// Reads a VTK file of any of the four kinds (`legacy` for `.vtk`, else XML).
pub(super) fn load_vtk(
    path: &Path,
    bytes: &[u8],
    legacy: bool,
    mesh: &MeshOptions,
    volume: &VolumeOptions,
    references: References,
) -> Result<Scene, LoadError> {
    let budget = volume.max_memory.unwrap_or_else(super::volume::default_memory_budget);
    if !legacy {
        check_compressed_arrays(path, bytes, budget)?;
    }
    let vtk = if legacy {
        // Binary legacy files are big-endian, as the format says and VTK writes them.
        vtkio::Vtk::parse_legacy_be(bytes)
    } else {
        vtkio::Vtk::parse_xml(&without_empty_topology(bytes)[..])
    }
    .map_err(|e| LoadError::new(path, format!("VTK: {e}")))?;
    let fail = |message: String| LoadError::new(path, message);
    match vtk.data {
        DataSet::ImageData {
            extent,
            spacing,
            pieces,
            ..
        } => {
            let dims = extent.clone().into_dims().map(|d| d as usize);
            let start = extent_start(&extent);
            let mut data = vec![f32::NAN; super::volume::voxel_count(path, &dims, volume)?];
            for piece in pieces {
                let piece = loaded(path, piece, references, budget)?;
                let piece_dims = piece.extent.clone().into_dims().map(|d| d as usize);
                let offset = [0, 1, 2].map(|a| (extent_start(&piece.extent)[a] - start[a]).max(0) as usize);
                let values = first_scalar(&piece.data, piece_dims.iter().product())
                    .ok_or_else(|| fail("VTK image data has no point scalars".into()))?;
                for k in 0..piece_dims[2] {
                    for j in 0..piece_dims[1] {
                        for i in 0..piece_dims[0] {
                            let (x, y, z) = (i + offset[0], j + offset[1], k + offset[2]);
                            if x < dims[0] && y < dims[1] && z < dims[2] {
                                data[x + dims[0] * (y + dims[1] * z)] =
                                    values[i + piece_dims[0] * (j + piece_dims[1] * k)];
                            }
                        }
                    }
                }
            }
            let spacing = Vec3::from_array(spacing).abs();
            let spacing = if spacing.min_element() > 0.0 {
                spacing
            } else {
                Vec3::ONE
            };
            volume_scene(path, dims, spacing, data, None, volume)
        }
        DataSet::PolyData { pieces, .. } => {
            let mut surface = Surface::default();
            for piece in pieces {
                let piece = loaded(path, piece, references, budget)?;
                let base = surface.add_points(path, &piece.points)?;
                if let Some(polys) = piece.polys {
                    for polygon in cells(polys) {
                        surface.polygon(&polygon, base);
                    }
                }
                if let Some(strips) = piece.strips {
                    for strip in cells(strips) {
                        surface.strip(&strip, base);
                    }
                }
            }
            surface.into_scene(path, mesh)
        }
        DataSet::UnstructuredGrid { pieces, .. } => {
            let mut surface = Surface::default();
            for piece in pieces {
                let piece = loaded(path, piece, references, budget)?;
                let base = surface.add_points(path, &piece.points)?;
                let corners = cells(piece.cells.cell_verts);
                if corners.len() != piece.cells.types.len() {
                    return Err(fail(format!(
                        "VTK: {} cells but {} cell types",
                        corners.len(),
                        piece.cells.types.len()
                    )));
                }
                // Faces of volume cells, keyed by their sorted corners: a face two cells share is
                // inside; the boundary is the faces seen once.
                let mut faces: HashMap<Vec<u64>, (Vec<u64>, DVec3)> = HashMap::new();
                for (cell, kind) in corners.iter().zip(&piece.cells.types) {
                    match cell_shape(*kind) {
                        Shape::Surface(corner_count) => surface.polygon(&cell[..corner_count.min(cell.len())], base),
                        Shape::Strip => surface.strip(cell, base),
                        Shape::Pixel if cell.len() >= 4 => surface.polygon(&[cell[0], cell[1], cell[3], cell[2]], base),
                        Shape::Volume(corner_count, local_faces) if cell.len() >= corner_count => {
                            let centre = cell[..corner_count]
                                .iter()
                                .map(|&v| surface.point(v + base))
                                .sum::<DVec3>()
                                / corner_count as f64;
                            for face in local_faces {
                                let global: Vec<u64> = face.iter().map(|&k| cell[k]).collect();
                                let mut key = global.clone();
                                key.sort_unstable();
                                if faces.remove(&key).is_none() {
                                    faces.insert(key, (global, centre));
                                }
                            }
                        }
                        _ => {}
                    }
                }
                // Each boundary face wound to face away from its cell.
                let mut boundary: Vec<_> = faces.into_values().collect();
                boundary.sort_unstable_by(|a, b| a.0.cmp(&b.0));
                for (mut face, centre) in boundary {
                    let at = |k: usize| surface.point(face[k] + base);
                    let normal: DVec3 = (0..face.len()).map(|k| at(k).cross(at((k + 1) % face.len()))).sum();
                    let middle = (0..face.len()).map(at).sum::<DVec3>() / face.len() as f64;
                    if normal.dot(middle - centre) < 0.0 {
                        face.reverse();
                    }
                    surface.polygon(&face, base);
                }
            }
            surface.into_scene(path, mesh)
        }
        DataSet::StructuredGrid { .. } | DataSet::RectilinearGrid { .. } => Err(fail(
            "VTK structured and rectilinear grids are not read (image data, poly data and unstructured grids are)"
                .into(),
        )),
        DataSet::Field { .. } => Err(fail("the VTK file holds only field data: no geometry".into())),
    }
}

/// The most a zlib stream inflates: 1032 bytes out for each byte in (LZ4's bound is lower).
const MAX_INFLATION: u64 = 1032;

/// Refuses a compressed VTK XML file one of whose data arrays claims in its block header (blocks
/// x block size) more bytes uncompressed than the memory budget allows or than the whole file
/// could inflate to: vtkio allocates the claim before it inflates a byte (a 57 KB file claiming
/// 2 GiB was allocated). Headers of inline (`binary`) and appended (raw or base64) arrays are
/// read; the rest of the file is vtkio's to check.
fn check_compressed_arrays(path: &Path, xml: &[u8], budget: u64) -> Result<(), LoadError> {
    use base64::Engine;
    let text = |range: std::ops::Range<usize>| String::from_utf8_lossy(&xml[range]).into_owned();
    let attribute = |tag: &str, name: &str| tag_attribute(tag, name).map(str::to_owned);
    let Some(file_tag) = find_element(xml, b"VTKFile", 0) else {
        return Ok(());
    };
    let file_tag = text(file_tag..find_from(xml, b">", file_tag).unwrap_or(xml.len()));
    if attribute(&file_tag, "compressor").is_none() {
        return Ok(());
    }
    let word = if attribute(&file_tag, "header_type").as_deref() == Some("UInt64") {
        8
    } else {
        4
    };
    let big_endian = attribute(&file_tag, "byte_order").as_deref() == Some("BigEndian");
    let markup_end = find_element(xml, b"AppendedData", 0).unwrap_or(xml.len());
    // Where appended data starts (after the `_`), and whether it is base64.
    let appended = (markup_end < xml.len()).then(|| {
        let tag_end = find_from(xml, b">", markup_end).unwrap_or(xml.len());
        let raw = attribute(&text(markup_end..tag_end), "encoding").as_deref() == Some("raw");
        (find_from(xml, b"_", tag_end).map_or(xml.len(), |u| u + 1), raw)
    });
    let base64 = |at: usize| -> Option<Vec<u8>> {
        let chars: Vec<u8> = xml
            .get(at..)?
            .iter()
            .copied()
            .filter(|c| !c.is_ascii_whitespace())
            .take(4 * word)
            .collect();
        base64::engine::general_purpose::STANDARD.decode(chars).ok()
    };
    let limit = budget.min(MAX_INFLATION.saturating_mul(xml.len() as u64).saturating_add(1 << 20));
    let mut at = 0;
    while let Some(array) = find_element(&xml[..markup_end], b"DataArray", at) {
        let tag_end = find_from(xml, b">", array).unwrap_or(xml.len());
        let tag = text(array..tag_end);
        at = tag_end;
        let header = match (attribute(&tag, "format").as_deref(), appended) {
            (Some("binary"), _) => base64(tag_end + 1),
            (Some("appended"), Some((start, raw))) => {
                let offset: usize = attribute(&tag, "offset")
                    .and_then(|o| o.trim().parse().ok())
                    .unwrap_or(0);
                let from = start.saturating_add(offset);
                if raw {
                    xml.get(from..from.saturating_add(3 * word)).map(<[u8]>::to_vec)
                } else {
                    base64(from)
                }
            }
            _ => None,
        };
        let Some(header) = header.filter(|h| h.len() >= 3 * word) else {
            continue;
        };
        let number = |k: usize| -> u64 {
            let bytes = &header[k * word..(k + 1) * word];
            let mut value = 0u64;
            for i in 0..word {
                let byte = if big_endian { bytes[i] } else { bytes[word - 1 - i] };
                value = (value << 8) | byte as u64;
            }
            value
        };
        let (blocks, block_size, last_size) = (number(0), number(1), number(2));
        let claimed = if blocks == 0 {
            Some(0)
        } else {
            block_size
                .checked_mul(blocks - 1)
                .and_then(|n| n.checked_add(last_size))
        };
        if claimed.is_none_or(|claimed| claimed > limit) {
            return Err(LoadError::new(
                path,
                format!(
                    "VTK data array at byte {array} claims {} bytes uncompressed ({blocks} blocks of {block_size}); \
                     a {} byte file inflates to at most {}, and the memory budget is {} (--max-memory)",
                    claimed.map_or("more than 2^64".to_string(), |c| c.to_string()),
                    xml.len(),
                    MAX_INFLATION * xml.len() as u64,
                    budget
                ),
            ));
        }
    }
    Ok(())
}

/// Where the first element named `name` starts (its `<`) at or after `from`, read as the XML
/// reader vtkio uses reads it: from each `<` to the next `>` is one tag (a `<` inside it starts
/// no tag; comments run to `-->`), named by what follows the `<` up to white space, `/` or `>`.
/// A byte search is not enough: a `<AppendedData` inside another tag's attributes is no element,
/// and taking it for the appended section left every array after it unchecked (a fuzzing
/// finding).
fn find_element(xml: &[u8], name: &[u8], from: usize) -> Option<usize> {
    let mut at = from;
    while let Some(open) = find_from(xml, b"<", at) {
        if xml[open..].starts_with(b"<!--") {
            at = find_from(xml, b"-->", open + 4).map_or(xml.len(), |end| end + 3);
            continue;
        }
        let rest = &xml[open + 1..];
        let length = rest
            .iter()
            .position(|&c| c.is_ascii_whitespace() || c == b'/' || c == b'>')
            .unwrap_or(rest.len());
        if &rest[..length] == name {
            return Some(open);
        }
        at = find_from(xml, b">", open + 1).map_or(xml.len(), |end| end + 1);
    }
    None
}

/// The value of attribute `name` in the text of a tag, quoted with `'` or `"`, with white space
/// of any kind before the name and around the `=`, as XML allows.
fn tag_attribute<'t>(tag: &'t str, name: &str) -> Option<&'t str> {
    let mut at = 0;
    while let Some(found) = tag[at..].find(name).map(|p| p + at) {
        at = found + name.len();
        let before = tag[..found].chars().next_back();
        if !before.is_some_and(char::is_whitespace) {
            continue;
        }
        let rest = tag[at..].trim_start();
        let Some(rest) = rest.strip_prefix('=') else {
            continue;
        };
        let rest = rest.trim_start();
        // Quoted with ' or " (any other first character: not an attribute vtkio would read).
        let quote = rest.chars().next().filter(|c| matches!(c, '"' | '\''))?;
        return rest[1..].split(quote).next();
    }
    None
}

/// Where `needle` first occurs in `haystack` at or after `from`.
fn find_from(haystack: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    haystack
        .get(from..)?
        .windows(needle.len())
        .position(|w| w == needle)
        .map(|p| p + from)
}

/// `xml` without the empty `Verts`, `Lines`, `Strips` and `Polys` sections of its poly data
/// pieces, which VTK writes into every `.vtp` (`NumberOfVerts="0"`) and vtkio 0.7.0-rc2 cannot
/// read when compressed (it sizes the output of a zero-block array with `blocks - 1`). Nothing
/// else changes: appended data is addressed by offsets into its own section, which stays.
fn without_empty_topology(xml: &[u8]) -> std::borrow::Cow<'_, [u8]> {
    let find = find_from;
    // The markup ends where appended binary data begins.
    let markup_end = find(xml, b"<AppendedData", 0).unwrap_or(xml.len());
    let mut removed: Vec<std::ops::Range<usize>> = Vec::new();
    let mut at = 0;
    while let Some(piece) = find(&xml[..markup_end], b"<Piece", at) {
        let tag_end = find(&xml[..markup_end], b">", piece).unwrap_or(markup_end);
        let piece_end = find(&xml[..markup_end], b"</Piece>", tag_end).unwrap_or(markup_end);
        let tag = String::from_utf8_lossy(&xml[piece..tag_end]);
        for section in ["Verts", "Lines", "Strips", "Polys"] {
            let empty = tag.split_once(&format!("NumberOf{section}=")).is_some_and(|(_, rest)| {
                let digits: String = rest
                    .trim_start_matches(['"', '\''])
                    .chars()
                    .take_while(char::is_ascii_digit)
                    .collect();
                digits.parse::<u64>() == Ok(0)
            });
            let open = format!("<{section}>");
            let close = format!("</{section}>");
            if let (true, Some(start)) = (empty, find(&xml[..piece_end], open.as_bytes(), tag_end)) {
                if let Some(end) = find(&xml[..piece_end], close.as_bytes(), start) {
                    removed.push(start..end + close.len());
                }
            }
        }
        at = piece_end.max(piece + 1);
    }
    if removed.is_empty() {
        return std::borrow::Cow::Borrowed(xml);
    }
    removed.sort_by_key(|r| r.start);
    let mut out = Vec::with_capacity(xml.len());
    let mut from = 0;
    for range in removed {
        // Sections found inside one another (a malformed file: `<Polys><Verts></Verts></Polys>`)
        // overlap: what is already cut is not cut again.
        if range.start >= from {
            out.extend_from_slice(&xml[from..range.start]);
        }
        from = from.max(range.end);
    }
    out.extend_from_slice(&xml[from..]);
    std::borrow::Cow::Owned(out)
}

/// The data of `piece`: inline, or (parallel formats: `.pvtu`, `.pvtp`, `.pvti`) in the serial
/// file it names beside `path` (where `references` allows), read as the serial files are.
fn loaded<P: PieceData>(path: &Path, piece: Piece<P>, references: References, budget: u64) -> Result<P, LoadError> {
    match piece {
        Piece::Source(name, _) => {
            let piece_path =
                referenced_file(path, Path::new(&name), references).map_err(|e| LoadError::new(path, e))?;
            let bytes = super::read_bytes(&piece_path)?;
            check_compressed_arrays(&piece_path, &bytes, budget)?;
            let vtk = vtkio::Vtk::parse_xml(&without_empty_topology(&bytes)[..])
                .map_err(|e| LoadError::new(&piece_path, format!("VTK piece of {}: {e}", path.display())))?;
            P::from_data_set(vtk.data, Some(&piece_path))
                .map_err(|e| LoadError::new(&piece_path, format!("VTK piece of {}: {e}", path.display())))
        }
        other => other
            .into_loaded_piece_data(Some(path))
            .map_err(|e| LoadError::new(path, format!("VTK: cannot load a piece: {e}"))),
    }
}

/// The first index of each axis of `extent` (0 for legacy dimensions).
fn extent_start(extent: &Extent) -> [i64; 3] {
    match extent {
        Extent::Dims(_) => [0; 3],
        Extent::Ranges(ranges) => ranges.clone().map(|r| *r.start() as i64),
    }
}

/// The first component of the first scalar array of `data` over `count` points (point data, else
/// cell data), as f32.
fn first_scalar(data: &Attributes, count: usize) -> Option<Vec<f32>> {
    data.point.iter().chain(&data.cell).find_map(|attribute| {
        let Attribute::DataArray(array) = attribute else {
            return None;
        };
        let components = match &array.elem {
            ElementType::Scalars { num_comp, .. } => *num_comp as usize,
            ElementType::Generic(n) => *n as usize,
            _ => return None,
        };
        let values: Vec<f32> = array.data.cast_into::<f32>()?;
        (components >= 1 && values.len() >= count * components)
            .then(|| values.iter().step_by(components).take(count).copied().collect())
    })
}

/// The corner lists of `cells` (either layout).
fn cells(cells: VertexNumbers) -> Vec<Vec<u64>> {
    let (connectivity, offsets) = cells.into_xml();
    // Offsets are cell ends; legacy files of version 5 list cell starts and the end (a leading
    // 0, one more than the cells), which vtkio passes on as they are.
    let ends = offsets.strip_prefix(&[0]).unwrap_or(&offsets);
    let mut start = 0usize;
    ends.iter()
        .map(|&end| {
            let end = (end as usize).clamp(start, connectivity.len());
            let cell = connectivity[start..end].to_vec();
            start = end;
            cell
        })
        .collect()
}

/// How a cell type is drawn.
enum Shape {
    /// A polygon of its first `n` corners (all corners: `usize::MAX`).
    Surface(usize),
    /// A triangle strip.
    Strip,
    /// A pixel: a quad whose corners run in x, then y (0 1 3 2 around it).
    Pixel,
    /// A volume cell of `n` corners with these faces (corner numbers).
    Volume(usize, &'static [&'static [usize]]),
    /// Not drawn (vertices, lines, polyhedra).
    Skipped,
}

const TETRA: &[&[usize]] = &[&[0, 1, 3], &[1, 2, 3], &[2, 0, 3], &[0, 2, 1]];
const HEXAHEDRON: &[&[usize]] = &[
    &[0, 4, 7, 3],
    &[1, 2, 6, 5],
    &[0, 1, 5, 4],
    &[3, 7, 6, 2],
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
];
const VOXEL: &[&[usize]] = &[
    &[0, 2, 6, 4],
    &[1, 5, 7, 3],
    &[0, 4, 5, 1],
    &[2, 3, 7, 6],
    &[0, 1, 3, 2],
    &[4, 6, 7, 5],
];
const WEDGE: &[&[usize]] = &[&[0, 1, 2], &[3, 5, 4], &[0, 3, 4, 1], &[1, 4, 5, 2], &[2, 5, 3, 0]];
const PYRAMID: &[&[usize]] = &[&[0, 3, 2, 1], &[0, 1, 4], &[1, 2, 4], &[2, 3, 4], &[3, 0, 4]];

fn cell_shape(kind: CellType) -> Shape {
    match kind {
        CellType::Triangle | CellType::QuadraticTriangle | CellType::BiquadraticTriangle => Shape::Surface(3),
        CellType::Quad | CellType::QuadraticQuad | CellType::BiquadraticQuad | CellType::QuadraticLinearQuad => {
            Shape::Surface(4)
        }
        CellType::Polygon => Shape::Surface(usize::MAX),
        CellType::Pixel => Shape::Pixel,
        CellType::TriangleStrip => Shape::Strip,
        CellType::Tetra | CellType::QuadraticTetra => Shape::Volume(4, TETRA),
        CellType::Hexahedron | CellType::QuadraticHexahedron | CellType::TriquadraticHexahedron => {
            Shape::Volume(8, HEXAHEDRON)
        }
        CellType::Voxel => Shape::Volume(8, VOXEL),
        CellType::Wedge | CellType::QuadraticWedge | CellType::QuadraticLinearWedge => Shape::Volume(6, WEDGE),
        CellType::Pyramid | CellType::QuadraticPyramid => Shape::Volume(5, PYRAMID),
        _ => Shape::Skipped,
    }
}

/// Triangles gathered from the pieces of a file, its points kept in f64 until the file is
/// recentred.
#[derive(Default)]
struct Surface {
    points: Vec<DVec3>,
    /// Polygons as indices into `points`, triangulated once the points are final.
    polygons: Vec<Vec<u32>>,
    triangles: Vec<[u32; 3]>,
}

impl Surface {
    /// Appends a piece's points; returns the index of its first.
    fn add_points(&mut self, path: &Path, points: &IOBuffer) -> Result<u64, LoadError> {
        let base = self.points.len() as u64;
        let values: Vec<f64> = points
            .cast_into::<f64>()
            .ok_or_else(|| LoadError::new(path, "VTK points are not numbers"))?;
        self.points
            .extend(values.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])));
        Ok(base)
    }

    fn point(&self, index: u64) -> DVec3 {
        self.points.get(index as usize).copied().unwrap_or(DVec3::ZERO)
    }

    fn polygon(&mut self, corners: &[u64], base: u64) {
        if corners.len() >= 3 {
            self.polygons.push(
                corners
                    .iter()
                    .map(|&v| (v + base).min(u32::MAX as u64) as u32)
                    .collect(),
            );
        }
    }

    fn strip(&mut self, corners: &[u64], base: u64) {
        let corners: Vec<u32> = corners
            .iter()
            .map(|&v| (v + base).min(u32::MAX as u64) as u32)
            .collect();
        for k in 0..corners.len().saturating_sub(2) {
            let [a, b, c] = [corners[k], corners[k + 1], corners[k + 2]];
            self.triangles.push(if k % 2 == 0 { [a, b, c] } else { [b, a, c] });
        }
    }

    fn into_scene(mut self, path: &Path, options: &MeshOptions) -> Result<Scene, LoadError> {
        let offset = crate::load::common::far_offset(self.points.iter().copied());
        let positions = crate::load::common::shifted(&self.points, offset);
        for polygon in &self.polygons {
            triangulate_polygon(&positions, polygon, &mut self.triangles);
        }
        super::mesh::build::check_indices(path, &self.triangles, positions.len())?;
        if self.triangles.is_empty() {
            return Err(LoadError::new(
                path,
                "the VTK file has no polygons or surface cells to draw",
            ));
        }
        Ok(mesh_scene(
            path,
            vec![build_mesh(
                positions,
                None,
                Vec::new(),
                self.triangles,
                options.color,
                options,
            )],
            offset,
        ))
    }
}

#[cfg(test)]
mod tests {
    /// Found by the `meshes` fuzz target: a compressed array's header claimed 2 GiB, which vtkio
    /// allocated before inflating. Raw and base64 appended headers and inline ones are read; a
    /// real file's pass.
    #[test]
    fn a_compressed_array_claiming_more_than_the_file_inflates_to_is_refused() {
        use base64::Engine;
        let header = |words: [u32; 4]| words.iter().flat_map(|w| w.to_le_bytes()).collect::<Vec<u8>>();
        let bomb = header([1, 1 << 31, 1 << 31, 10]);
        let vtp = |array: &str, appended: &[u8]| {
            let mut xml = format!(
                "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\" header_type=\"UInt32\" \
                 compressor=\"vtkZLibDataCompressor\"><PolyData><Piece NumberOfPoints=\"1\"><Points>{array}</Points>\
                 </Piece></PolyData>"
            )
            .into_bytes();
            xml.extend(appended);
            xml.extend(b"</VTKFile>");
            xml
        };
        let appended = "<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/>";
        let mut raw = b"<AppendedData encoding=\"raw\">_".to_vec();
        raw.extend(&bomb);
        raw.extend([0u8; 10]);
        raw.extend(b"</AppendedData>");
        let encoded = base64::engine::general_purpose::STANDARD.encode(&bomb);
        let base64 = format!("<AppendedData encoding=\"base64\">_{encoded}AAAA</AppendedData>").into_bytes();
        let inline = format!(
            "<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"binary\">\n  {encoded}AAAA</DataArray>"
        );
        for (name, file) in [
            ("raw", vtp(appended, &raw)),
            ("base64", vtp(appended, &base64)),
            ("inline", vtp(&inline, b"")),
        ] {
            let error = check_compressed_arrays(Path::new("b.vtp"), &file, 1 << 40)
                .unwrap_err()
                .to_string();
            assert!(
                error.contains("claims 2147483648 bytes uncompressed (1 blocks of 2147483648)"),
                "{name}: {error}"
            );
        }
        // Found by the fuzz target: a `<AppendedData` inside another tag's attributes was taken
        // for the appended section, so no array after it was checked. Attributes may also be
        // separated by any white space, with white space around the `=`.
        let hidden = String::from_utf8(vtp(appended, &base64))
            .unwrap()
            .replace(
                "NumberOfPoints=\"1\"",
                "NumberOfPoints=\"1\" NumberOfVert<AppendedDatas=\"0\"",
            )
            .replace(" format=\"appended\"", "\n\tformat = \"appended\"");
        assert!(hidden.contains("\tformat = "));
        let error = check_compressed_arrays(Path::new("h.vtp"), hidden.as_bytes(), 1 << 40)
            .unwrap_err()
            .to_string();
        assert!(error.contains("claims 2147483648 bytes"), "{error}");
        // Found by the fuzz target: an attribute whose value starts with a multi-byte character
        // (it was sliced inside the character).
        let odd = "<VTKFile compressor=\u{fffd}x\u{fffd} header_type=\u{fffd}U\u{fffd}><DataArray format=\u{fffd}b\u{fffd}>AAAA</DataArray></VTKFile>";
        check_compressed_arrays(Path::new("q.vtp"), odd.as_bytes(), 1 << 40).unwrap();
        // The same header within budget and within what the file could inflate to passes, and so
        // do VTK's own compressed files.
        let small = header([2, 64, 64, 10]);
        let encoded = base64::engine::general_purpose::STANDARD.encode(&small);
        let file = vtp(
            appended,
            format!("<AppendedData encoding=\"base64\">_{encoded}AAAA</AppendedData>").as_bytes(),
        );
        check_compressed_arrays(Path::new("s.vtp"), &file, 1 << 40).unwrap();
        let error = check_compressed_arrays(Path::new("s.vtp"), &file, 100)
            .unwrap_err()
            .to_string();
        assert!(error.contains("memory budget is 100"), "{error}");
        for file in ["ball_tets.vtu", "skull16.vti", "skull16_iso.vtp"] {
            let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../tests/data/vtk")
                .join(file);
            check_compressed_arrays(&path, &std::fs::read(&path).unwrap(), 1 << 30).unwrap();
        }
    }

    use super::{check_compressed_arrays, without_empty_topology};
    use std::path::Path;

    /// Found by the `meshes` fuzz target: nested empty sections once sliced backwards (a panic).
    #[test]
    fn nested_empty_sections_are_cut_once() {
        let xml = b"<Piece NumberOfVerts=\"0\" NumberOfPolys=\"0\"><Polys>a<Verts>b</Verts>c</Polys>d</Piece>";
        assert_eq!(
            &without_empty_topology(xml)[..],
            b"<Piece NumberOfVerts=\"0\" NumberOfPolys=\"0\">d</Piece>"
        );
        let overlapping = b"<Piece NumberOfVerts=\"0\" NumberOfPolys=\"0\"><Polys><Verts></Polys></Verts>e</Piece>";
        assert_eq!(
            &without_empty_topology(overlapping)[..],
            b"<Piece NumberOfVerts=\"0\" NumberOfPolys=\"0\">e</Piece>"
        );
    }
}
