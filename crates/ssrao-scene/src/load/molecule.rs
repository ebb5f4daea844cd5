//! Molecules: every atom becomes a sphere with its element's van der Waals radius (PQR: the
//! file's radius column), coloured by element (CPK) or by chain.

use super::LoadError;
use crate::{Scene, Sphere, ViewHint};
use glam::Vec3;
use std::path::Path;

/// How atoms are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MoleculeStyle {
    /// Space-filling spheres at van der Waals radii.
    #[default]
    SpaceFilling,
    /// Atoms at a quarter of their van der Waals radius joined by sticks, bonds found by distance.
    BallAndStick,
}

/// Covalent radii in angstrom (Cordero et al. 2008), for finding bonds by distance.
pub fn covalent_radius(element: &str) -> f32 {
    match element.to_ascii_uppercase().as_str() {
        "H" | "D" => 0.31,
        "C" => 0.76,
        "N" => 0.71,
        "O" => 0.66,
        "F" => 0.57,
        "P" => 1.07,
        "S" => 1.05,
        "CL" => 1.02,
        "BR" => 1.20,
        "I" => 1.39,
        "SE" => 1.20,
        _ => 1.40,
    }
}

/// Bond radius of the ball-and-stick style, angstrom.
pub const STICK_RADIUS: f32 = 0.14;
/// Atom radius of the ball-and-stick style, as a fraction of the van der Waals radius.
pub const BALL_SCALE: f32 = 0.25;

/// Pairs of atoms closer than the sum of their covalent radii plus 0.45 angstrom (and farther than
/// 0.4), found with a uniform grid of 2.5-angstrom cells, so the cost is linear in the atom count.
pub fn bonds_by_distance(positions: &[Vec3], elements: &[&str]) -> Vec<(usize, usize)> {
    const CELL: f32 = 2.5;
    let key = |p: Vec3| {
        (
            (p.x / CELL).floor() as i64,
            (p.y / CELL).floor() as i64,
            (p.z / CELL).floor() as i64,
        )
    };
    let mut grid: std::collections::HashMap<(i64, i64, i64), Vec<usize>> = std::collections::HashMap::new();
    for (i, &p) in positions.iter().enumerate() {
        grid.entry(key(p)).or_default().push(i);
    }
    let mut bonds = Vec::new();
    for (i, &p) in positions.iter().enumerate() {
        let (cx, cy, cz) = key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(cell) = grid.get(&(cx + dx, cy + dy, cz + dz)) else {
                        continue;
                    };
                    for &j in cell {
                        if j <= i {
                            continue;
                        }
                        let d = p.distance(positions[j]);
                        if d > 0.4 && d < covalent_radius(elements[i]) + covalent_radius(elements[j]) + 0.45 {
                            bonds.push((i, j));
                        }
                    }
                }
            }
        }
    }
    bonds
}

/// How atoms are coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MoleculeColoring {
    /// CPK colours by element.
    #[default]
    Element,
    /// One colour per chain.
    Chain,
    /// By residue name: RasMol's "shapely" colours for the amino acids and nucleotides, magenta
    /// for any other residue (ligands, ions, waters).
    Residue,
    /// By B-factor (temperature factor): blue for the file's lowest, white, red for its highest,
    /// over its 5th to 95th percentile so that a few disordered atoms do not wash the rest out.
    /// A file without B-factors is coloured by element, with a warning.
    BFactor,
}

/// RasMol's "shapely" residue colours (sRGB, 0-255) by residue name.
const SHAPELY: &[(&str, [u8; 3])] = &[
    ("ALA", [140, 255, 140]),
    ("GLY", [255, 255, 255]),
    ("LEU", [69, 94, 69]),
    ("SER", [255, 112, 66]),
    ("VAL", [255, 140, 255]),
    ("THR", [184, 76, 0]),
    ("LYS", [71, 71, 184]),
    ("ASP", [160, 0, 66]),
    ("ILE", [0, 76, 0]),
    ("ASN", [255, 124, 112]),
    ("GLU", [102, 0, 0]),
    ("PRO", [82, 82, 82]),
    ("ARG", [0, 0, 124]),
    ("PHE", [83, 76, 66]),
    ("GLN", [255, 76, 76]),
    ("TYR", [140, 112, 76]),
    ("HIS", [112, 112, 255]),
    ("CYS", [255, 255, 112]),
    ("MET", [184, 160, 66]),
    ("TRP", [79, 70, 0]),
    ("A", [160, 160, 255]),
    ("DA", [160, 160, 255]),
    ("C", [255, 140, 75]),
    ("DC", [255, 140, 75]),
    ("G", [255, 112, 112]),
    ("DG", [255, 112, 112]),
    ("T", [160, 255, 160]),
    ("DT", [160, 255, 160]),
    ("U", [255, 128, 128]),
];

/// The colour (linear RGB) of a residue by its name ([`MoleculeColoring::Residue`]).
pub fn residue_color(residue: &str) -> [f32; 3] {
    let name = residue.trim().to_ascii_uppercase();
    let srgb = SHAPELY
        .iter()
        .find(|(known, _)| *known == name)
        .map_or([255, 0, 255], |(_, rgb)| *rgb);
    super::common::srgb_to_linear(srgb.map(f32::from), 255.0)
}

