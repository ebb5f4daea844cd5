//! The files `ssrao bake` writes: meshes with AO per vertex (PLY, OBJ, glTF binary) and
//! molecules with AO per atom (PDB with AO in the B-factor column, CSV).
//!
//! Every writer builds the file in memory and hands it to [`crate::output::write_bytes`], which
//! puts it in place whole or not at all. The mesh writers are written out here rather than
//! through ply-rs-bw or gltf-json: ply-rs-bw keeps a map per vertex (hundreds of bytes each, for
//! a million-vertex bake), and gltf-json writes a custom attribute (`_AO`) only with its
//! `extras` feature, which the loader does not otherwise need.

use glam::{DVec3, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// A mesh as written: the scene's meshes merged, in the file's coordinates.
pub struct BakedMesh {
    /// Positions in the file's coordinates (the scene's plus its offset).
    pub positions: Vec<Vec3>,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// Triangles, indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// AO per vertex in `[0, 1]`, 1 open.
    pub ao: Vec<f32>,
}

/// Mesh file kinds `ssrao bake` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Binary little-endian PLY: `red green blue` (uchar) and `ao` (float) per vertex.
    Ply,
    /// Wavefront OBJ with `v x y z r g b` vertex colours.
    Obj,
    /// glTF binary: `COLOR_0` and `_AO` per vertex.
    Glb,
}

/// Molecule file kinds `ssrao bake` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AtomFormat {
    /// The input PDB with 100 x AO in the B-factor column.
    Pdb,
    /// The input mmCIF with 100 x AO as `_atom_site.B_iso_or_equiv`.
    Mmcif,
    /// One line per atom with its AO.
    Csv,
}

/// What `-o` asks for, by its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BakeFormat {
    /// A mesh file.
    Mesh(MeshFormat),
    /// A molecule file.
    Atoms(AtomFormat),
}

impl BakeFormat {
    /// The format of an output path, or why there is none.
    pub fn of(path: &Path) -> Result<BakeFormat, String> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        Ok(match extension.as_str() {
            "ply" => BakeFormat::Mesh(MeshFormat::Ply),
            "obj" => BakeFormat::Mesh(MeshFormat::Obj),
            "glb" => BakeFormat::Mesh(MeshFormat::Glb),
            "pdb" | "ent" => BakeFormat::Atoms(AtomFormat::Pdb),
            "cif" | "mmcif" => BakeFormat::Atoms(AtomFormat::Mmcif),
            "csv" => BakeFormat::Atoms(AtomFormat::Csv),
            _ => {
                return Err(format!(
                    "{}: a baked file is .ply, .obj or .glb (meshes) or .pdb, .cif or .csv (molecules)",
                    path.display()
                ))
            }
        })
    }
}

