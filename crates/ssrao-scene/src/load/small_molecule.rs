//! Small-molecule formats, with their bond tables (drawn by the ball-and-stick style instead of
//! bonds found by distance): MDL molfiles and SD files (`.mol`, `.sdf`, `.sd`; V2000 and V3000)
//! and Tripos MOL2 (`.mol2`). A file of several molecules (a docking run's poses, a compound
//! library) shows its first, as multi-model PDB files do, and says so in the scene name.
//!
//! The Rust chemistry crates either bind a C++ library (chemfiles) or are not maintained; both
//! formats are line-based tables, so they are read here.

use super::molecule::{numbers, scene_name, xyz_element, Builder, MoleculeOptions};
use super::LoadError;
use crate::Scene;
use glam::Vec3;
use std::collections::HashMap;
use std::path::Path;

/// The element of a molfile atom symbol: deuterium and tritium are hydrogen.
fn mdl_element(symbol: &str) -> Option<&'static str> {
    match symbol {
        "D" | "T" => Some("H"),
        _ => pdbtbx::Element::from_symbol(symbol).map(|e| e.symbol()),
    }
}

/// The bond pairs of `bonds` (1-based atom numbers of the file, on the lines given) as indices
/// of the kept atoms, leaving out bonds to atoms the options dropped.
fn kept_bonds(
    path: &Path,
    bonds: &[(usize, usize, usize)],
    kept: &HashMap<usize, Option<usize>>,
) -> Result<Vec<(usize, usize)>, LoadError> {
    let mut pairs = Vec::with_capacity(bonds.len());
    for &(line, a, b) in bonds {
        match (kept.get(&a), kept.get(&b)) {
            (Some(Some(i)), Some(Some(j))) => pairs.push((*i, *j)),
            (Some(_), Some(_)) => {}
            _ => {
                return Err(LoadError::at_line(
                    path,
                    line,
                    format!("bond {a}-{b} names an atom the file does not have"),
                ))
            }
        }
    }
    Ok(pairs)
}

/// MDL molfile / SD file: the first record (V2000's fixed columns or V3000's `M  V30` lines).
pub(super) fn load_sdf(path: &Path, bytes: &[u8], options: &MoleculeOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "SD file is not text"))?;
    let lines: Vec<&str> = text.lines().map(|l| l.trim_end_matches('\r')).collect();
    // Records end with `$$$$`; the last may omit it.
    let separators = lines.iter().filter(|l| l.starts_with("$$$$")).count();
    let trailing = lines
        .iter()
        .rposition(|l| l.starts_with("$$$$"))
        .map_or(!lines.is_empty(), |last| {
            lines[last + 1..].iter().any(|l| !l.trim().is_empty())
        });
    let molecules = separators + usize::from(trailing);
    let counts = lines
        .get(3)
        .ok_or_else(|| LoadError::new(path, "the file ends before the counts line (line 4)"))?;
    let mut builder = Builder::new(scene_name(path), *options);
    let mut kept = HashMap::new();
    let bonds = if counts.contains("V3000") {
        v3000(path, &lines, &mut builder, &mut kept)?
    } else {
        v2000(path, &lines, counts, &mut builder, &mut kept)?
    };
    builder.bonds(kept_bonds(path, &bonds, &kept)?);
    Ok(super::first_of(builder.finish(), molecules as u64, "molecule"))
}

/// The first two V2000 counts of `line` (atoms and bonds, or a bond's two atoms): fixed
/// three-column fields, or the first two tokens of a line whose writer did not keep the columns.
fn two_counts(line: &str) -> Option<(usize, usize)> {
    let fixed = |range: std::ops::Range<usize>| line.get(range)?.trim().parse::<usize>().ok();
    if let (Some(a), Some(b)) = (fixed(0..3), fixed(3..6)) {
        return Some((a, b));
    }
    let mut tokens = line.split_whitespace().map(|t| t.parse::<usize>().ok());
    Some((tokens.next()??, tokens.next()??))
}