/// The colour (linear RGB) of B-factor `b` on a file whose B-factors run from `low` to `high`
/// (its 5th and 95th percentiles): blue, white at the middle, red; clamped beyond.
pub fn b_factor_color(b: f32, low: f32, high: f32) -> [f32; 3] {
    let t = if high > low {
        ((b - low) / (high - low)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    // The ends of the ramp in sRGB: a blue and a red of equal lightness, white between.
    let (blue, red) = ([0.19f32, 0.33, 0.85], [0.85f32, 0.17, 0.15]);
    let srgb = if t < 0.5 {
        let u = t * 2.0;
        [0, 1, 2].map(|k| blue[k] + (1.0 - blue[k]) * u)
    } else {
        let u = (t - 0.5) * 2.0;
        [0, 1, 2].map(|k| 1.0 + (red[k] - 1.0) * u)
    };
    super::common::srgb_to_linear(srgb, 1.0)
}

/// Options of the molecule loaders.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MoleculeOptions {
    /// Drawing style.
    pub style: MoleculeStyle,
    /// Colouring.
    pub coloring: MoleculeColoring,
    /// Leave out water molecules (HOH, WAT, DOD, H2O).
    pub drop_water: bool,
    /// Leave out hydrogen (and deuterium) atoms.
    pub drop_hydrogens: bool,
}

/// Bondi (1964) van der Waals radii in angstrom, with 1.8 for elements it does not list.
pub fn vdw_radius(element: &str) -> f32 {
    match element.to_ascii_uppercase().as_str() {
        "H" | "D" => 1.20,
        "C" => 1.70,
        "N" => 1.55,
        "O" => 1.52,
        "F" => 1.47,
        "P" => 1.80,
        "S" => 1.80,
        "CL" => 1.75,
        "BR" => 1.85,
        "I" => 1.98,
        "SE" => 1.90,
        "NA" => 2.27,
        "K" => 2.75,
        "MG" => 1.73,
        "ZN" => 1.39,
        "CU" => 1.40,
        "FE" => 1.80,
        "CA" => 2.31,
        _ => 1.80,
    }
}

/// CPK colours (linear RGB).
pub fn cpk_color(element: &str) -> [f32; 3] {
    match element.to_ascii_uppercase().as_str() {
        "H" | "D" => [0.95, 0.95, 0.95],
        "C" => [0.45, 0.45, 0.45],
        "N" => [0.15, 0.25, 0.9],
        "O" => [0.9, 0.1, 0.1],
        "S" => [0.95, 0.8, 0.15],
        "P" => [1.0, 0.5, 0.0],
        "FE" => [0.85, 0.45, 0.2],
        "CL" => [0.1, 0.9, 0.1],
        _ => [0.9, 0.4, 0.8],
    }
}

/// The colour (linear RGB) of the `index`-th chain (or atom type) of a file: distinct for any
/// number of chains, as the ribosome's 74 need. Hues step by the golden angle round the OKLab
/// hue circle (perceptually even), so neighbours in the file's order are far apart and no hue
/// repeats; the lightness cycles over three levels so that chains of close hues still differ.
/// Lightness and chroma stay inside the sRGB gamut at every hue (no clamping), light enough for
/// the AO to read on every chain.
pub(super) fn chain_color(index: usize) -> [f32; 3] {
    const GOLDEN_ANGLE: f64 = 2.399_963_229_728_653; // radians: pi (3 - sqrt 5)
    const LIGHTNESS: [f64; 3] = [0.70, 0.62, 0.78];
    const CHROMA: f64 = 0.10;
    // The first chain blue-ish, as the palette before it.
    let hue = 4.0 + index as f64 * GOLDEN_ANGLE;
    let (l, a, b) = (LIGHTNESS[index % 3], CHROMA * hue.cos(), CHROMA * hue.sin());
    oklab_to_linear_srgb(l, a, b)
}

/// OKLab to linear sRGB (Ottosson 2020), clamped to [0, 1].
fn oklab_to_linear_srgb(l: f64, a: f64, b: f64) -> [f32; 3] {
    oklab_to_linear_srgb_unclamped(l, a, b).map(|c| c.clamp(0.0, 1.0) as f32)
}

/// OKLab to linear sRGB, outside [0, 1] where the colour is outside the gamut.
fn oklab_to_linear_srgb_unclamped(l: f64, a: f64, b: f64) -> [f64; 3] {
    let l_ = l + 0.396_337_777_4 * a + 0.215_803_757_3 * b;
    let m_ = l - 0.105_561_345_8 * a - 0.063_854_172_8 * b;
    let s_ = l - 0.089_484_177_5 * a - 1.291_485_548_0 * b;
    let (l3, m3, s3) = (l_ * l_ * l_, m_ * m_ * m_, s_ * s_ * s_);
    [
        4.076_741_662_1 * l3 - 3.307_711_591_3 * m3 + 0.230_969_929_2 * s3,
        -1.268_438_004_6 * l3 + 2.609_757_401_1 * m3 - 0.341_319_396_5 * s3,
        -0.004_196_086_3 * l3 - 0.703_418_614_7 * m3 + 1.707_614_701_0 * s3,
    ]
}

fn is_water(residue: &str) -> bool {
    // PDB names, and those of the MD water models (GROMACS, CHARMM, AMBER).
    matches!(
        residue.trim(),
        "HOH" | "WAT" | "DOD" | "H2O" | "SOL" | "TIP3" | "TIP4" | "TIP5" | "T3P" | "T4P" | "SPC" | "SPCE"
    )
}

/// Collects atoms into a scene.
pub(super) struct Builder {
    pub(super) scene: Scene,
    options: MoleculeOptions,
    chains: Vec<String>,
    elements: Vec<&'static str>,
    /// The file's own bonds (indices of kept atoms), where it lists them: they replace the bonds
    /// found by distance.
    bonds: Option<Vec<(usize, usize)>>,
    /// Each kept atom's B-factor, where the file has them ([`Builder::b_factor`]).
    b_factors: Vec<Option<f32>>,
}

impl Builder {
    /// Uses the file's bond table (pairs of indices that [`Builder::atom`] returned) instead of
    /// finding bonds by distance.
    pub(super) fn bonds(&mut self, bonds: Vec<(usize, usize)>) {
        self.bonds = Some(bonds);
    }

    /// Records the B-factor of the kept atom `index` ([`Builder::atom`]'s return).
    pub(super) fn b_factor(&mut self, index: usize, b_factor: f32) {
        if b_factor.is_finite() {
            self.b_factors[index] = Some(b_factor);
        }
    }

    /// Colours the atoms by B-factor, over the 5th to 95th percentile of those known; atoms
    /// without one keep their element's colour, and a file without any says so.
    fn color_by_b_factor(&mut self) {
        let mut known: Vec<f32> = self.b_factors.iter().flatten().copied().collect();
        if known.is_empty() {
            if !self.scene.spheres.is_empty() {
                self.scene
                    .warnings
                    .push("the file holds no B-factors: atoms are coloured by element".into());
            }
            return;
        }
        known.sort_by(f32::total_cmp);
        let at = |q: f32| known[((known.len() - 1) as f32 * q).round() as usize];
        let (low, high) = (at(0.05), at(0.95));
        for (sphere, b) in self.scene.spheres.iter_mut().zip(&self.b_factors) {
            if let Some(b) = b {
                sphere.color = b_factor_color(*b, low, high);
            }
        }
    }

    pub(super) fn finish(mut self) -> Scene {
        if self.options.coloring == MoleculeColoring::BFactor {
            self.color_by_b_factor();
        }
        if self.options.style == MoleculeStyle::BallAndStick {
            let positions: Vec<Vec3> = self.scene.spheres.iter().map(|s| s.center).collect();
            let bonds = self
                .bonds
                .take()
                .unwrap_or_else(|| bonds_by_distance(&positions, &self.elements));
            for (i, j) in bonds {
                let (a, b) = (self.scene.spheres[i], self.scene.spheres[j]);
                let middle = (a.center + b.center) * 0.5;
                for (end, color) in [(a.center, a.color), (b.center, b.color)] {
                    self.scene.cylinders.push(crate::Cylinder {
                        a: end,
                        b: middle,
                        radius: STICK_RADIUS,
                        color,
                    });
                }
            }
            for s in &mut self.scene.spheres {
                s.radius *= BALL_SCALE;
            }
        }
        self.scene.molecule = Some(crate::MoleculeInfo {
            atoms: self.scene.spheres.len(),
            chains: self.chains.len(),
        });
        self.scene
    }
}

impl Builder {
    pub(super) fn new(name: String, options: MoleculeOptions) -> Builder {
        let mut scene = Scene::new(name);
        scene.view = ViewHint::Framing {
            direction: Vec3::Z,
            up: Vec3::Y,
        };
        Builder {
            scene,
            options,
            chains: Vec::new(),
            elements: Vec::new(),
            bonds: None,
            b_factors: Vec::new(),
        }
    }

    /// Adds an atom unless the options leave it out; returns its index among the kept atoms.
    pub(super) fn atom(
        &mut self,
        position: Vec3,
        element: &'static str,
        residue: &str,
        chain: &str,
        radius: Option<f32>,
    ) -> Option<usize> {
        let hydrogen = matches!(element.to_ascii_uppercase().as_str(), "H" | "D");
        if (self.options.drop_water && is_water(residue)) || (self.options.drop_hydrogens && hydrogen) {
            return None;
        }
        // Chains appear in runs, so checking the last one first keeps this linear in practice.
        let index = match self.chains.iter().rposition(|c| c == chain) {
            Some(i) => i,
            None => {
                self.chains.push(chain.to_string());
                self.chains.len() - 1
            }
        };
        let color = match self.options.coloring {
            // B-factors are known once every atom is read (`finish`); until then, the element's.
            MoleculeColoring::Element | MoleculeColoring::BFactor => cpk_color(element),
            MoleculeColoring::Chain => chain_color(index),
            MoleculeColoring::Residue => residue_color(residue),
        };
        let radius = radius.unwrap_or_else(|| vdw_radius(element));
        self.scene.spheres.push(Sphere {
            center: position,
            radius,
            color,
        });
        // Kept in step with `spheres`: the ball-and-stick bonds index both by atom.
        self.elements.push(element);
        self.b_factors.push(None);
        Some(self.elements.len() - 1)
    }
}

pub(super) fn scene_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Decodes a hybrid-36 number of field width `width` (the PDB convention for atom serials past
/// 99,999 and residue numbers past 9,999): decimal below `10^width`, then upper-case base 36
/// (`A000...`), then lower-case base 36.
pub fn decode_hybrid36(field: &str, width: u32) -> Option<u64> {
    let text = field.trim();
    let first = text.chars().next()?;
    if first.is_ascii_digit() || first == '-' {
        return text.parse::<i64>().ok().map(|v| v.unsigned_abs());
    }
    if text.len() as u32 != width || !text.chars().all(|c| c.is_ascii_alphanumeric()) {
        return None;
    }
    let upper = first.is_ascii_uppercase();
    if text
        .chars()
        .any(|c| c.is_ascii_alphabetic() && c.is_ascii_uppercase() != upper)
    {
        return None;
    }
    let value = u64::from_str_radix(&text.to_ascii_lowercase(), 36).ok()?;
    let block = 36u64.pow(width - 1);
    let decimal = 10u64.pow(width);
    Some(if upper {
        value - 10 * block + decimal
    } else {
        value + 16 * block + decimal
    })
}

/// Two-letter element symbols an atom name may start with in a HETATM record (ions, metals,
/// halogens): the PDB convention puts them in columns 13-14, one-letter symbols in column 14.
const TWO_LETTER_ELEMENTS: &[&str] = &[
    "AG", "AL", "AS", "AU", "BA", "BE", "BR", "CA", "CD", "CE", "CL", "CO", "CR", "CS", "CU", "FE", "GA", "GD", "HG",
    "IR", "LI", "MG", "MN", "MO", "NA", "NI", "OS", "PB", "PD", "PT", "RB", "RU", "SB", "SE", "SI", "SN", "SR", "TB",
    "TE", "TI", "TL", "XE", "YB", "ZN",
];

/// The element of an ATOM/HETATM record whose element columns (77-78) are blank, from its atom
/// name (columns 13-16) by the PDB convention: a two-letter symbol fills columns 13-14 (only
/// HETATM records hold such elements; in ATOM records a letter in column 13 starts a
/// four-character hydrogen name such as `HG21`), a one-letter symbol is the name's first letter
/// (names like `1HB2` start with a digit).
fn element_from_name(line: &str) -> Option<String> {
    let name = line.get(12..16)?;
    let bytes = name.as_bytes();
    if line.starts_with("HETATM") && bytes[0].is_ascii_alphabetic() && bytes[1].is_ascii_alphabetic() {
        let two = name[..2].to_ascii_uppercase();
        if TWO_LETTER_ELEMENTS.contains(&two.as_str()) {
            return Some(two);
        }
    }
    name.chars()
        .find(|c| c.is_ascii_alphabetic())
        .map(|c| c.to_ascii_uppercase().to_string())
}

/// Brings ATOM/HETATM records to the form pdbtbx parses, without touching the geometry.
/// Programs write PDB files that pdbtbx rejects although every viewer draws them; only the
/// fields that drawing does not use are rewritten:
/// - atom serials (columns 7-11) and residue numbers (23-26) in hybrid-36, which PDB writers use
///   beyond 99,999 atoms, become decimals modulo the field width; other non-numbers there
///   (`*****` from MD programs past 99,999 atoms) become the record's index, or 0;
/// - lines shorter than 80 columns are padded (older programs and trimmed files end the record
///   before the element columns);
/// - a blank or non-numeric occupancy (55-60) becomes 1.00 and a B-factor (61-66) 0.00 (MD
///   programs leave them blank or write `inf`);
/// - blank element columns are filled from the atom name ([`element_from_name`]);
/// - a charge (79-80) not of the form `2+` is dropped (PDBQT files put atom types there).
///
/// Coordinates that are not numbers are an error naming the line.
fn normalize_atom_records<'a>(path: &Path, text: &'a str) -> Result<std::borrow::Cow<'a, str>, LoadError> {
    let is_atom = |line: &str| line.starts_with("ATOM  ") || line.starts_with("HETATM");
    fn field(line: &str, range: std::ops::Range<usize>) -> &str {
        line.get(range).unwrap_or("").trim()
    }
    let is_integer = |value: &str| !value.is_empty() && value.parse::<i64>().is_ok();
    let is_number = |value: &str| value.parse::<f64>().is_ok_and(f64::is_finite);
    let charge_ok = |line: &str| {
        let charge = line.get(78..80).unwrap_or("  ").as_bytes();
        charge == b"  " || (charge.len() == 2 && charge[0].is_ascii_digit() && matches!(charge[1], b'+' | b'-'))
    };
    let needs_change = |line: &str| {
        is_atom(line)
            && line.is_ascii()
            && (line.len() < 80
                || !is_integer(field(line, 6..11))
                || !is_integer(field(line, 22..26))
                || !is_number(field(line, 54..60))
                || !is_number(field(line, 60..66))
                || field(line, 76..78).is_empty()
                || !charge_ok(line))
    };
    if !text.lines().any(needs_change) {
        return Ok(std::borrow::Cow::Borrowed(text));
    }
    let mut out = String::with_capacity(text.len() + text.len() / 4);
    for (index, line) in text.lines().enumerate() {
        if !needs_change(line) {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let coordinates = [30..38, 38..46, 46..54].map(|range| field(line, range));
        if !coordinates.iter().all(|c| is_number(c)) {
            return Err(LoadError::at_line(
                path,
                index + 1,
                format!(
                    "the coordinates (columns 31-54) are not numbers: '{}'",
                    line.get(30..54).unwrap_or(line.get(30..).unwrap_or(""))
                ),
            ));
        }
        let mut line = format!("{line:<80}");
        for (range, width, fallback) in [(6..11, 5u32, index as u64 + 1), (22..26, 4u32, 0)] {
            let value = field(&line, range.clone());
            if !is_integer(value) {
                let decimal = decode_hybrid36(value, width).unwrap_or(fallback);
                let replacement = format!("{:>w$}", decimal % 10u64.pow(width), w = width as usize);
                line.replace_range(range, &replacement);
            }
        }
        for (range, default) in [(54..60, "  1.00"), (60..66, "  0.00")] {
            if !is_number(field(&line, range.clone())) {
                line.replace_range(range, default);
            }
        }
        if field(&line, 76..78).is_empty() {
            if let Some(element) = element_from_name(&line) {
                line.replace_range(76..78, &format!("{element:>2}"));
            }
        }
        if !charge_ok(&line) {
            line.replace_range(78..80, "  ");
        }
        out.push_str(&line);
        out.push('\n');
    }
    Ok(std::borrow::Cow::Owned(out))
}

/// The `data_` line and the `_atom_site` loop of an mmCIF file, without its other categories;
/// `None` when there is no such loop. The loop's rows end at the next `loop_`, tag, comment or
/// data block (atom rows hold no multi-line text fields).
fn mmcif_atom_site_only(bytes: &[u8]) -> Option<Vec<u8>> {
    let text = std::str::from_utf8(bytes).ok()?;
    let mut lines = text.lines();
    let data = lines.by_ref().find(|line| line.starts_with("data_"))?;
    let mut out = format!("{data}\n");
    let mut lines = lines.peekable();
    while let Some(line) = lines.next() {
        if line.trim() == "loop_"
            && lines
                .peek()
                .is_some_and(|next| next.trim_start().starts_with("_atom_site."))
        {
            out.push_str("loop_\n");
            for row in lines.by_ref() {
                let row_start = row.trim_start();
                if row_start.starts_with("loop_") || row_start.starts_with("data_") || row_start.starts_with('#') {
                    break;
                }
                if row_start.starts_with('_') && !row_start.starts_with("_atom_site.") {
                    break;
                }
                out.push_str(row);
                out.push('\n');
            }
            return Some(out.into_bytes());
        }
    }
    None
}

/// PDB or mmCIF through pdbtbx: first model only, first alternative location of each atom.
pub(super) fn load_pdbtbx(
    path: &Path,
    bytes: &[u8],
    mmcif: bool,
    options: &MoleculeOptions,
) -> Result<Scene, LoadError> {
    let text;
    let bytes = if mmcif {
        bytes
    } else {
        let decoded =
            std::str::from_utf8(bytes).map_err(|e| LoadError::new(path, format!("PDB file is not text: {e}")))?;
        text = normalize_atom_records(path, decoded)?;
        text.as_bytes()
    };
    let format = if mmcif {
        pdbtbx::Format::Mmcif
    } else {
        pdbtbx::Format::Pdb
    };
    let read = |bytes: &[u8]| {
        pdbtbx::ReadOptions::new()
            .set_format(format)
            .set_level(pdbtbx::StrictnessLevel::Loose)
            .set_only_first_model(true)
            // Geometry needs only the coordinate records; skipping the rest also skips
            // validations (SEQRES against residues) that reject files that are fine to draw.
            .set_only_atomic_coords(true)
            .read_raw(std::io::BufReader::new(bytes))
    };
    let describe = |errors: Vec<pdbtbx::PDBError>| {
        let first = errors
            .iter()
            .find(|e| e.level() == pdbtbx::ErrorLevel::BreakingError)
            .or(errors.first())
            .map(|e| e.to_string())
            .unwrap_or_else(|| "unreadable".into());
        if errors.iter().any(|e| e.short_description() == "No Atoms") {
            return LoadError::new(path, "the file holds no atoms (no ATOM or HETATM records)");
        }
        LoadError::new(path, first.replace('\n', " ").trim().to_string())
    };
    // pdbtbx lexes every category of an mmCIF file, and quoting it does not follow in one it
    // does not need (helix names such as 'A'"') fails the file: then the atoms alone are read.
    let (pdb, _warnings) = match read(bytes) {
        Ok(read) => read,
        Err(errors) => match mmcif.then(|| mmcif_atom_site_only(bytes)).flatten() {
            Some(atoms) => read(&atoms).map_err(|_| describe(errors))?,
            None => return Err(describe(errors)),
        },
    };
    let mut builder = Builder::new(scene_name(path), *options);
    let mut seen = std::collections::HashSet::new();
    for chain in pdb.chains() {
        for residue in chain.residues() {
            // pdbtbx files atoms by (residue name, alternative location) into conformers of a
            // residue number, and copies an atom without an alternative location into every
            // conformer the residue has by then. Kept: every atom without an alternative location
            // (the ordered part of a residue, and residues of other names that share its number,
            // as in MD files whose residue numbers wrap), of the alternative locations the first,
            // and each atom once.
            let first_location = residue.conformers().find_map(|c| c.alternative_location());
            let kept = residue
                .conformers()
                .filter(|c| c.alternative_location().is_none() || c.alternative_location() == first_location);
            seen.clear();
            for conformer in kept {
                let residue_name = conformer.name();
                for atom in conformer.atoms() {
                    let (x, y, z) = atom.pos();
                    if !seen.insert((atom.serial_number(), x.to_bits(), y.to_bits(), z.to_bits())) {
                        continue;
                    }
                    let element = atom
                        .element()
                        .map(|e| e.symbol())
                        .unwrap_or_else(|| guess_element(atom.name()));
                    let kept = builder.atom(
                        Vec3::new(x as f32, y as f32, z as f32),
                        element,
                        residue_name,
                        chain.id(),
                        None,
                    );
                    if let Some(index) = kept {
                        builder.b_factor(index, atom.b_factor() as f32);
                    }
                }
            }
        }
    }
    Ok(builder.finish())
}

/// Element from an atom name when the file gives none (first letter, as PDB conventions have it).
fn guess_element(name: &str) -> &'static str {
    match name
        .trim()
        .chars()
        .find(|c| c.is_ascii_alphabetic())
        .map(|c| c.to_ascii_uppercase())
    {
        Some('C') => "C",
        Some('N') => "N",
        Some('O') => "O",
        Some('S') => "S",
        Some('P') => "P",
        Some('H') => "H",
        _ => "X",
    }
}