/// The grey of an AO value as an 8-bit colour channel.
fn grey(ao: f32) -> u8 {
    (ao.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// The mesh in `format`.
pub fn mesh_bytes(mesh: &BakedMesh, format: MeshFormat, comment: &str) -> Vec<u8> {
    match format {
        MeshFormat::Ply => ply(mesh, comment),
        MeshFormat::Obj => obj(mesh, comment).into_bytes(),
        MeshFormat::Glb => glb(mesh, comment),
    }
}

fn ply(mesh: &BakedMesh, comment: &str) -> Vec<u8> {
    let mut header = String::from("ply\nformat binary_little_endian 1.0\n");
    for line in comment.lines() {
        let _ = writeln!(header, "comment {line}");
    }
    let _ = write!(
        header,
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n\
         property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty float ao\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    );
    let mut bytes = header.into_bytes();
    bytes.reserve(mesh.positions.len() * 31 + mesh.triangles.len() * 13);
    for ((p, n), &ao) in mesh.positions.iter().zip(&mesh.normals).zip(&mesh.ao) {
        for value in p.to_array().into_iter().chain(n.to_array()) {
            bytes.extend_from_slice(&value.to_le_bytes());
        }
        bytes.extend_from_slice(&[grey(ao); 3]);
        bytes.extend_from_slice(&ao.to_le_bytes());
    }
    for triangle in &mesh.triangles {
        bytes.push(3);
        for &index in triangle {
            bytes.extend_from_slice(&(index as i32).to_le_bytes());
        }
    }
    bytes
}

fn obj(mesh: &BakedMesh, comment: &str) -> String {
    let mut text = String::with_capacity(mesh.positions.len() * 80 + mesh.triangles.len() * 40);
    for line in comment.lines() {
        let _ = writeln!(text, "# {line}");
    }
    for (p, &ao) in mesh.positions.iter().zip(&mesh.ao) {
        let _ = writeln!(text, "v {} {} {} {ao:.4} {ao:.4} {ao:.4}", p.x, p.y, p.z);
    }
    for n in &mesh.normals {
        let _ = writeln!(text, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z);
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        let _ = writeln!(text, "f {a}//{a} {b}//{b} {c}//{c}");
    }
    text
}

fn glb(mesh: &BakedMesh, comment: &str) -> Vec<u8> {
    let count = mesh.positions.len();
    let mut bin: Vec<u8> = Vec::with_capacity(count * 40 + mesh.triangles.len() * 12);
    let mut views = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, data: &mut dyn Iterator<Item = f32>, target: u32| {
        let start = bin.len();
        data.for_each(|v| bin.extend_from_slice(&v.to_le_bytes()));
        views.push(
            serde_json::json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": target}),
        );
    };
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    push_view(
        &mut bin,
        &mut mesh.positions.iter().flat_map(|p| p.to_array()),
        ARRAY_BUFFER,
    );
    push_view(
        &mut bin,
        &mut mesh.normals.iter().flat_map(|n| n.to_array()),
        ARRAY_BUFFER,
    );
    push_view(&mut bin, &mut mesh.ao.iter().flat_map(|&a| [a; 3]), ARRAY_BUFFER);
    push_view(&mut bin, &mut mesh.ao.iter().copied(), ARRAY_BUFFER);
    let start = bin.len();
    for t in &mesh.triangles {
        for &index in t {
            bin.extend_from_slice(&index.to_le_bytes());
        }
    }
    views.push(serde_json::json!({"buffer": 0, "byteOffset": start, "byteLength": bin.len() - start, "target": ELEMENT_ARRAY_BUFFER}));
    let (min, max) = mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    const FLOAT: u32 = 5126;
    const UNSIGNED_INT: u32 = 5125;
    let json = serde_json::json!({
        "asset": {"version": "2.0", "generator": format!("ssrao {}", env!("CARGO_PKG_VERSION")), "extras": {"ssrao": comment}},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "COLOR_0": 2, "_AO": 3},
            "indices": 4,
            "mode": 4
        }]}],
        "accessors": [
            {"bufferView": 0, "componentType": FLOAT, "count": count, "type": "VEC3", "min": min.to_array(), "max": max.to_array()},
            {"bufferView": 1, "componentType": FLOAT, "count": count, "type": "VEC3"},
            {"bufferView": 2, "componentType": FLOAT, "count": count, "type": "VEC3"},
            {"bufferView": 3, "componentType": FLOAT, "count": count, "type": "SCALAR"},
            {"bufferView": 4, "componentType": UNSIGNED_INT, "count": mesh.triangles.len() * 3, "type": "SCALAR"},
        ],
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut json = serde_json::to_vec(&json).unwrap_or_default();
    // Chunks are padded to four bytes: JSON with spaces, the binary chunk with zeros.
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut bytes = Vec::with_capacity(total);
    bytes.extend_from_slice(b"glTF");
    bytes.extend_from_slice(&2u32.to_le_bytes());
    bytes.extend_from_slice(&(total as u32).to_le_bytes());
    bytes.extend_from_slice(&(json.len() as u32).to_le_bytes());
    bytes.extend_from_slice(b"JSON");
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    bytes.extend_from_slice(b"BIN\0");
    bytes.extend_from_slice(&bin);
    bytes
}

/// Finds the atom drawn at a file position: spheres by their centres, in cells of 1 unit.
pub struct AtomIndex {
    cells: std::collections::HashMap<[i64; 3], Vec<u32>>,
    centres: Vec<DVec3>,
}

