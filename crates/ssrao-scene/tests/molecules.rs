//! Molecule loaders (PDB, mmCIF, PQR, XYZ, GRO, SD/MOL, MOL2) on real files and made-up records.

mod common;

use common::*;
use ssrao_scene::load::MoleculeOptions;
use ssrao_scene::{load, LoadOptions};

#[test]
fn crambin_keeps_the_first_alternative_location() {
    let scene = load_default(&repo_data("molecules/1ejg_crambin.pdb"));
    // 468 atoms without alternative location + 169 of location A (counted independently).
    assert_eq!(scene.spheres.len(), 637);
    let options = LoadOptions {
        molecule: MoleculeOptions {
            drop_hydrogens: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let no_h = load(&repo_data("molecules/1ejg_crambin.pdb"), &options).unwrap();
    assert!(
        no_h.spheres.len() < 637 && no_h.spheres.len() > 300,
        "{}",
        no_h.spheres.len()
    );
    assert!(no_h.spheres.iter().all(|s| s.radius > 1.3), "no hydrogen radii left");
}

#[test]
fn pdb_and_mmcif_of_3o21_give_the_same_atoms() {
    let pdb = load_default(&repo_data("molecules/3o21.pdb.gz"));
    let cif = load_default(&repo_data("molecules/3o21.cif.gz"));
    assert_eq!(pdb.spheres.len(), 12793);
    assert_eq!(cif.spheres.len(), pdb.spheres.len());
    let key = |s: &ssrao_scene::Sphere| {
        let c = (s.center * 1000.0).round();
        (c.x as i64, c.y as i64, c.z as i64, (s.radius * 100.0).round() as i32)
    };
    let mut a: Vec<_> = pdb.spheres.iter().map(key).collect();
    let mut b: Vec<_> = cif.spheres.iter().map(key).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b);
    let options = LoadOptions {
        molecule: MoleculeOptions {
            drop_water: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let without_water = load(&repo_data("molecules/3o21.pdb.gz"), &options).unwrap();
    assert!(without_water.spheres.len() < 12793);
}

#[test]
fn pqr_uses_its_radius_column() {
    let Some(path) = shared_data("molecules/1a2c_thrombin.pqr") else {
        return;
    };
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 5313);
    // First atom: "N ILE 16 5.007 -9.234 18.432 -0.3000 1.8500".
    let first = scene.spheres[0];
    assert_eq!(first.radius, 1.85);
    assert!((first.center - glam::Vec3::new(5.007, -9.234, 18.432)).length() < 1e-4);
}

#[test]
fn ribosome_loads() {
    let Some(path) = shared_data("molecules/6zu5_ribosome.cif.gz") else {
        return;
    };
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 165_175);
    assert_eq!(scene.molecule.map(|m| m.chains), Some(74));
}

#[test]
fn pdb_with_hybrid36_serials_loads() {
    // Beyond 99,999 atoms, PDB writers number atoms in hybrid-36 ("A0000" = 100,000).
    let text = std::fs::read_to_string(repo_data("molecules/1ejg_crambin.pdb")).unwrap();
    let mut serial = 0;
    let patched: String = text
        .lines()
        .map(|line| {
            if (line.starts_with("ATOM  ") || line.starts_with("HETATM")) && line.len() > 11 {
                serial += 1;
                let code = format!("A{:04}", serial % 10000);
                format!("{}{}{}", &line[..6], code, &line[11..])
            } else {
                line.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hybrid36.pdb");
    std::fs::write(&path, patched).unwrap();
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 637);
}

#[test]
fn pdb_records_without_element_columns_load_with_inferred_elements() {
    // Older programs and trimmed files end ATOM records at the B-factor (column 66), leaving out
    // the element columns that pdbtbx requires: crambin cut so must give the same atoms, with
    // the same van der Waals radii (hydrogens named HG21 etc. included).
    let text = std::fs::read_to_string(repo_data("molecules/1ejg_crambin.pdb")).unwrap();
    let cut: String = text
        .lines()
        .map(|line| {
            if line.starts_with("ATOM  ") || line.starts_with("HETATM") {
                line[..66.min(line.len())].to_string()
            } else {
                line.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.pdb");
    std::fs::write(&path, cut).unwrap();
    let original = load_default(&repo_data("molecules/1ejg_crambin.pdb"));
    let trimmed = load_default(&path);
    assert_eq!(trimmed.spheres.len(), original.spheres.len());
    for (a, b) in trimmed.spheres.iter().zip(&original.spheres) {
        assert_eq!((a.center, a.radius), (b.center, b.radius));
    }
    // A two-letter element in columns 13-14 of a HETATM record (calcium, zinc) against the
    // C-alpha " CA " of an ATOM record.
    let records = "ATOM      1  CA  ALA A   1       0.000   0.000   0.000  1.00 10.00\n\
                   HETATM    2 CA    CA A 101       5.000   0.000   0.000  1.00 10.00\n\
                   HETATM    3 ZN    ZN A 102      10.000   0.000   0.000  1.00 10.00\n";
    let path = dir.path().join("ions.pdb");
    std::fs::write(&path, records).unwrap();
    let radii: Vec<f32> = load_default(&path).spheres.iter().map(|s| s.radius).collect();
    use ssrao_scene::load::vdw_radius;
    assert_eq!(radii, [vdw_radius("C"), vdw_radius("CA"), vdw_radius("ZN")]);
    assert_ne!(vdw_radius("CA"), vdw_radius("C"));
}

#[test]
fn ball_and_stick_finds_the_bonds_of_crambin() {
    let options = LoadOptions {
        molecule: MoleculeOptions {
            style: ssrao_scene::load::MoleculeStyle::BallAndStick,
            ..Default::default()
        },
        ..Default::default()
    };
    let scene = load(&repo_data("molecules/1ejg_crambin.pdb"), &options).unwrap();
    assert_eq!(scene.spheres.len(), 637);
    // Two half-sticks per bond; an organic molecule has about one bond per atom (hydrogens
    // included), so between 0.9 and 1.2 bonds per atom.
    let bonds = scene.cylinders.len() / 2;
    assert!(
        bonds * 10 > 637 * 9 && bonds * 10 < 637 * 12,
        "{bonds} bonds for 637 atoms"
    );
    assert!(
        scene.cylinders.iter().all(|c| c.a.distance(c.b) < 1.2),
        "half-bonds are short"
    );
    assert!(scene.spheres.iter().all(|s| s.radius < 0.5));
}

/// XYZ: symbols, labels and atomic numbers, extra columns ignored, only the first frame of a
/// trajectory; the radii and colours of the elements as for PDB files.
#[test]
fn xyz_files_load_their_first_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("water.xyz");
    std::fs::write(
        &path,
        "3\nwater, two frames\nO 0.0 0.0 0.117 0.5\nH1 0.0 0.757 -0.469\n1 0.0 -0.757 -0.469\n\
         3\nsecond frame\nO 9 9 9\nH 9 9 9\nH 9 9 9\n",
    )
    .unwrap();
    let scene = load(&path, &LoadOptions::default()).unwrap();
    assert_eq!(scene.spheres.len(), 3);
    assert_eq!(scene.spheres[0].center, glam::Vec3::new(0.0, 0.0, 0.117));
    assert_eq!(scene.spheres[2].center, glam::Vec3::new(0.0, -0.757, -0.469));
    let radii: Vec<f32> = scene.spheres.iter().map(|s| s.radius).collect();
    assert_eq!(radii, vec![1.52, 1.20, 1.20]);
    assert_eq!(scene.molecule.map(|m| m.atoms), Some(3));
    let options = LoadOptions {
        molecule: MoleculeOptions {
            drop_hydrogens: true,
            ..Default::default()
        },
        ..Default::default()
    };
    assert_eq!(load(&path, &options).unwrap().spheres.len(), 1);
}

/// Records as MD and docking programs write them, which pdbtbx rejects but every viewer draws:
/// no occupancy or B-factor, `*****` serials past 99,999 atoms, `inf` occupancies, a charge
/// column holding something else (a PDBQT atom type, a bare `0`), a four-letter residue name.
#[test]
fn pdb_records_from_md_and_docking_programs_load() {
    let records = [
        "ATOM      1  N   ALA A   1       0.201  20.138  10.790                       N",
        "ATOM  *****  OH2 TIP3 2391      67.275  48.893  23.568  1.00  0.00      TIP3",
        "ATOM      3  C   MOL     1       3.451   0.685   0.000   inf   inf           C  ",
        "ATOM      4  N   LEU     1      32.310  13.778  14.372  1.00  0.00      SYST N 0",
        "ATOM      5  HN1 PRO A   2      14.830 -12.090  26.629  1.00  0.00     0.278 HD",
        "HETATM    6 ZN    ZN A 102      10.000   0.000   0.000  1.00 10.00          ZN2+",
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("md.pdb");
    std::fs::write(&path, records.join("\n")).unwrap();
    let scene = load_default(&path);
    // pdbtbx orders atoms by chain and residue; the loader keeps that order.
    let mut centers: Vec<[f32; 3]> = scene.spheres.iter().map(|s| s.center.to_array()).collect();
    centers.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(
        centers,
        [
            [0.201, 20.138, 10.790],
            [3.451, 0.685, 0.0],
            [10.0, 0.0, 0.0],
            [14.830, -12.090, 26.629],
            [32.310, 13.778, 14.372],
            [67.275, 48.893, 23.568],
        ]
    );
    // The elements' van der Waals radii: both nitrogens alike, the PDBQT "HD" (a polar
    // hydrogen) the smallest, carbon larger than nitrogen and oxygen.
    let radius_at = |x: f32| scene.spheres.iter().find(|s| s.center.x == x).unwrap().radius;
    let (n1, o, c, n2, h) = (
        radius_at(0.201),
        radius_at(67.275),
        radius_at(3.451),
        radius_at(32.310),
        radius_at(14.830),
    );
    assert_eq!(n1, n2);
    assert!(h < o && o < n1 && n1 < c, "H {h} O {o} N {n1} C {c}");
    // Coordinates that are not numbers are still an error, naming the line.
    let mut broken = records.to_vec();
    broken[2] = "ATOM      3  C   MOL     1       3.451   0.685   x.000  1.00  0.00           C";
    expect_error(
        "broken-md.pdb",
        broken.join("\n").as_bytes(),
        "broken-md.pdb:3: the coordinates",
    );
}

/// Alternative locations: the ordered atoms and the first location's, each once; a residue of
/// another name with the same number and no alternative location (MD files whose residue
/// numbers wrap past 9999) is kept, not taken for a second conformer.
#[test]
fn alternative_locations_and_shared_residue_numbers() {
    let records = "ATOM      1  N   SER A   1       0.000   0.000   0.000  1.00 10.00           N\n\
                   ATOM      2  CA  SER A   1       1.500   0.000   0.000  1.00 10.00           C\n\
                   ATOM      3  CB ASER A   1       2.000   1.500   0.000  0.50 10.00           C\n\
                   ATOM      4  CB BSER A   1       2.000  -1.500   0.000  0.50 10.00           C\n\
                   ATOM      5  OG ASER A   1       2.500   2.500   0.000  0.50 10.00           O\n\
                   ATOM      6  OG BSER A   1       2.500  -2.500   0.000  0.50 10.00           O\n\
                   ATOM      7  OW  HOH A   1       5.000   0.000   0.000  1.00 10.00           O\n\
                   ATOM      8  N   ALA A   2       8.000   0.000   0.000  1.00 10.00           N\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("alt.pdb");
    std::fs::write(&path, records).unwrap();
    let scene = load_default(&path);
    let mut centers: Vec<[f32; 2]> = scene.spheres.iter().map(|s| [s.center.x, s.center.y]).collect();
    centers.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(
        centers,
        [[0.0, 0.0], [1.5, 0.0], [2.0, 1.5], [2.5, 2.5], [5.0, 0.0], [8.0, 0.0]]
    );
}

/// GROMACS `.gro`: nanometres become angstroms, velocities are ignored, the field width
/// follows the precision (here 4 decimals), ions are told from atoms by their residue names,
/// water (SOL) can be left out; a cut line names itself.
#[test]
fn gromacs_gro_files_load() {
    let text = "protein in water t= 0.0\n    6\n\
                \x20   1MET      N    1   0.1000   0.2000   0.3000  0.1 0.2 0.3\n\
                \x20   1MET     CA    2   0.2500   0.2000   0.3000\n\
                \x20   2SOL     OW    3   1.0000  -1.0000   0.5000\n\
                \x20   2SOL    HW1    4   1.0900  -1.0000   0.5000\n\
                \x20   3NA+     NA    5  -2.0000   0.0000   0.0000\n\
                \x20   4CA      CA    6   2.0000   0.0000   0.0000\n\
                \x20  5.00000   5.00000   5.00000\n";
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("box.gro");
    std::fs::write(&path, text).unwrap();
    let scene = load_default(&path);
    let expected = [
        [1.0, 2.0, 3.0],
        [2.5, 2.0, 3.0],
        [10.0, -10.0, 5.0],
        [10.9, -10.0, 5.0],
        [-20.0, 0.0, 0.0],
        [20.0, 0.0, 0.0],
    ];
    assert_eq!(scene.spheres.len(), expected.len());
    for (sphere, centre) in scene.spheres.iter().zip(expected) {
        assert!(
            sphere.center.distance(glam::Vec3::from_array(centre)) < 1e-5,
            "{:?} vs {centre:?}",
            sphere.center
        );
    }
    let radii: Vec<f32> = scene.spheres.iter().map(|s| s.radius).collect();
    // N, C (the C-alpha), O, H; then sodium and calcium, larger than any of them.
    assert!(
        radii[3] < radii[2] && radii[2] < radii[0] && radii[0] < radii[1],
        "{radii:?}"
    );
    assert!(
        radii[4] > radii[1] && radii[5] > radii[1] && radii[4] != radii[5],
        "{radii:?}"
    );
    let dry = LoadOptions {
        molecule: MoleculeOptions {
            drop_water: true,
            ..Default::default()
        },
        ..Default::default()
    };
    assert_eq!(load(&path, &dry).unwrap().spheres.len(), 4);
    let cut: String = text.lines().take(4).map(|l| format!("{l}\n")).collect::<String>() + "    2SOL     OW\n";
    expect_error("cut.gro", cut.as_bytes(), "cut.gro:5");
}

/// An mmCIF category ssrao does not need, quoted in a way pdbtbx's lexer does not follow
/// (a helix named `'A'"'` and a multi-line text field, as in Biopython's 1MOM test file): the
/// atoms are still read, the same as without it.
#[test]
fn mmcif_with_a_category_pdbtbx_cannot_lex_still_loads_its_atoms() {
    let original = String::from_utf8(gunzip(&repo_data("molecules/3o21.cif.gz"))).unwrap();
    let (data, rest) = original.split_once('\n').unwrap();
    let odd = "loop_\n_struct_conf.conf_type_id\n_struct_conf.id\n_struct_conf.pdbx_PDB_helix_id\n\
               _struct_conf.details\n\
               TURN_P TURN_P1 'A'\"' \n;TYPE I'\n;\nTURN_P TURN_P2 BC 'TYPE I'\n#\n";
    let patched = format!("{data}\n{odd}{rest}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("odd.cif");
    std::fs::write(&path, &patched).unwrap();
    let expected = load_default(&repo_data("molecules/3o21.cif.gz"));
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), expected.spheres.len());
    assert_eq!(scene.spheres[100].center, expected.spheres[100].center);
}

/// Caffeine written by Open Babel 3.1.1 as V2000 and V3000 SD files, MOL2 and XYZ: the same atoms
/// from every reader, and the files' bond tables for the ball-and-stick style.
#[test]
fn sd_and_mol2_files_load_their_atoms_and_bond_tables() {
    let reference = load_default(&repo_data("molecules/caffeine.xyz"));
    assert_eq!(reference.spheres.len(), 24);
    let ball_and_stick = LoadOptions {
        molecule: MoleculeOptions {
            style: ssrao_scene::load::MoleculeStyle::BallAndStick,
            ..Default::default()
        },
        ..Default::default()
    };
    for name in ["caffeine.sdf", "caffeine_v3000.sdf", "caffeine.mol2"] {
        let path = repo_data(&format!("molecules/{name}"));
        let scene = load_default(&path);
        assert_eq!(atoms(&scene), atoms(&reference), "{name}");
        assert_eq!(scene.molecule.unwrap().atoms, 24);
        // 25 bonds, two half-sticks each.
        assert_eq!(load(&path, &ball_and_stick).unwrap().cylinders.len(), 50, "{name}");
        let no_hydrogens = LoadOptions {
            molecule: MoleculeOptions {
                drop_hydrogens: true,
                ..ball_and_stick.molecule
            },
            ..Default::default()
        };
        let heavy = load(&path, &no_hydrogens).unwrap();
        // 14 heavy atoms; the 10 bonds to hydrogens go with them.
        assert_eq!((heavy.spheres.len(), heavy.cylinders.len()), (14, 30), "{name}");
    }
    // The bond table is drawn as it is, not bonds found by distance: a bond between the two
    // methyl carbons 1 and 14 (6.7 angstrom apart) appears.
    let text = std::fs::read_to_string(repo_data("molecules/caffeine.sdf")).unwrap();
    let edited = text
        .replacen(" 24 25  0", " 24 26  0", 1)
        .replacen("M  END", "  1 14  1  0  0  0  0\nM  END", 1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bonded.sdf");
    std::fs::write(&path, edited).unwrap();
    let scene = load(&path, &ball_and_stick).unwrap();
    let (carbon1, carbon14) = (scene.spheres[0].center, scene.spheres[13].center);
    assert!(carbon1.distance(carbon14) > 6.0);
    let middle = (carbon1 + carbon14) * 0.5;
    assert_eq!(scene.cylinders.len(), 52);
    assert!(scene.cylinders.iter().any(|c| c.a == carbon1 && c.b == middle));

    // Several records: the first is shown, and the name says so.
    let two = load_default(&repo_data("molecules/two.sdf"));
    assert_eq!(atoms(&two), atoms(&reference));
    assert!(two.name.ends_with("(molecule 1 of 2)"), "{}", two.name);
}

/// Crambin (with its alternate locations) converted from the PDB file by Open Babel: every atom
/// the PDB reader keeps is in the MOL2 file, at the same place with the same radius.
#[test]
fn a_protein_in_mol2_matches_its_pdb() {
    let mol2 = load_default(&repo_data("molecules/crambin.mol2.gz"));
    assert_eq!(mol2.spheres.len(), 831);
    let pdb = load_default(&repo_data("molecules/1ejg_crambin.pdb"));
    for (center, radius) in atoms(&pdb) {
        assert!(
            atoms(&mol2)
                .iter()
                .any(|&(c, r)| c.distance(center) < 1e-3 && r == radius),
            "PDB atom at {center} (radius {radius}) is not in the MOL2 file"
        );
    }
}

#[test]
fn broken_sd_and_mol2_files_name_the_line() {
    let caffeine = std::fs::read_to_string(repo_data("molecules/caffeine.sdf")).unwrap();
    let lines: Vec<&str> = caffeine.lines().collect();
    expect_error(
        "short.sdf",
        lines[..10].join("\n").as_bytes(),
        "after 6 of its 24 atoms",
    );
    expect_error(
        "element.sdf",
        caffeine.replacen("0.0333 C ", "0.0333 Xq", 1).as_bytes(),
        ":5: 'Xq' is not an element",
    );
    expect_error(
        "counts.sdf",
        b"name\nprogram\n\nnot counts V2000\n",
        ":4: expected the atom and bond counts",
    );
    expect_error(
        "bond.sdf",
        caffeine.replacen("  1  2  1  0", "  1 99  1  0", 1).as_bytes(),
        ":29: bond 1-99",
    );
    expect_error(
        "v3000.sdf",
        b"x\n\n\n  0  0  0     0  0            999 V3000\nM  V30 BEGIN CTAB\nM  V30 BEGIN ATOM\nM  \
            V30 1 C 0 zero 0 0\n",
        ":7: 'zero' is not a number",
    );
    let mol2 = std::fs::read_to_string(repo_data("molecules/caffeine.mol2")).unwrap();
    expect_error(
        "coordinate.mol2",
        mol2.replacen("-1.1367", "-1.1.367", 1).as_bytes(),
        ":8: '-1.1.367' is not a number",
    );
    expect_error("nothing.mol2", b"# comment only\n", "no @<TRIPOS>MOLECULE");
    expect_error("noatoms.mol2", b"@<TRIPOS>MOLECULE\nx\n 0 0\n", "no atoms");
}