/// PQR: `ATOM serial name resName [chain] resSeq x y z charge radius`, whitespace-separated; the
/// last five fields are always coordinates, charge and radius.
pub(super) fn load_pqr(path: &Path, bytes: &[u8], options: &MoleculeOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "PQR file is not text"))?;
    let mut builder = Builder::new(scene_name(path), *options);
    for (number, line) in text.lines().enumerate() {
        let record = line.get(..6).unwrap_or(line).trim();
        if record != "ATOM" && record != "HETATM" {
            if record == "ENDMDL" {
                break;
            }
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < 10 {
            return Err(LoadError::at_line(
                path,
                number + 1,
                format!("expected at least 10 fields, found {}", fields.len()),
            ));
        }
        let tail = &fields[fields.len() - 5..];
        let values = numbers::<5>(path, number + 1, tail)?;
        if values[4] <= 0.0 {
            return Err(LoadError::at_line(
                path,
                number + 1,
                format!("atom radius must be positive, got {}", values[4]),
            ));
        }
        let name = fields[2];
        let residue = fields[3];
        let chain = if fields.len() >= 11 { fields[4] } else { "" };
        builder.atom(
            Vec3::new(values[0], values[1], values[2]),
            guess_element(name),
            residue,
            chain,
            Some(values[4]),
        );
    }
    Ok(builder.finish())
}