/// How far a file's coordinates may be from the drawn centre (f32 rounding of the loader).
const MATCH_DISTANCE: f64 = 2e-3;

impl AtomIndex {
    /// The index of `centres` (in the file's coordinates).
    pub fn new(centres: Vec<DVec3>) -> AtomIndex {
        let mut cells: std::collections::HashMap<[i64; 3], Vec<u32>> = std::collections::HashMap::new();
        for (i, c) in centres.iter().enumerate() {
            cells.entry(cell(*c)).or_default().push(i as u32);
        }
        AtomIndex { cells, centres }
    }

    /// The atom within [`MATCH_DISTANCE`] of `p`, if any.
    pub fn find(&self, p: DVec3) -> Option<usize> {
        let [x, y, z] = cell(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &i in self.cells.get(&[x + dx, y + dy, z + dz]).into_iter().flatten() {
                        let d = self.centres[i as usize].distance(p);
                        if d <= MATCH_DISTANCE && best.is_none_or(|(b, _)| d < b) {
                            best = Some((d, i as usize));
                        }
                    }
                }
            }
        }
        best.map(|(_, i)| i)
    }
}

fn cell(p: DVec3) -> [i64; 3] {
    p.to_array().map(|v| v.floor() as i64)
}

/// The coordinates of a PDB ATOM/HETATM record (columns 31-54), if it is one and they parse.
fn record_position(line: &str) -> Option<DVec3> {
    if !(line.starts_with("ATOM  ") || line.starts_with("HETATM")) {
        return None;
    }
    let field = |range: std::ops::Range<usize>| line.get(range)?.trim().parse::<f64>().ok();
    Some(DVec3::new(field(30..38)?, field(38..46)?, field(46..54)?))
}

/// The PDB text with the B-factor column (61-66) of every atom of the first model replaced by
/// 100 x its AO (atoms not drawn — water, hydrogens left out, other models — get 0.00), every
/// other byte kept; and the number of atom records that matched no drawn atom.
pub fn pdb_with_ao(text: &str, atoms: &AtomIndex, ao: &[f32]) -> (String, usize) {
    let mut out = String::with_capacity(text.len());
    let mut unmatched = 0;
    let mut later_model = false;
    for line in text.split_inclusive('\n') {
        let (body, end) = match line.strip_suffix("\r\n").or_else(|| line.strip_suffix('\n')) {
            Some(body) => (body, &line[body.len()..]),
            None => (line, ""),
        };
        if body.starts_with("ENDMDL") {
            later_model = true;
        }
        let Some(position) = record_position(body).filter(|_| body.len() < 60 || body.is_char_boundary(60)) else {
            out.push_str(line);
            continue;
        };
        let atom = if later_model { None } else { atoms.find(position) };
        if atom.is_none() {
            unmatched += 1;
        }
        let value = atom.map_or(0.0, |i| 100.0 * ao[i]);
        let head = body.get(..60).unwrap_or(body);
        out.push_str(head);
        // A short record gains the occupancy's columns as spaces.
        out.extend(std::iter::repeat_n(' ', 60 - head.len()));
        let column = format!("{value:6.2}");
        match body.get(66..) {
            Some(rest) => {
                out.push_str(&column);
                out.push_str(rest);
            }
            None => {
                // A short line gains the column (and the occupancy's padding before it).
                out.push_str(&column);
            }
        }
        out.push_str(end);
    }
    (out, unmatched)
}

/// A CSV of the atoms of a PDB text (first model) with their AO: record, serial, atom name,
/// residue, chain, residue number, insertion code, x, y, z, AO (empty where not drawn).
pub fn pdb_csv(text: &str, atoms: &AtomIndex, ao: &[f32]) -> String {
    let mut out = String::from(CSV_HEADER);
    for line in text.lines() {
        if line.starts_with("ENDMDL") {
            break;
        }
        let Some(position) = record_position(line) else {
            continue;
        };
        let field = |range: std::ops::Range<usize>| line.get(range).unwrap_or("").trim().replace(',', ";");
        let identity = [0..6, 6..11, 12..16, 17..20, 21..22, 22..26, 26..27].map(field);
        csv_row(&mut out, &identity, position, atoms, ao);
    }
    out
}