/// The V2000 atom and bond blocks after `counts` (line 4); returns the bonds as (line, a, b).
fn v2000(
    path: &Path,
    lines: &[&str],
    counts: &str,
    builder: &mut Builder,
    kept: &mut HashMap<usize, Option<usize>>,
) -> Result<Vec<(usize, usize, usize)>, LoadError> {
    let Some((atoms, bond_count)) = two_counts(counts) else {
        return Err(LoadError::at_line(
            path,
            4,
            format!("expected the atom and bond counts, found '{}'", counts.trim()),
        ));
    };
    if atoms == 0 {
        return Err(LoadError::at_line(path, 4, "the molecule has no atoms"));
    }
    for atom in 0..atoms {
        let number = 5 + atom;
        let line = lines
            .get(number - 1)
            .ok_or_else(|| LoadError::new(path, format!("the file ends after {atom} of its {atoms} atoms")))?;
        // Columns 1-30 hold x, y, z (10.4 each), 32-34 the symbol; tokens for loose writers.
        let fixed = (line.get(0..30), line.get(31..34).map(str::trim));
        let (xyz, symbol) = match fixed {
            (Some(xyz), Some(symbol)) if !symbol.is_empty() && xyz.split_whitespace().count() == 3 => {
                (xyz.split_whitespace().collect::<Vec<_>>(), symbol)
            }
            _ => {
                let tokens: Vec<&str> = line.split_whitespace().collect();
                if tokens.len() < 4 {
                    return Err(LoadError::at_line(
                        path,
                        number,
                        format!("expected x y z and an element, found '{}'", line.trim()),
                    ));
                }
                (tokens[..3].to_vec(), tokens[3])
            }
        };
        let position = numbers::<3>(path, number, &xyz)?;
        let element = mdl_element(symbol)
            .ok_or_else(|| LoadError::at_line(path, number, format!("'{symbol}' is not an element")))?;
        kept.insert(
            atom + 1,
            builder.atom(Vec3::from_array(position), element, "", "", None),
        );
    }
    let mut bonds = Vec::with_capacity(bond_count.min(lines.len()));
    for bond in 0..bond_count {
        let number = 5 + atoms + bond;
        let line = lines
            .get(number - 1)
            .ok_or_else(|| LoadError::new(path, format!("the file ends after {bond} of its {bond_count} bonds")))?;
        let Some((a, b)) = two_counts(line) else {
            return Err(LoadError::at_line(
                path,
                number,
                format!("expected two atom numbers, found '{}'", line.trim()),
            ));
        };
        bonds.push((number, a, b));
    }
    Ok(bonds)
}

/// The V3000 connection table of the first record; returns the bonds as (line, a, b).
fn v3000(
    path: &Path,
    lines: &[&str],
    builder: &mut Builder,
    kept: &mut HashMap<usize, Option<usize>>,
) -> Result<Vec<(usize, usize, usize)>, LoadError> {
    #[derive(PartialEq)]
    enum Block {
        None,
        Atom,
        Bond,
    }
    let mut block = Block::None;
    let mut bonds = Vec::new();
    let mut logical = String::new();
    let mut start = 0;
    for (index, line) in lines.iter().enumerate().skip(4) {
        if line.starts_with("$$$$") || line.starts_with("M  END") {
            break;
        }
        let Some(content) = line.strip_prefix("M  V30 ") else {
            continue;
        };
        if logical.is_empty() {
            start = index + 1;
        }
        // A line ending in `-` continues on the next.
        if let Some(head) = content.strip_suffix('-') {
            logical.push_str(head);
            continue;
        }
        logical.push_str(content);
        let entry = std::mem::take(&mut logical);
        let tokens: Vec<&str> = entry.split_whitespace().collect();
        match tokens[..] {
            ["BEGIN", "ATOM", ..] => block = Block::Atom,
            ["BEGIN", "BOND", ..] => block = Block::Bond,
            ["END", ..] => block = Block::None,
            [id, symbol, x, y, z, ..] if block == Block::Atom => {
                let id: usize = id
                    .parse()
                    .map_err(|_| LoadError::at_line(path, start, format!("'{id}' is not an atom number")))?;
                let position = numbers::<3>(path, start, &[x, y, z])?;
                let element = mdl_element(symbol)
                    .ok_or_else(|| LoadError::at_line(path, start, format!("'{symbol}' is not an element")))?;
                kept.insert(id, builder.atom(Vec3::from_array(position), element, "", "", None));
            }
            [_, _, a, b, ..] if block == Block::Bond => {
                let (Ok(a), Ok(b)) = (a.parse(), b.parse()) else {
                    return Err(LoadError::at_line(
                        path,
                        start,
                        format!("expected two atom numbers, found '{entry}'"),
                    ));
                };
                bonds.push((start, a, b));
            }
            _ if block != Block::None => {
                return Err(LoadError::at_line(
                    path,
                    start,
                    format!("malformed V3000 entry '{}'", entry.trim()),
                ))
            }
            _ => {}
        }
    }
    if kept.is_empty() {
        return Err(LoadError::new(path, "the file holds no atoms"));
    }
    Ok(bonds)
}