/// The atom count on line `index + 1` of an XYZ or GRO file: a positive integer.
fn atom_count(path: &Path, index: usize, line: &str) -> Result<usize, LoadError> {
    let count: usize = line.trim().parse().map_err(|_| {
        LoadError::at_line(
            path,
            index + 1,
            format!("expected the number of atoms, found '{}'", line.trim()),
        )
    })?;
    if count == 0 {
        return Err(LoadError::at_line(path, index + 1, "the file holds no atoms"));
    }
    Ok(count)
}

/// XYZ, the chemists' plain format: the number of atoms, a comment line, then one atom per line,
/// `element x y z` (the element as a symbol, a label such as `C12`, or an atomic number; further
/// columns, such as forces, are ignored). Of a file of several frames (a trajectory), the first.
pub(super) fn load_xyz(path: &Path, bytes: &[u8], options: &MoleculeOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "XYZ file is not text"))?;
    let mut lines = text.lines().enumerate();
    let (number, first) = lines
        .by_ref()
        .find(|(_, line)| !line.trim().is_empty())
        .ok_or_else(|| LoadError::new(path, "the file holds no atoms"))?;
    let count = atom_count(path, number, first)?;
    // The comment line.
    lines.next();
    let mut builder = Builder::new(scene_name(path), *options);
    for read in 0..count {
        let (number, line) = lines
            .next()
            .ok_or_else(|| LoadError::new(path, format!("the file ends after {read} of its {count} atoms")))?;
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < 4 {
            return Err(LoadError::at_line(
                path,
                number + 1,
                format!("expected an element and three coordinates, found '{}'", line.trim()),
            ));
        }
        let element = xyz_element(fields[0])
            .ok_or_else(|| LoadError::at_line(path, number + 1, format!("'{}' is not an element", fields[0])))?;
        let position = numbers::<3>(path, number + 1, &fields[1..4])?;
        builder.atom(Vec3::from_array(position), element, "", "", None);
    }
    Ok(builder.finish())
}