/// One row of [`CSV_HEADER`]: the atom's identity columns, its position and its AO (empty where
/// it is not drawn).
fn csv_row(out: &mut String, identity: &[String; 7], position: DVec3, atoms: &AtomIndex, ao: &[f32]) {
    let value = atoms
        .find(position)
        .map(|i| format!("{:.4}", ao[i]))
        .unwrap_or_default();
    let _ = writeln!(
        out,
        "{},{},{},{},{value}",
        identity.join(","),
        position.x,
        position.y,
        position.z
    );
}

/// The columns of [`pdb_csv`] and [`mmcif_csv`].
const CSV_HEADER: &str = "record,serial,atom,residue,chain,resseq,icode,x,y,z,ao\n";

/// One value of an mmCIF loop row: its line and byte span there.
#[derive(Clone, Copy, Debug)]
struct Token {
    line: usize,
    start: usize,
    end: usize,
}

/// The `_atom_site` loop of an mmCIF text: the text's lines (with their endings), the loop's
/// column names and each row's values.
struct AtomSite<'a> {
    lines: Vec<&'a str>,
    columns: Vec<&'a str>,
    rows: Vec<Vec<Token>>,
}

impl AtomSite<'_> {
    /// The value of `row` in column `name`, unquoted.
    fn value(&self, row: &[Token], name: &str) -> Option<&str> {
        let column = self.columns.iter().position(|c| c.eq_ignore_ascii_case(name))?;
        let token = row[column];
        let text = &self.lines[token.line][token.start..token.end];
        let quoted = text.len() >= 2 && (text.starts_with('\'') || text.starts_with('"')) && text.ends_with(&text[..1]);
        Some(if quoted { &text[1..text.len() - 1] } else { text })
    }

    /// The position of `row`, if its coordinates parse.
    fn position(&self, row: &[Token]) -> Option<DVec3> {
        let coordinate = |axis: &str| self.value(row, &format!("Cartn_{axis}"))?.parse::<f64>().ok();
        Some(DVec3::new(coordinate("x")?, coordinate("y")?, coordinate("z")?))
    }

    /// Whether `row` is of the first model (every row is, where the file numbers none).
    fn in_first_model(&self, row: &[Token]) -> bool {
        let model = |row: &[Token]| self.value(row, "pdbx_PDB_model_num");
        self.rows.first().is_none_or(|first| model(first) == model(row))
    }
}

/// The line without its ending.
fn line_body(line: &str) -> &str {
    line.strip_suffix('\n')
        .map_or(line, |l| l.strip_suffix('\r').unwrap_or(l))
}

/// The values of one line of a loop: quoted (a quote closes where white space or the line's end
/// follows it) or bare; `Err` at a text field (a line opening with `;`).
fn line_tokens(body: &str, line: usize) -> Result<Vec<Token>, String> {
    if body.starts_with(';') {
        return Err(format!("line {}: a text field in _atom_site", line + 1));
    }
    let bytes = body.as_bytes();
    let mut tokens = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if bytes[i] == b'\'' || bytes[i] == b'"' {
            let quote = bytes[i];
            i += 1;
            while i < bytes.len() && !(bytes[i] == quote && bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace())) {
                i += 1;
            }
            i = (i + 1).min(bytes.len());
        } else {
            while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
                i += 1;
            }
        }
        tokens.push(Token { line, start, end: i });
    }
    Ok(tokens)
}