/// Tripos MOL2: the `@<TRIPOS>ATOM` and `@<TRIPOS>BOND` sections of the first molecule. The
/// element is the SYBYL atom type's (`C.ar`, `N.3`, `Cl`), else the atom name's; lone pairs and
/// dummy atoms are left out. The substructure name (`HOH12`, `LIG1`) is the residue.
pub(super) fn load_mol2(path: &Path, bytes: &[u8], options: &MoleculeOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "MOL2 file is not text"))?;
    let molecules = text
        .lines()
        .filter(|l| l.trim_start().starts_with("@<TRIPOS>MOLECULE"))
        .count();
    if molecules == 0 {
        return Err(LoadError::new(path, "no @<TRIPOS>MOLECULE section: not a MOL2 file"));
    }
    let mut builder = Builder::new(scene_name(path), *options);
    let mut kept = HashMap::new();
    let mut bonds = Vec::new();
    let mut section = "";
    let mut seen_molecule = false;
    for (index, raw) in text.lines().enumerate() {
        let number = index + 1;
        let line = raw.trim();
        if let Some(name) = line.strip_prefix("@<TRIPOS>") {
            if name == "MOLECULE" {
                if seen_molecule {
                    break;
                }
                seen_molecule = true;
            }
            section = if name == "ATOM" || name == "BOND" { name } else { "" };
            continue;
        }
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let tokens: Vec<&str> = line.split_whitespace().collect();
        match section {
            "ATOM" => {
                if tokens.len() < 6 {
                    return Err(LoadError::at_line(
                        path,
                        number,
                        format!("expected 'id name x y z type ...', found '{line}'"),
                    ));
                }
                let id: usize = tokens[0]
                    .parse()
                    .map_err(|_| LoadError::at_line(path, number, format!("'{}' is not an atom number", tokens[0])))?;
                let position = numbers::<3>(path, number, &tokens[2..5])?;
                let sybyl = tokens[5].split('.').next().unwrap_or("");
                if matches!(sybyl.to_ascii_uppercase().as_str(), "LP" | "DU") {
                    kept.insert(id, None);
                    continue;
                }
                let element = pdbtbx::Element::from_symbol(sybyl)
                    .map(|e| e.symbol())
                    .or_else(|| xyz_element(tokens[1]))
                    .ok_or_else(|| {
                        LoadError::at_line(
                            path,
                            number,
                            format!("neither type '{}' nor name '{}' is an element", tokens[5], tokens[1]),
                        )
                    })?;
                let residue = tokens
                    .get(7)
                    .map(|s| s.trim_end_matches(|c: char| c.is_ascii_digit()))
                    .unwrap_or("");
                kept.insert(id, builder.atom(Vec3::from_array(position), element, residue, "", None));
            }
            "BOND" => {
                let (Some(Ok(a)), Some(Ok(b))) = (tokens.get(1).map(|t| t.parse()), tokens.get(2).map(|t| t.parse()))
                else {
                    return Err(LoadError::at_line(
                        path,
                        number,
                        format!("expected 'id atom atom type', found '{line}'"),
                    ));
                };
                bonds.push((number, a, b));
            }
            _ => {}
        }
    }
    if kept.is_empty() {
        return Err(LoadError::new(path, "the file holds no atoms"));
    }
    builder.bonds(kept_bonds(path, &bonds, &kept)?);
    Ok(super::first_of(builder.finish(), molecules as u64, "molecule"))
}