/// The first `N` of `fields` (of line `line` of `path`) as finite numbers.
pub(super) fn numbers<const N: usize>(path: &Path, line: usize, fields: &[&str]) -> Result<[f32; N], LoadError> {
    let mut values = [0.0f32; N];
    for (value, field) in values.iter_mut().zip(fields) {
        *value = field
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| LoadError::at_line(path, line, format!("'{field}' is not a number")))?;
    }
    Ok(values)
}

/// The element of an XYZ atom: an atomic number, or the letters a symbol or label starts with.
/// GROMACS `.gro`: a title line, the atom count, one fixed-column line per atom (residue number
/// and name, atom name and number in four 5-character fields, then x y z in nanometres, whose
/// field width follows from the distance between their decimal points, as GROMACS reads them;
/// velocities after them ignored), the box. The first frame only. Elements from the atom names:
/// a monatomic ion's name repeats its residue's (`NA`, `CL-`, `CA`; or the residue is `ION`),
/// otherwise the first letter.
pub(super) fn load_gro(path: &Path, bytes: &[u8], options: &MoleculeOptions) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|_| LoadError::new(path, "GRO file is not text"))?;
    let mut lines = text.lines().enumerate().skip(1);
    let (number, count_line) = lines
        .next()
        .ok_or_else(|| LoadError::new(path, "the file ends before the number of atoms (line 2)"))?;
    let count = atom_count(path, number, count_line)?;
    let mut builder = Builder::new(scene_name(path), *options);
    for read in 0..count {
        let (number, line) = lines
            .next()
            .ok_or_else(|| LoadError::new(path, format!("the file ends after {read} of its {count} atoms")))?;
        let bad = |what: &str| LoadError::at_line(path, number + 1, what.to_string());
        let (Some(residue), Some(atom), Some(coordinates)) = (line.get(5..10), line.get(10..15), line.get(20..)) else {
            return Err(bad(
                "an atom line needs 20 columns of residue and atom fields, then x y z",
            ));
        };
        let points: Vec<usize> = coordinates.match_indices('.').map(|(i, _)| i).take(2).collect();
        let width = match points[..] {
            [first, second] if second > first => second - first,
            _ => return Err(bad("expected x y z with decimal points after column 20")),
        };
        let field = |k: usize| coordinates.get(k * width..((k + 1) * width).min(coordinates.len()));
        let mut xyz = [0f32; 3];
        for (k, value) in xyz.iter_mut().enumerate() {
            let token = field(k).unwrap_or("").trim();
            *value = token
                .parse::<f32>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(&format!("coordinate {} is not a number: '{token}'", ["x", "y", "z"][k])))?;
        }
        let (residue, atom) = (residue.trim(), atom.trim());
        // `NA+`, `CL-`, `ION`: the residue name of an ion, less its charge.
        let residue_element = residue.trim_end_matches(|c: char| matches!(c, '+' | '-') || c.is_ascii_digit());
        let ion = (atom.eq_ignore_ascii_case(residue_element) || residue.eq_ignore_ascii_case("ION"))
            && TWO_LETTER_ELEMENTS.contains(&atom.to_ascii_uppercase().as_str());
        let element = if ion { xyz_element(atom) } else { None }.unwrap_or_else(|| guess_element(atom));
        // Nanometres to the angstroms of the radii.
        builder.atom(Vec3::from_array(xyz) * 10.0, element, residue, "", None);
    }
    Ok(builder.finish())
}