/// Finds and reads the `_atom_site` loop.
fn atom_site(text: &str) -> Result<AtomSite<'_>, String> {
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let mut i = 0;
    let header = loop {
        let Some(line) = lines.get(i) else {
            return Err("no _atom_site loop".into());
        };
        let next = lines.get(i + 1).map(|l| line_body(l).trim_start());
        if line_body(line).trim() == "loop_" && next.is_some_and(|n| n.starts_with("_atom_site.")) {
            break i + 1;
        }
        i += 1;
    };
    let mut columns = Vec::new();
    let mut i = header;
    while let Some(name) = lines
        .get(i)
        .and_then(|l| line_body(l).trim().strip_prefix("_atom_site."))
    {
        columns.push(name.trim());
        i += 1;
    }
    let mut rows = Vec::new();
    let mut row = Vec::new();
    while let Some(line) = lines.get(i) {
        let body = line_body(line);
        let start = body.trim_start();
        if start.starts_with("loop_") || start.starts_with("data_") || start.starts_with('#') || start.starts_with('_')
        {
            break;
        }
        for token in line_tokens(body, i)? {
            row.push(token);
            if row.len() == columns.len() {
                rows.push(std::mem::take(&mut row));
            }
        }
        i += 1;
    }
    if !row.is_empty() {
        return Err(format!("the _atom_site loop ends inside a row (line {i})"));
    }
    Ok(AtomSite { lines, columns, rows })
}

/// The mmCIF text with every atom's `_atom_site.B_iso_or_equiv` of the first model replaced by
/// 100 x its AO (atoms not drawn get 0.00), every other byte kept; and the number of rows that
/// matched no drawn atom.
pub fn mmcif_with_ao(text: &str, atoms: &AtomIndex, ao: &[f32]) -> Result<(String, usize), String> {
    let site = atom_site(text)?;
    let b_column = site
        .columns
        .iter()
        .position(|c| c.eq_ignore_ascii_case("B_iso_or_equiv"))
        .ok_or("the _atom_site loop has no B_iso_or_equiv column")?;
    // Per line, the replacements in it, left to right.
    let mut edits: Vec<Vec<(Token, String)>> = vec![Vec::new(); site.lines.len()];
    let mut unmatched = 0;
    for row in &site.rows {
        let atom = site
            .position(row)
            .filter(|_| site.in_first_model(row))
            .and_then(|p| atoms.find(p));
        if atom.is_none() {
            unmatched += 1;
        }
        let token = row[b_column];
        edits[token.line].push((token, format!("{:.2}", atom.map_or(0.0, |i| 100.0 * ao[i]))));
    }
    let mut out = String::with_capacity(text.len());
    for (line, line_edits) in site.lines.iter().zip(&edits) {
        let mut at = 0;
        for (token, value) in line_edits {
            out.push_str(&line[at..token.start]);
            out.push_str(value);
            at = token.end;
        }
        out.push_str(&line[at..]);
    }
    Ok((out, unmatched))
}

/// A CSV of the atoms of an mmCIF text (first model) with their AO, in the columns of
/// [`pdb_csv`] (the author's chain, residue and numbering where the file has them).
pub fn mmcif_csv(text: &str, atoms: &AtomIndex, ao: &[f32]) -> Result<String, String> {
    let site = atom_site(text)?;
    let mut out = String::from(CSV_HEADER);
    for row in site.rows.iter().filter(|row| site.in_first_model(row)) {
        let field = |names: &[&str]| {
            let value = names.iter().find_map(|n| site.value(row, n)).unwrap_or("");
            if value == "?" || value == "." {
                String::new()
            } else {
                value.replace(',', ";")
            }
        };
        let Some(position) = site.position(row) else {
            continue;
        };
        let identity = [
            &["group_PDB"][..],
            &["id"],
            &["auth_atom_id", "label_atom_id"],
            &["auth_comp_id", "label_comp_id"],
            &["auth_asym_id", "label_asym_id"],
            &["auth_seq_id", "label_seq_id"],
            &["pdbx_PDB_ins_code"],
        ]
        .map(field);
        csv_row(&mut out, &identity, position, atoms, ao);
    }
    Ok(out)
}

