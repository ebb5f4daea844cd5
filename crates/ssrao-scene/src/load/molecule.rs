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
}

/// How atoms are coloured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MoleculeColoring {
    /// CPK colours by element.
    #[default]
    Element,
    /// One colour per chain.
    Chain,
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

const CHAIN_PALETTE: [[f32; 3]; 8] = [
    [0.35, 0.55, 0.85],
    [0.85, 0.55, 0.35],
    [0.45, 0.75, 0.45],
    [0.8, 0.4, 0.5],
    [0.6, 0.5, 0.8],
    [0.75, 0.7, 0.35],
    [0.35, 0.7, 0.75],
    [0.7, 0.7, 0.7],
];

fn is_water(residue: &str) -> bool {
    matches!(residue.trim(), "HOH" | "WAT" | "DOD" | "H2O")
}

/// Collects atoms into a scene.
struct Builder {
    scene: Scene,
    options: MoleculeOptions,
    chains: Vec<String>,
}

impl Builder {
    fn new(name: String, options: MoleculeOptions) -> Builder {
        let mut scene = Scene::new(name);
        scene.view = ViewHint::Framing {
            direction: Vec3::Z,
            up: Vec3::Y,
        };
        Builder {
            scene,
            options,
            chains: Vec::new(),
        }
    }

    fn atom(&mut self, position: Vec3, element: &str, residue: &str, chain: &str, radius: Option<f32>) {
        let hydrogen = matches!(element.to_ascii_uppercase().as_str(), "H" | "D");
        if (self.options.drop_water && is_water(residue)) || (self.options.drop_hydrogens && hydrogen) {
            return;
        }
        let color = match self.options.coloring {
            MoleculeColoring::Element => cpk_color(element),
            MoleculeColoring::Chain => {
                let index = self.chains.iter().position(|c| c == chain).unwrap_or_else(|| {
                    self.chains.push(chain.to_string());
                    self.chains.len() - 1
                });
                CHAIN_PALETTE[index % CHAIN_PALETTE.len()]
            }
        };
        let radius = radius.unwrap_or_else(|| vdw_radius(element));
        self.scene.spheres.push(Sphere {
            center: position,
            radius,
            color,
        });
    }
}

fn scene_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// PDB or mmCIF through pdbtbx: first model only, first alternative location of each atom.
pub(super) fn load_pdbtbx(
    path: &Path,
    bytes: &[u8],
    mmcif: bool,
    options: &MoleculeOptions,
) -> Result<Scene, LoadError> {
    let format = if mmcif {
        pdbtbx::Format::Mmcif
    } else {
        pdbtbx::Format::Pdb
    };
    let (pdb, _warnings) = pdbtbx::ReadOptions::new()
        .set_format(format)
        .set_level(pdbtbx::StrictnessLevel::Loose)
        .set_only_first_model(true)
        // Geometry needs only the coordinate records; skipping the rest also skips validations
        // (SEQRES against residues) that reject files that are fine to draw.
        .set_only_atomic_coords(true)
        .read_raw(std::io::BufReader::new(bytes))
        .map_err(|errors| {
            let first = errors
                .iter()
                .find(|e| e.level() == pdbtbx::ErrorLevel::BreakingError)
                .or(errors.first())
                .map(|e| e.to_string())
                .unwrap_or_else(|| "unreadable".into());
            LoadError::new(path, first.replace('\n', " ").trim().to_string())
        })?;
    let mut builder = Builder::new(scene_name(path), *options);
    for chain in pdb.chains() {
        for residue in chain.residues() {
            let residue_name = residue.name().unwrap_or("");
            // Alternative locations: keep the first conformer of each residue.
            if let Some(conformer) = residue.conformers().next() {
                for atom in conformer.atoms() {
                    let (x, y, z) = atom.pos();
                    let element = atom
                        .element()
                        .map(|e| e.symbol())
                        .unwrap_or_else(|| guess_element(atom.name()));
                    builder.atom(
                        Vec3::new(x as f32, y as f32, z as f32),
                        element,
                        residue_name,
                        chain.id(),
                        None,
                    );
                }
            }
        }
    }
    Ok(builder.scene)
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
        let mut values = [0.0f32; 5];
        for (v, f) in values.iter_mut().zip(tail) {
            *v = f
                .parse::<f32>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| LoadError::at_line(path, number + 1, format!("'{f}' is not a number")))?;
        }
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
    Ok(builder.scene)
}