pub(super) fn xyz_element(token: &str) -> Option<&'static str> {
    if let Ok(number) = token.parse::<usize>() {
        return pdbtbx::Element::new(number).map(|e| e.symbol());
    }
    let letters: String = token.chars().take_while(|c| c.is_ascii_alphabetic()).collect();
    pdbtbx::Element::from_symbol(letters).map(|e| e.symbol())
}

#[cfg(test)]
mod tests {
    use super::*;
    /// A PDB of three alanines, a glycine and a haem iron, B-factors 10 to 50.
    fn five_atoms(coloring: MoleculeColoring) -> Scene {
        let line = |serial: usize, residue: &str, element: &str, x: f32, b: f32| {
            format!(
                "ATOM  {serial:>5} {:<4} {residue:>3} A{serial:>4}    {x:>8.3}{:>8.3}{:>8.3}{:>6.2}{b:>6.2}          {element:>2}\n",
                element,
                0.0,
                0.0,
                1.0
            )
        };
        let text = [
            line(1, "ALA", "C", 0.0, 10.0),
            line(2, "ALA", "C", 3.0, 20.0),
            line(3, "ALA", "C", 6.0, 30.0),
            line(4, "GLY", "C", 9.0, 40.0),
            line(5, "HEM", "FE", 12.0, 50.0),
        ]
        .concat()
            + "END\n";
        let options = MoleculeOptions {
            coloring,
            ..MoleculeOptions::default()
        };
        load_pdbtbx(Path::new("five.pdb"), text.as_bytes(), false, &options).unwrap()
    }

