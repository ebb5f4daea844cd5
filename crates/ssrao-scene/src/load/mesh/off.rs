//! OFF, COFF and NOFF (vertex colours and normals), read by hand.

use super::build::{build_mesh, mesh_scene, triangulate_polygon, MeshOptions};
use crate::load::common::srgb_to_linear;
use crate::load::LoadError;
use crate::Scene;
use glam::DVec3;
use std::path::Path;

pub(crate) fn load_off(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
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
    // At least "0 0 0\n" a vertex and "3 0 1 2\n" a face.
    let mut positions = Vec::with_capacity(crate::load::common::capacity_for(vertex_count, bytes.len(), 6));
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
    let offset = crate::load::common::far_offset(positions.iter().copied());
    let positions = crate::load::common::shifted(&positions, offset);
    let mut triangles = Vec::with_capacity(crate::load::common::capacity_for(face_count, bytes.len(), 8));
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