/// A CSV of the drawn atoms (any molecule format): index, centre, radius, AO.
pub fn atoms_csv(centres: &[DVec3], radii: &[f32], ao: &[f32]) -> String {
    let mut out = String::from("atom,x,y,z,radius,ao\n");
    for (i, ((c, r), a)) in centres.iter().zip(radii).zip(ao).enumerate() {
        let _ = writeln!(out, "{i},{:.4},{:.4},{:.4},{r},{a:.4}", c.x, c.y, c.z);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_b_factor_column_alone_changes() {
        let text = "HEADER    TEST\n\
ATOM      1  N   THR A   1      17.047  14.099   3.625  1.00 13.79           N  \n\
ATOM      2  CA  THR A   1      16.967  12.784   4.338  1.00 10.80           C\n\
HETATM    3  O   HOH A   2       1.000   2.000   3.000  1.00 20.00           O  \n\
END\n";
        let atoms = AtomIndex::new(vec![
            DVec3::new(17.047, 14.099, 3.625),
            DVec3::new(16.967, 12.784, 4.338),
        ]);
        let (out, unmatched) = pdb_with_ao(text, &atoms, &[0.25, 0.875]);
        assert_eq!(unmatched, 1);
        let (a, b): (Vec<&str>, Vec<&str>) = (text.lines().collect(), out.lines().collect());
        assert_eq!(a.len(), b.len());
        for (before, after) in a.iter().zip(&b) {
            assert_eq!(before.len(), after.len());
            assert_eq!(before.get(..60), after.get(..60));
            assert_eq!(before.get(66..), after.get(66..));
        }
        assert_eq!(&b[1][60..66], " 25.00");
        assert_eq!(&b[2][60..66], " 87.50");
        assert_eq!(&b[3][60..66], "  0.00");
        let csv = pdb_csv(text, &atoms, &[0.25, 0.875]);
        assert_eq!(csv.lines().nth(1), Some("ATOM,1,N,THR,A,1,,17.047,14.099,3.625,0.2500"));
        assert!(csv.lines().nth(3).unwrap().ends_with(",3,"));
    }

    #[test]
    fn the_b_iso_values_alone_change_in_an_mmcif() {
        let text = "data_TEST\n#\nloop_\n_atom_site.group_PDB\n_atom_site.id\n_atom_site.label_atom_id\n\
_atom_site.label_comp_id\n_atom_site.Cartn_x\n_atom_site.Cartn_y\n_atom_site.Cartn_z\n\
_atom_site.B_iso_or_equiv\n_atom_site.pdbx_PDB_model_num\n\
ATOM 1 N THR 17.047 14.099 3.625 13.79 1\n\
ATOM 2 \"C1'\" THR 16.967\n12.784 4.338 10.80 1\n\
HETATM 3 O HOH 1.000 2.000 3.000 20.00 1\n\
ATOM 4 N THR 17.047 14.099 3.625 13.79 2\n#\nloop_\n_other.x\n1\n";
        let atoms = AtomIndex::new(vec![
            DVec3::new(17.047, 14.099, 3.625),
            DVec3::new(16.967, 12.784, 4.338),
        ]);
        let (out, unmatched) = mmcif_with_ao(text, &atoms, &[0.25, 0.875]).unwrap();
        // The water and the second model's atom are not drawn.
        assert_eq!(unmatched, 2);
        let expected = text
            .replace("3.625 13.79 1", "3.625 25.00 1")
            .replace("4.338 10.80 1", "4.338 87.50 1")
            .replace("3.000 20.00 1", "3.000 0.00 1")
            .replace("3.625 13.79 2", "3.625 0.00 2");
        assert_eq!(out, expected);
        let csv = mmcif_csv(text, &atoms, &[0.25, 0.875]).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows.len(), 4, "{csv}");
        assert_eq!(rows[2], "ATOM,2,C1',THR,,,,16.967,12.784,4.338,0.8750");
        assert!(rows[3].ends_with(",3,"));
        assert!(mmcif_with_ao("data_X\nloop_\n_atom_site.id\n1\n", &atoms, &[]).is_err());
        assert!(mmcif_with_ao("data_X\n_cell.a 1\n", &atoms, &[]).is_err());
    }

    #[test]
    fn extensions_name_formats() {
        assert_eq!(
            BakeFormat::of(Path::new("a.PLY")),
            Ok(BakeFormat::Mesh(MeshFormat::Ply))
        );
        assert_eq!(
            BakeFormat::of(Path::new("a.pdb")),
            Ok(BakeFormat::Atoms(AtomFormat::Pdb))
        );
        assert!(BakeFormat::of(Path::new("a.png")).is_err());
    }
}