    /// By B-factor: blue at the file's 5th percentile and below, white at the middle, red at the
    /// 95th and above; by residue: shapely's colours, magenta for a residue it does not list.
    #[test]
    fn atoms_are_coloured_by_b_factor_and_by_residue() {
        let scene = five_atoms(MoleculeColoring::BFactor);
        let colors: Vec<[f32; 3]> = scene.spheres.iter().map(|s| s.color).collect();
        assert_eq!(
            colors[0],
            b_factor_color(0.0, 1.0, 2.0),
            "the lowest is the ramp's blue"
        );
        assert!(colors[0][2] > 3.0 * colors[0][0], "{:?}", colors[0]);
        assert!(
            colors[2].iter().all(|&c| (c - 1.0).abs() < 1e-5),
            "the median is white: {:?}",
            colors[2]
        );
        assert!(colors[4][0] > 3.0 * colors[4][2], "{:?}", colors[4]);
        assert!(colors[1][2] > colors[1][0] && colors[3][0] > colors[3][2]);
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);

        let scene = five_atoms(MoleculeColoring::Residue);
        let srgb = |rgb: [f32; 3]| rgb.map(|c| (ssrao_core::shading::linear_to_srgb(c) * 255.0).round() as u8);
        assert_eq!(srgb(scene.spheres[0].color), [140, 255, 140]);
        assert_eq!(scene.spheres[0].color, scene.spheres[2].color);
        assert_eq!(srgb(scene.spheres[3].color), [255, 255, 255]);
        assert_eq!(srgb(scene.spheres[4].color), [255, 0, 255]);
    }

    /// A file without B-factors is coloured by element and says so.
    #[test]
    fn a_file_without_b_factors_keeps_element_colours_with_a_warning() {
        let text = "3\nwater\nO 0 0 0\nH 0.76 0.59 0\nH -0.76 0.59 0\n";
        let options = MoleculeOptions {
            coloring: MoleculeColoring::BFactor,
            ..MoleculeOptions::default()
        };
        let scene = load_xyz(Path::new("w.xyz"), text.as_bytes(), &options).unwrap();
        assert_eq!(scene.spheres[0].color, cpk_color("O"));
        assert!(scene.warnings[0].contains("no B-factors"), "{:?}", scene.warnings);
    }

    /// The chain colours: every hue of the OKLab circle at the three lightness levels is inside
    /// the sRGB gamut, and 100 chains get 100 colours, neighbours in the file far apart.
    #[test]
    fn chain_colours_are_distinct_for_a_hundred_chains() {
        for level in [0.70, 0.62, 0.78] {
            for step in 0..720 {
                let hue = step as f64 * std::f64::consts::TAU / 720.0;
                let rgb = super::oklab_to_linear_srgb_unclamped(level, 0.10 * hue.cos(), 0.10 * hue.sin());
                assert!(
                    rgb.iter().all(|c| (0.0..=1.0).contains(c)),
                    "L {level}, hue {hue}: {rgb:?}"
                );
            }
        }
        let colours: Vec<[f32; 3]> = (0..100).map(super::chain_color).collect();
        let distance = |p: [f32; 3], q: [f32; 3]| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f32>().sqrt();
        for i in 0..100 {
            for j in 0..i {
                let apart = distance(colours[i], colours[j]);
                // Linear RGB distances: within 8 of each other in the file's order, clearly
                // different; any two, not the same colour.
                assert!(
                    apart > if i - j <= 8 { 0.05 } else { 0.004 },
                    "chains {j} and {i}: {apart}"
                );
            }
        }
    }

    use super::decode_hybrid36;

    #[test]
    fn hybrid36_decodes_like_the_reference_implementation() {
        assert_eq!(decode_hybrid36("99999", 5), Some(99_999));
        assert_eq!(decode_hybrid36("A0000", 5), Some(100_000));
        assert_eq!(decode_hybrid36("A0001", 5), Some(100_001));
        assert_eq!(decode_hybrid36("ZZZZZ", 5), Some(43_770_015));
        assert_eq!(decode_hybrid36("a0000", 5), Some(43_770_016));
        assert_eq!(decode_hybrid36("A000", 4), Some(10_000));
        assert_eq!(decode_hybrid36("Ab00", 4), None);
    }
}
