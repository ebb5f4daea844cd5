//! STL, ASCII and binary (stl_io), several solids in one file.

use super::build::{build_mesh, check_indices, mesh_scene, MeshOptions};
use crate::load::LoadError;
use crate::Scene;
use glam::{DVec3, Vec3};
use std::path::Path;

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

pub(crate) fn load_stl(path: &Path, bytes: &[u8], options: &MeshOptions) -> Result<Scene, LoadError> {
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
