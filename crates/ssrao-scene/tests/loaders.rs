//! Loaders on real files (committed small ones, and ../shared/data), and on broken copies.

use ssrao_scene::load::MoleculeOptions;
use ssrao_scene::{load, LoadOptions, Scene};
use std::path::{Path, PathBuf};

fn repo_data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rel)
}

/// A file of the shared data set; `None` (with a notice) when it is absent outside CI.
fn shared_data(rel: &str) -> Option<PathBuf> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data")
        .join(rel);
    if path.exists() {
        return Some(path);
    }
    assert!(std::env::var("CI").is_err(), "CI must provide ../shared/data/{rel}");
    eprintln!("note: ../shared/data/{rel} not present; test body not run");
    None
}

fn load_default(path: &Path) -> Scene {
    load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn gunzip(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_end(&mut out)
        .unwrap();
    out
}

fn triangles(scene: &Scene) -> usize {
    scene.meshes.iter().map(|m| m.triangles.len()).sum()
}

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
fn ply_and_stl_in_ascii_and_binary() {
    use glam::Vec3;
    // A tetrahedron, written in the four encodings.
    let v = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
    let faces = [[0u32, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let dir = tempfile::tempdir().unwrap();
    let mut ascii_ply = String::from("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n");
    for p in v {
        ascii_ply += &format!("{} {} {}\n", p.x, p.y, p.z);
    }
    for f in faces {
        ascii_ply += &format!("3 {} {} {}\n", f[0], f[1], f[2]);
    }
    std::fs::write(dir.path().join("a.ply"), ascii_ply).unwrap();
    let mut binary_ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in v {
        for c in p.to_array() {
            binary_ply.extend(c.to_le_bytes());
        }
    }
    for f in faces {
        binary_ply.push(3);
        for i in f {
            binary_ply.extend((i as i32).to_le_bytes());
        }
    }
    std::fs::write(dir.path().join("b.ply"), binary_ply).unwrap();
    let mut ascii_stl = String::from("solid t\n");
    let mut binary_stl = vec![0u8; 80];
    binary_stl.extend(4u32.to_le_bytes());
    for f in faces {
        let [a, b, c] = f.map(|i| v[i as usize]);
        let n = (b - a).cross(c - a).normalize();
        ascii_stl += &format!("facet normal {} {} {}\nouter loop\n", n.x, n.y, n.z);
        for p in [a, b, c] {
            ascii_stl += &format!("vertex {} {} {}\n", p.x, p.y, p.z);
        }
        ascii_stl += "endloop\nendfacet\n";
        for p in [n, a, b, c] {
            for x in p.to_array() {
                binary_stl.extend(x.to_le_bytes());
            }
        }
        binary_stl.extend([0u8, 0]);
    }
    ascii_stl += "endsolid t\n";
    std::fs::write(dir.path().join("a.stl"), ascii_stl).unwrap();
    std::fs::write(dir.path().join("b.stl"), binary_stl).unwrap();
    for name in ["a.ply", "b.ply", "a.stl", "b.stl"] {
        let scene = load_default(&dir.path().join(name));
        assert_eq!(triangles(&scene), 4, "{name}");
        let (center, radius) = scene.bounding_sphere().unwrap();
        assert!(
            (center - Vec3::splat(0.5)).length() < 1e-6 && radius > 0.8 && radius < 0.9,
            "{name}: {center:?} {radius}"
        );
        // Normals point out of the tetrahedron (it is closed and consistently wound).
        let m = &scene.meshes[0];
        for (tri, p) in m
            .triangles
            .iter()
            .zip(m.triangles.iter().map(|t| m.positions[t[0] as usize]))
        {
            let n = m.normals[tri[0] as usize];
            assert!(n.dot(p - Vec3::splat(0.25)) > 0.0, "{name}: inward normal");
        }
    }
}

#[test]
fn meshes_load_with_their_triangle_counts() {
    let fence = load_default(&repo_data("meshes/fence/fence.obj"));
    // 19,368 fan triangles, of which 128 have exactly zero area and are dropped (counted
    // independently from the file).
    assert_eq!(triangles(&fence), 19_240);
    assert!(fence.meshes.iter().all(|m| m.normals.len() == m.positions.len()));
    if let Some(p) = shared_data("meshes/teddyBear/teddyBear.obj") {
        assert_eq!(triangles(&load_default(&p)), 27_552);
    }
    if let Some(p) = shared_data("meshes/bunny00.off") {
        assert_eq!(triangles(&load_default(&p)), 75_408);
    }
    if let Some(p) = shared_data("meshes/2CylinderEngine.glb") {
        // 29 meshes with 75,730 triangles, several placed by more than one node: 121,496
        // triangles once every node's instance is drawn (counted from the GLB's JSON), of which
        // 11,160 have zero area (repeated corners) and are dropped.
        let engine = load_default(&p);
        assert_eq!(triangles(&engine), 121_496 - 11_160);
    }
}

#[test]
fn smooth_normals_respect_the_crease_angle() {
    use glam::Vec3;
    // Two triangles folded 90 degrees along a shared edge (0-1).
    let positions = [Vec3::ZERO, Vec3::X, Vec3::Z, -Vec3::Y];
    let tris = [[0, 1, 2], [0, 3, 1]];
    let sharp = ssrao_scene::load::smooth_normals(&positions, &tris, 30.0, [1.0; 3]);
    assert!(
        sharp.normals[..3].iter().all(|n| (n.abs() - Vec3::Y).length() < 1e-6),
        "{:?}",
        sharp.normals
    );
    let smooth = ssrao_scene::load::smooth_normals(&positions, &tris, 120.0, [1.0; 3]);
    let shared = smooth.normals[0];
    assert!(
        (shared.abs() - Vec3::new(0.0, 1.0, 1.0).normalize()).length() < 1e-5,
        "{shared:?}"
    );
}

/// Writes `bytes` to a temporary file named `name` and loads it: must fail, naming the file.
fn expect_error(name: &str, bytes: &[u8], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let result = std::panic::catch_unwind(|| load(&path, &LoadOptions::default()));
    let error = match result {
        Ok(Ok(scene)) => panic!(
            "{name}: loaded {} primitives from a broken file",
            scene.primitive_count()
        ),
        Ok(Err(e)) => e.to_string(),
        Err(_) => panic!("{name}: the loader panicked"),
    };
    assert!(error.contains(name), "{name}: error '{error}' should name the file");
    assert!(
        error.to_lowercase().contains(&needle.to_lowercase()),
        "{name}: error '{error}' should mention '{needle}'"
    );
}

#[test]
fn broken_files_give_errors_not_panics() {
    let obj = std::fs::read(repo_data("meshes/fence/fence.obj")).unwrap();
    expect_error(
        "cube.off",
        b"OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 9\n",
        ":7: vertex index 9 out of range",
    );
    expect_error("short.off", b"OFF\n4 1 0\n0 0 0\n1 0 0\n", "file ends");
    expect_error(
        "word.off",
        b"OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n",
        ":4: expected a vertex coordinate",
    );
    expect_error("garbage.stl", &[0xde, 0xad, 0xbe, 0xef, 1, 2, 3], "STL");
    expect_error(
        "garbage.ply",
        b"ply\nformat ascii 1.0\nelement vertex two\nend_header\n",
        "PLY",
    );
    expect_error("nothing.abc", b"hello", "unknown file format");
    expect_error(
        "count.xyz",
        b"three\nwater\nO 0 0 0\n",
        ":1: expected the number of atoms",
    );
    expect_error(
        "short.xyz",
        b"3\nwater\nO 0 0 0\nH 0.96 0 0\n",
        "ends after 2 of its 3 atoms",
    );
    expect_error(
        "word.xyz",
        b"2\n\nO 0 0 0\nH 0.96 zero 0\n",
        ":4: 'zero' is not a number",
    );
    expect_error("element.xyz", b"1\n\nQq 0 0 0\n", ":3: 'Qq' is not an element");
    expect_error("empty.pdb", b"", "no atoms");
    expect_error("empty.obj", b"# nothing\n", "no geometry");
    expect_error(
        "bad.pqr",
        b"ATOM      1  N    ILE    16       5.007   -9.234   zz.432 -0.3000 1.8500\n",
        ":1: 'zz.432' is not a number",
    );
    expect_error("bad.gltf", b"{\"asset\": 12}", "glTF");
    expect_error(
        "garbage.cif.gz",
        &[0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 0xff, 0xff],
        "gzip",
    );
    // A face line cut in the middle of an OBJ: either an error naming the file, never a panic.
    let mut cut = obj[..obj.len() / 2].to_vec();
    cut.extend_from_slice(b"\nf 1 2 999999\n");
    expect_error("half.obj", &cut, "OBJ");
}

#[test]
fn volumes_load_with_dimensions_spacing_and_a_histogram_isovalue() {
    if let Some(p) = shared_data("volumes/skull_2.9.inr") {
        let scene = load_default(&p);
        let v = &scene.volumes[0];
        assert_eq!(v.dims, [64, 64, 64]);
        assert!((v.spacing - glam::Vec3::new(3.94305, 3.94305, 3.65079)).length() < 1e-5);
        assert!(v.iso > v.data.iter().cloned().fold(f32::INFINITY, f32::min));
        let bytes = std::fs::read(&p).unwrap();
        expect_error("truncated.inr", &bytes[..bytes.len() / 2], "truncated");
        let options = LoadOptions {
            volume: ssrao_scene::load::VolumeOptions { iso: Some(2.9) },
            ..Default::default()
        };
        assert_eq!(load(&p, &options).unwrap().volumes[0].iso, 2.9);
        // An isovalue no voxel reaches (or every voxel does) draws nothing: an error, not an
        // empty picture.
        for iso in [1e6f32, -1e6] {
            let options = LoadOptions {
                volume: ssrao_scene::load::VolumeOptions { iso: Some(iso) },
                ..Default::default()
            };
            let Err(error) = load(&p, &options) else {
                panic!("isovalue {iso}: loaded a volume with no surface");
            };
            let error = error.to_string();
            assert!(
                error.contains("skull_2.9.inr") && error.contains("outside the volume's values"),
                "{error}"
            );
        }
    }
    if let Some(p) = shared_data("volumes/itk_T1UCharRaw.nii.gz") {
        let v = load_default(&p).volumes.remove(0);
        // Stored coronal (its sform: j superior, k anterior): turned onto RAS, 128 x 62 x 128.
        assert_eq!(v.dims, [128, 62, 128]);
        assert_eq!(v.spacing, glam::Vec3::new(2.0, 3.0, 2.0));
        let max = v.data.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
        assert!(max <= 255.0 && v.iso > 0.0 && v.iso < max);
    }
    expect_error("header.inr", b"#INRIMAGE-4#{\nXDIM=4\nYDIM=four\nZDIM=4\n##}\n", "YDIM");
    expect_error("bad.nii", &[0u8; 400], "NIfTI");
}

#[test]
fn otsu_separates_two_populations() {
    let mut values: Vec<f32> = (0..1000).map(|i| (i % 10) as f32 * 0.1).collect();
    values.extend((0..1000).map(|i| 10.0 + (i % 10) as f32 * 0.1));
    let t = ssrao_scene::load::otsu_threshold(&values).unwrap();
    assert!(t > 0.9 && t < 10.0, "{t}");
    assert!(ssrao_scene::load::otsu_threshold(&[1.0; 10]).is_none());
    // A binary mask (and a 0/255 one): half-way between its two values, where the trilinear
    // surface of a one-voxel step lies half-way between the voxels, not on the outer ones.
    for (low, high) in [(0.0, 1.0), (0.0, 255.0), (-500.0, 500.0)] {
        let mask: Vec<f32> = (0..1000).map(|i| if i % 7 == 0 { high } else { low }).collect();
        let t = ssrao_scene::load::otsu_threshold(&mask).unwrap();
        let middle = (low + high) / 2.0;
        assert!((t - middle).abs() <= (high - low) / 255.0, "{t} for {low}/{high}");
    }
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

#[test]
fn raw_volume_with_sidecar() {
    let dir = tempfile::tempdir().unwrap();
    // An 8^3 int16 big-endian ball behind a 16-byte header.
    let mut bytes = vec![0u8; 16];
    for k in 0..8 {
        for j in 0..8 {
            for i in 0..8 {
                let d = ((i as f32 - 3.5).powi(2) + (j as f32 - 3.5).powi(2) + (k as f32 - 3.5).powi(2)).sqrt();
                bytes.extend(((100.0 - 20.0 * d) as i16).to_be_bytes());
            }
        }
    }
    let raw = dir.path().join("ball.raw");
    std::fs::write(&raw, &bytes).unwrap();
    let sidecar = ssrao_scene::load::raw_sidecar_path(&raw);
    std::fs::write(
        &sidecar,
        "# test\ndims = 8 8 8\ntype = int16\nendian = big\noffset = 16\nspacing = 0.5 0.5 1\n",
    )
    .unwrap();
    let scene = load_default(&raw);
    let v = &scene.volumes[0];
    assert_eq!((v.dims, v.spacing), ([8, 8, 8], glam::Vec3::new(0.5, 0.5, 1.0)));
    assert_eq!(
        v.voxel(0, 0, 0),
        (100.0 - 20.0 * (3.0f32 * 3.5 * 3.5).sqrt()) as i16 as f32
    );
    std::fs::write(&sidecar, "dims = 8 8\ntype = int16\n").unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        error.contains("ball.raw.txt:1") && error.contains("expected 3 numbers"),
        "{error}"
    );
    std::fs::write(&sidecar, "dims = 8 8 9\ntype = int16\n").unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(error.contains("ball.raw") && error.contains("truncated"), "{error}");
    std::fs::remove_file(&sidecar).unwrap();
    let error = load(&raw, &LoadOptions::default()).unwrap_err().to_string();
    assert!(error.contains("sidecar"), "{error}");
}

/// Random bytes and truncations of real files, under every extension: an error or a scene,
/// never a panic (the loaders' own code, and the parsers they call).
#[test]
fn garbage_and_truncations_never_panic() {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let mut inputs: Vec<Vec<u8>> = (0..40)
        .map(|i| (0..(i * 37 % 700)).map(|_| next() as u8).collect())
        .collect();
    let real = [
        std::fs::read(repo_data("molecules/1ejg_crambin.pdb")).unwrap(),
        std::fs::read(repo_data("meshes/fence/fence.obj")).unwrap(),
        std::fs::read(repo_data("molecules/3o21.cif.gz")).unwrap(),
        gunzip(&repo_data("volumes/example_nifti2.nii.gz")),
        gunzip(&repo_data("volumes/functional.nii.gz")),
        std::fs::read(repo_data("volumes/skull32.mha")).unwrap(),
        std::fs::read(repo_data("volumes/skull16_vec.nrrd")).unwrap(),
        std::fs::read(repo_data("molecules/caffeine_v3000.sdf")).unwrap(),
        std::fs::read(repo_data("molecules/caffeine.mol2")).unwrap(),
        std::fs::read(repo_data("vtk/skull16_iso.vtp")).unwrap(),
        std::fs::read(repo_data("vtk/block_hex.vtk")).unwrap(),
        std::fs::read(repo_data("vtk/ball_tets.vtu")).unwrap(),
        std::fs::read(repo_data("dicom/skull_series/IM0000")).unwrap(),
        std::fs::read(repo_data("tiff/skull.ome.tif")).unwrap(),
        b"0.0 1.5 2.0 255 0 0\n1.0 1.5 2.0 0 255 0\n2.0 1.5 2.0 0 0 255\n".to_vec(),
    ];
    for file in &real {
        for cut in [1, 7, 100, 1000, file.len() / 3, file.len() - 1] {
            inputs.push(file[..cut.min(file.len())].to_vec());
        }
        // Flip bytes in the middle too.
        let mut flipped = file.clone();
        for k in 0..20 {
            let at = (next() as usize) % flipped.len();
            flipped[at] ^= 0x5a ^ k;
        }
        inputs.push(flipped);
    }
    let dir = tempfile::tempdir().unwrap();
    let extensions = [
        "pdb",
        "cif",
        "pqr",
        "gro",
        "obj",
        "ply",
        "stl",
        "off",
        "gltf",
        "glb",
        "nii",
        "hdr",
        "inr",
        "raw",
        "nrrd",
        "nhdr",
        "mha",
        "mhd",
        "pdb.gz",
        "xyz",
        "lammpstrj",
    ];
    for (i, bytes) in inputs.iter().enumerate() {
        for ext in extensions {
            let path = dir.path().join(format!("input{i}.{ext}"));
            std::fs::write(&path, bytes).unwrap();
            let outcome =
                std::panic::catch_unwind(|| load(&path, &LoadOptions::default()).map(|s| s.primitive_count()));
            match outcome {
                Ok(Ok(_)) => {}
                Ok(Err(e)) => assert!(e.to_string().contains(&format!("input{i}.{ext}")), "{e}"),
                Err(_) => panic!("loading input {i} as .{ext} panicked"),
            }
        }
    }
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

/// NIfTI-2 (read by ssrao itself) and a NIfTI-1 time series: the first volume, scaled, with
/// the values NiBabel 5.5 reads from the same files (`get_fdata()[..., 0]`). Both files' first
/// axis runs to the patient's left (sform x -2; qform of the series), so NiBabel's voxel
/// `(i, j, k)` is at `(nx - 1 - i, j, k)` once the volume is turned onto RAS.
#[test]
fn four_dimensional_nifti_1_and_nifti_2_show_their_first_volume() {
    let scene = load_default(&repo_data("volumes/example_nifti2.nii.gz"));
    assert_eq!(scene.name, "example_nifti2.nii.gz (volume 1 of 2)");
    let v = &scene.volumes[0];
    assert_eq!(v.dims, [32, 20, 12]);
    assert!(
        (v.spacing - glam::Vec3::new(2.0, 2.0, 2.2)).length() < 1e-5,
        "{:?}",
        v.spacing
    );
    assert_eq!((v.voxel(31, 0, 0), v.voxel(31 - 5, 7, 2)), (424.0, 405.0));
    assert_eq!(v.data.iter().map(|&x| x as f64).sum::<f64>(), 3461748.0);

    let scene = load_default(&repo_data("volumes/functional.nii.gz"));
    assert_eq!(scene.name, "functional.nii.gz (volume 1 of 20)");
    let v = &scene.volumes[0];
    assert_eq!((v.dims, v.spacing), ([17, 21, 3], glam::Vec3::new(4.0, 4.0, 8.0)));
    // Slope 0.0754, intercept 3100.76 applied.
    assert!((v.voxel(16, 0, 0) - 4004.137).abs() < 1e-3, "{}", v.voxel(16, 0, 0));
    assert!(
        (v.voxel(16 - 5, 7, 2) - 3704.093).abs() < 1e-3,
        "{}",
        v.voxel(16 - 5, 7, 2)
    );
    let sum = v.data.iter().map(|&x| x as f64).sum::<f64>();
    assert!((sum - 3883746.55).abs() < 1.0, "{sum}");
}

/// A NIfTI-2 header of a 3x3x3 volume of `datatype`, `endian` byte order, `magic` (`n+2` with
/// the voxels after it, `ni2` for a detached header), slope 2 and intercept 1.
fn nifti2_header(datatype: i16, big_endian: bool, magic: &[u8; 4]) -> Vec<u8> {
    let mut header = vec![0u8; 544];
    let mut put = |offset: usize, bytes: &[u8]| {
        let mut b = bytes.to_vec();
        if big_endian {
            b.reverse();
        }
        header[offset..offset + b.len()].copy_from_slice(&b);
    };
    put(0, &540i32.to_le_bytes());
    put(12, &datatype.to_le_bytes());
    for (i, d) in [3i64, 3, 3, 3].iter().enumerate() {
        put(16 + 8 * i, &d.to_le_bytes());
    }
    for (i, s) in [1.0f64, 0.5, 0.5, 1.5].iter().enumerate() {
        put(104 + 8 * i, &s.to_le_bytes());
    }
    put(168, &544i64.to_le_bytes());
    put(176, &2.0f64.to_le_bytes());
    put(184, &1.0f64.to_le_bytes());
    header[4..8].copy_from_slice(magic);
    header[8..12].copy_from_slice(&[0x0d, 0x0a, 0x1a, 0x0a]);
    header
}

#[test]
fn nifti_2_in_both_byte_orders_attached_and_detached() {
    let dir = tempfile::tempdir().unwrap();
    // A bright centre voxel in a dark 3x3x3 block.
    let values: Vec<f32> = (0..27).map(|i| if i == 13 { 10.0 } else { i as f32 * 0.1 }).collect();
    for big_endian in [false, true] {
        let mut bytes = nifti2_header(16, big_endian, b"n+2\0");
        for v in &values {
            bytes.extend(if big_endian { v.to_be_bytes() } else { v.to_le_bytes() });
        }
        let path = dir.path().join(format!("block-{big_endian}.nii"));
        std::fs::write(&path, &bytes).unwrap();
        let scene = load_default(&path);
        let v = &scene.volumes[0];
        assert_eq!((v.dims, v.spacing), ([3, 3, 3], glam::Vec3::new(0.5, 0.5, 1.5)));
        assert_eq!((v.voxel(1, 1, 1), v.voxel(2, 0, 0)), (21.0, 1.4));
        // Cut short: an error naming the file, not a panic.
        expect_error("short.nii", &bytes[..bytes.len() - 3], "truncated");
    }
    // A detached header (`.hdr` + `.img`) of unsigned 16-bit voxels.
    let header = dir.path().join("pair.hdr");
    std::fs::write(&header, nifti2_header(512, false, b"ni2\0")).unwrap();
    let voxels: Vec<u8> = (0..27u16)
        .flat_map(|i| (if i == 13 { 500 } else { i }).to_le_bytes())
        .collect();
    std::fs::write(dir.path().join("pair.img"), voxels).unwrap();
    assert_eq!(load_default(&header).volumes[0].voxel(1, 1, 1), 1001.0);
    // An unknown datatype (complex64) names itself.
    expect_error("complex.nii", &nifti2_header(32, false, b"n+2\0"), "datatype 32");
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

/// The area-weighted normal of every triangle of a scene: equal for two meshes that cover the
/// same surface with the same winding.
fn area_vector(scene: &Scene) -> glam::Vec3 {
    scene
        .meshes
        .iter()
        .flat_map(|m| {
            m.triangles.iter().map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                (b - a).cross(c - a) * 0.5
            })
        })
        .sum()
}

/// glTF primitives drawn as triangle strips and fans (with and without indices in the
/// generator's set) cover the same square, with the same winding, as the plain triangle list.
#[test]
fn gltf_triangle_strips_and_fans_match_the_triangle_list() {
    let dir = repo_data("meshes/assimp");
    let list = load_default(&dir.join("Mesh_PrimitiveMode_06.gltf"));
    let expected = area_vector(&list);
    assert_eq!((triangles(&list), expected.length()), (2, 1.0));
    for (file, mode) in [
        ("Mesh_PrimitiveMode_04.gltf", "strip"),
        ("Mesh_PrimitiveMode_05.gltf", "fan"),
    ] {
        let scene = load_default(&dir.join(file));
        assert_eq!(triangles(&scene), 2, "{mode}");
        assert!(
            (area_vector(&scene) - expected).length() < 1e-6,
            "{mode}: {:?}",
            area_vector(&scene)
        );
    }
}

/// Files other viewers read or reject with a reason: a node hierarchy with a cycle (an error, not
/// a hang), a scene index out of range (the schema's error), accessors without the bounds the
/// schema requires (read anyway), glTF 1.0 (named), UTF-16 and broken-material OBJ files (read), a
/// polygon of 478 corners that repeat one quad (drawn once).
#[test]
fn unusual_gltf_and_obj_files_load_or_say_why_not() {
    let dir = repo_data("meshes/assimp");
    let error = |file: &str| match load(&dir.join(file), &LoadOptions::default()) {
        Ok(_) => panic!("{file} loaded"),
        Err(e) => e.to_string(),
    };
    let cycle = error("RecursiveNodes.gltf");
    assert!(
        cycle.contains("RecursiveNodes.gltf") && cycle.contains("cycle"),
        "{cycle}"
    );
    let no_scene = error("NoScene.gltf");
    assert!(no_scene.contains("scene: Index out of bounds"), "{no_scene}");
    let version_1 = error("TwoBoxes_v1.gltf");
    assert!(version_1.contains("glTF 1.0 is not supported"), "{version_1}");
    // 46 triangles in the file; without accessor bounds the strict reader rejects it.
    assert_eq!(triangles(&load_default(&dir.join("Cube.gltf"))), 46);
    let utf16 = load_default(&dir.join("box_UTF16BE.obj"));
    assert_eq!(triangles(&utf16), 12);
    assert!(area_vector(&utf16).length() < 1e-6, "a closed box");
    assert_eq!(triangles(&load_default(&dir.join("empty_mat.obj"))), 256);
    // The fan of `f 1 2 3 4 1 2 3 4 ...` covers one quad: two triangles, not 476 stacked ones.
    let long = load_default(&dir.join("box_longline.obj"));
    assert_eq!(triangles(&long), 12);
}

/// OFF as programs write it: ModelNet's counts run into the keyword, counts on the header line,
/// no edge count, comments, vertex colours (COFF) and normals (NOFF), per-face colours. Each
/// file holds the same square of two triangles.
#[test]
fn off_variants_load_the_same_square() {
    let variants: [&[u8]; 6] = [
        b"OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
        b"OFF4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
        b"OFF 4 1\n# a square\n0 0 0\n1 0 0 # corner\n1 1 0\n\n0 1 0\n4 0 1 2 3\n",
        b"COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n0 1 0 9 9 9 255\n4 0 1 2 3\n",
        b"NOFF\n4 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n1 1 0 0 0 1\n0 1 0 0 0 1\n4 0 1 2 3\n",
        b"OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2 1.0 0.0 0.0 0.75\n3 0 2 3 255 0 0\n",
    ];
    let dir = tempfile::tempdir().unwrap();
    for (i, bytes) in variants.iter().enumerate() {
        let path = dir.path().join(format!("square{i}.off"));
        std::fs::write(&path, bytes).unwrap();
        let scene = load_default(&path);
        assert_eq!(triangles(&scene), 2, "variant {i}");
        assert!(
            (area_vector(&scene) - glam::Vec3::Z).length() < 1e-6,
            "variant {i}: {:?}",
            area_vector(&scene)
        );
    }
    expect_error("binary.off", b"OFF BINARY\n", "binary");
    expect_error(
        "short-face.off",
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
        ":6: a face of 3 corners",
    );
}

/// ASCII STL with several solids (all read), `solid` then a tab, a bare `solid`; a PLY header
/// with a stray line (Blender 2.4 wrote the source file's name on one).
#[test]
fn stl_solids_and_ply_headers_as_exporters_write_them() {
    let facet = |z: f32| {
        format!("facet normal 0 0 1\nouter loop\nvertex 0 0 {z}\nvertex 1 0 {z}\nvertex 0 1 {z}\nendloop\nendfacet\n")
    };
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        (
            "two.stl",
            format!("solid a\n{}endsolid a\nsolid b\n{}endsolid b\n", facet(0.0), facet(1.0)),
        ),
        ("tab.stl", format!("solid\tname\n{}endsolid\n", facet(0.0))),
        ("bare.stl", format!("solid\n{}{}endsolid\n", facet(0.0), facet(2.0))),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, &text).unwrap();
        let expected = text.matches("facet normal").count();
        assert_eq!(triangles(&load_default(&path)), expected, "{name}");
    }
    let ply = "ply\nformat ascii 1.0\nCreated by Blender3D 247 - www.blender.org, source file: x.blend\n\
               element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
               element face 1\nproperty list uchar int vertex_indices\nend_header\n\
               0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    let path = dir.path().join("blender.ply");
    std::fs::write(&path, ply).unwrap();
    assert_eq!(triangles(&load_default(&path)), 1);
    // Triangle strips (older Stanford scans): a square as one strip, then a -1 and a strip too
    // short to make a triangle; same winding as a triangle list of the square.
    let strips = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                  property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n\
                  0 0 0\n1 0 0\n0 1 0\n1 1 0\n6 0 1 2 3 -1 2\n";
    let path = dir.path().join("strips.ply");
    std::fs::write(&path, strips).unwrap();
    let scene = load_default(&path);
    assert_eq!(triangles(&scene), 2);
    assert!(
        (area_vector(&scene) - glam::Vec3::Z).length() < 1e-6,
        "{:?}",
        area_vector(&scene)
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

/// Vertex colours: PLY 8-bit and float channels, COFF, OBJ `v x y z r g b` (sRGB, decoded to
/// linear), glTF COLOR_0 (linear, times the base colour); each kept per vertex.
#[test]
fn vertex_colours_load_as_linear_rgb() {
    let dir = tempfile::tempdir().unwrap();
    // sRGB 128/255 is linear 0.2158.
    let half = 0.215_861_6f32;
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let colours = |scene: &Scene| -> Vec<[f32; 3]> {
        let mut all: Vec<[f32; 3]> = scene.meshes.iter().flat_map(|m| m.colors.clone()).collect();
        all.sort_by(|a, b| a.partial_cmp(b).unwrap());
        all.dedup();
        all
    };
    let close = |a: &[[f32; 3]], b: &[[f32; 3]]| {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (0..3).all(|c| (x[c] - y[c]).abs() < 1e-5))
    };
    let expected = [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [half, 0.0, 0.0]];
    let ply = write(
        "rgb.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
          property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n\
          property list uchar int vertex_indices\nend_header\n\
          0 0 0 128 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n",
    );
    assert!(
        close(&colours(&load_default(&ply)), &expected),
        "{:?}",
        colours(&load_default(&ply))
    );
    let ply_float = write(
        "rgbf.ply",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
          property float red\nproperty float green\nproperty float blue\nelement face 1\n\
          property list uchar int vertex_indices\nend_header\n\
          0 0 0 0.50196 0 0\n1 0 0 0 1 0\n0 1 0 0 0 1\n3 0 1 2\n",
    );
    assert!(close(&colours(&load_default(&ply_float)), &expected));
    let off = write(
        "rgb.off",
        b"COFF\n3 1 0\n0 0 0 128 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n",
    );
    assert!(
        close(&colours(&load_default(&off)), &expected),
        "{:?}",
        colours(&load_default(&off))
    );
    let obj = write(
        "rgb.obj",
        b"v 0 0 0 0.50196 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
    );
    assert!(
        close(&colours(&load_default(&obj)), &expected),
        "{:?}",
        colours(&load_default(&obj))
    );
    // Only some vertices coloured (files joined together): the others take the mesh colour, a
    // `v x y z w` vertex its position divided by w.
    let mixed = write(
        "mixed.obj",
        b"v 0 0 0 0.50196 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\nv 0 0 1\nv 2 0 2 2\nv 0 1 1\nf 4 5 6\n",
    );
    let scene = load_default(&mixed);
    let mut mixed_colours = expected.to_vec();
    mixed_colours.push(ssrao_scene::load::MeshOptions::default().color);
    mixed_colours.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert!(close(&colours(&scene), &mixed_colours), "{:?}", colours(&scene));
    let corners: Vec<[f32; 3]> = scene
        .meshes
        .iter()
        .flat_map(|m| m.positions.iter().map(|p| p.to_array()))
        .collect();
    assert!(corners.contains(&[1.0, 0.0, 1.0]), "{corners:?}");
    // Without colours in the file, none per vertex: the mesh colour applies.
    let plain = write("plain.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(load_default(&plain).meshes[0].colors.is_empty());
    // glTF: positions then COLOR_0 as floats in one buffer; base colour (0.5, 1, 1).
    let floats: [f32; 18] = [0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 0., 0., 0., 1., 0., 0., 0., 1.];
    let bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    write("tri.bin", &bin);
    let gltf = write(
        "tri.gltf",
        br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0,"COLOR_0":1},"material":0}]}],
            "materials":[{"pbrMetallicRoughness":{"baseColorFactor":[0.5,1,1,1]}}],
            "buffers":[{"uri":"tri.bin","byteLength":72}],
            "bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":36},{"buffer":0,"byteOffset":36,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]},
                         {"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"}]}"#,
    );
    let from_gltf = colours(&load_default(&gltf));
    assert!(
        close(&from_gltf, &[[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.5, 0.0, 0.0]]),
        "{from_gltf:?}"
    );
}

/// The summed area of a scene's triangles, each counted positive, and whether every triangle
/// faces along `normal`: a triangulation covers its polygon once, with the polygon's winding.
fn unsigned_area_facing(scene: &Scene, normal: glam::Vec3) -> (f32, bool) {
    let mut total = 0.0;
    let mut facing = true;
    for m in &scene.meshes {
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let area = (b - a).cross(c - a) * 0.5;
            total += area.length();
            facing &= area.dot(normal) > 0.0;
        }
    }
    (total, facing)
}

/// Concave polygons are cut into ears, not fanned across their notches: an L of three unit
/// squares (OFF, PLY, OBJ), and assimp's ring cut open (a 66-gon from LightWave).
#[test]
fn concave_polygons_are_triangulated_inside_their_outline() {
    let dir = tempfile::tempdir().unwrap();
    // Starting at a corner from which a fan would sweep across the missing square.
    let l_shape = [[2.0, 1.0], [2.0, 0.0], [0.0, 0.0], [0.0, 2.0], [1.0, 2.0], [1.0, 1.0]];
    // The signed area says which way it winds.
    let signed: f32 = (0..6)
        .map(|k| {
            let (p, q) = (l_shape[k], l_shape[(k + 1) % 6]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f32>()
        * 0.5;
    let facing = glam::Vec3::Z * signed.signum();
    let vertices: String = l_shape.iter().map(|p| format!("{} {} 0\n", p[0], p[1])).collect();
    let files = [
        ("l.off", format!("OFF\n6 1 0\n{vertices}6 0 1 2 3 4 5\n")),
        (
            "l.ply",
            format!(
                "ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\nproperty float z\n\
                 element face 1\nproperty list uchar int vertex_indices\nend_header\n{vertices}6 0 1 2 3 4 5\n"
            ),
        ),
        (
            "l.obj",
            format!(
                "{}f 1 2 3 4 5 6\n",
                vertices.lines().map(|l| format!("v {l}\n")).collect::<String>()
            ),
        ),
    ];
    for (name, text) in files {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let scene = load_default(&path);
        assert_eq!(triangles(&scene), 4, "{name}");
        let (area, faces) = unsigned_area_facing(&scene, facing);
        assert!(
            (area - 3.0).abs() < 1e-5 && faces,
            "{name}: area {area}, facing {faces}"
        );
    }
    let ring = load_default(&repo_data("meshes/assimp/concave_polygon.obj"));
    assert_eq!(triangles(&ring), 64);
    let polygon_area = area_vector(&ring).length();
    let (area, faces) = unsigned_area_facing(&ring, area_vector(&ring));
    assert!(
        (area - polygon_area).abs() < 1e-4 * polygon_area && faces,
        "{area} vs {polygon_area}"
    );
}

/// A PLY as scanners and converters write them: big-endian doubles, 16-bit diffuse colours,
/// normals, elements the loader does not use (before and after the faces, one with a list), and
/// faces whose index list is not the first property.
#[test]
fn ply_of_every_element_kind_reads_what_it_needs_and_skips_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = b"ply\nformat binary_big_endian 1.0\nelement material 1\nproperty uchar shininess\n\
        element vertex 4\nproperty double x\nproperty double y\nproperty double z\n\
        property float nx\nproperty float ny\nproperty float nz\n\
        property ushort diffuse_red\nproperty ushort diffuse_green\nproperty ushort diffuse_blue\n\
        element face 1\nproperty uchar flags\nproperty list uchar uint vertex_indices\n\
        property list uchar float texcoord\n\
        element edge 1\nproperty list uchar int vertex_pair\nend_header\n"
        .to_vec();
    bytes.push(7);
    let corners = [[0.0f64, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0]];
    for (k, corner) in corners.iter().enumerate() {
        for c in corner {
            bytes.extend(c.to_be_bytes());
        }
        for n in [0.0f32, 0.0, 1.0] {
            bytes.extend(n.to_be_bytes());
        }
        let red: u16 = if k == 0 { 65535 } else { 0 };
        for channel in [red, 0, 65535 - red] {
            bytes.extend(channel.to_be_bytes());
        }
    }
    bytes.extend([0u8, 4]);
    for i in [0u32, 1, 2, 3] {
        bytes.extend(i.to_be_bytes());
    }
    bytes.push(2);
    for t in [0.5f32, 0.5] {
        bytes.extend(t.to_be_bytes());
    }
    bytes.push(2);
    for i in [0i32, 1] {
        bytes.extend(i.to_be_bytes());
    }
    let path = dir.path().join("scan.ply");
    std::fs::write(&path, &bytes).unwrap();
    let scene = load_default(&path);
    assert_eq!(triangles(&scene), 2, "the quad is two triangles");
    let mesh = &scene.meshes[0];
    let (lo, hi) = scene.bounds().unwrap();
    assert_eq!((lo, hi), (glam::Vec3::ZERO, glam::Vec3::new(2.0, 2.0, 0.0)));
    assert!(
        mesh.normals.iter().all(|n| (*n - glam::Vec3::Z).length() < 1e-6),
        "the file's normals"
    );
    let mut colours = mesh.colors.clone();
    colours.sort_by(|a, b| a.partial_cmp(b).unwrap());
    colours.dedup();
    assert_eq!(
        colours,
        vec![[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        "16-bit diffuse colours, linear"
    );

    // Cut inside the face list: the error names the file.
    let cut = dir.path().join("cut.ply");
    std::fs::write(&cut, &bytes[..bytes.len() - 20]).unwrap();
    let error = load(&cut, &LoadOptions::default()).unwrap_err().to_string();
    assert!(error.contains("cut.ply") && error.contains("PLY"), "{error}");
}

/// `KHR_mesh_quantization` as gltfpack writes it: normalised shorts for positions (placed by the
/// node's scale and translation) and normalised bytes for normals, padded to four-byte strides;
/// compressed geometry (Draco, meshopt) is an error that names the extension.
#[test]
fn quantized_gltf_geometry_is_decoded_and_compressed_geometry_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut bin = Vec::new();
    // Positions: three i16 each, padded to a stride of 8 bytes.
    for corner in [[0i16, 0, 0], [32767, 0, 0], [0, 32767, 0]] {
        for c in corner {
            bin.extend(c.to_le_bytes());
        }
        bin.extend([0u8, 0]);
    }
    // Normals: three i8 each, padded to 4 bytes; -127 is -1 (and -128 clamps to -1).
    for _ in 0..3 {
        bin.extend([0u8, 0, (-128i8) as u8, 0]);
    }
    for i in [0u16, 1, 2] {
        bin.extend(i.to_le_bytes());
    }
    std::fs::write(dir.path().join("q.bin"), &bin).unwrap();
    let json = |required: &str| {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["{required}"],"extensionsRequired":["{required}"],
            "buffers":[{{"uri":"q.bin","byteLength":{len}}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":24,"byteStride":8}},
                           {{"buffer":0,"byteOffset":24,"byteLength":12,"byteStride":4}},
                           {{"buffer":0,"byteOffset":36,"byteLength":6}}],
            "accessors":[{{"bufferView":0,"componentType":5122,"normalized":true,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                         {{"bufferView":1,"componentType":5120,"normalized":true,"count":3,"type":"VEC3"}},
                         {{"bufferView":2,"componentType":5123,"count":3,"type":"SCALAR"}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2}}]}}],
            "nodes":[{{"mesh":0,"scale":[4,4,4],"translation":[1,2,3]}}],"scenes":[{{"nodes":[0]}}],"scene":0}}"#,
            len = bin.len()
        )
    };
    let path = dir.path().join("quantized.gltf");
    std::fs::write(&path, json("KHR_mesh_quantization")).unwrap();
    let scene = load_default(&path);
    let (lo, hi) = scene.bounds().unwrap();
    assert!((lo - glam::Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6, "{lo}");
    assert!((hi - glam::Vec3::new(5.0, 6.0, 3.0)).length() < 1e-6, "{hi}");
    let normals = &scene.meshes[0].normals;
    assert!(
        normals.iter().all(|n| (*n + glam::Vec3::Z).length() < 1e-6),
        "{normals:?}"
    );

    for required in ["KHR_draco_mesh_compression", "EXT_meshopt_compression"] {
        let path = dir.path().join("compressed.gltf");
        std::fs::write(&path, json(required)).unwrap();
        let error = load(&path, &LoadOptions::default()).unwrap_err().to_string();
        assert!(error.contains("compressed.gltf") && error.contains(required), "{error}");
    }
}

/// The committed skull volume (INRIMAGE-4, gzipped in the repository), as the INR reader loads it.
fn committed_skull() -> ssrao_scene::Volume {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skull.inr");
    std::fs::write(&path, gunzip(&repo_data("volumes/skull_2.9.inr.gz"))).unwrap();
    load_default(&path).volumes.remove(0)
}

/// The error loading `path` gives (which must fail).
fn load_error(path: &Path) -> String {
    load(path, &LoadOptions::default()).map(|_| ()).unwrap_err().to_string()
}

/// The committed skull (INRIMAGE-4) at every `step`-th voxel along each axis, and its spacing
/// times `step`: what the NRRD and MetaImage copies of it hold (written by pynrrd 1.1 and
/// SimpleITK 2.5 from the same voxels).
fn skull_every(step: usize) -> (Vec<f32>, glam::Vec3) {
    let v = committed_skull();
    let mut voxels = Vec::new();
    for k in (0..v.dims[2]).step_by(step) {
        for j in (0..v.dims[1]).step_by(step) {
            for i in (0..v.dims[0]).step_by(step) {
                voxels.push(v.data[i + v.dims[0] * (j + v.dims[1] * k)]);
            }
        }
    }
    (voxels, v.spacing * step as f32)
}

#[test]
fn nrrd_and_metaimage_volumes_hold_the_voxels_their_writers_wrote() {
    let (skull32, spacing32) = skull_every(2);
    let (skull16, spacing16) = skull_every(4);
    let hundredths = |values: &[f32]| values.iter().map(|v| (v * 100.0).round()).collect::<Vec<f32>>();
    // Files in the patient's LPS space with identity directions (the usual axial order) are
    // turned onto RAS: x and y reversed.
    let turned = |values: &[f32], side: usize| -> Vec<f32> {
        (0..values.len())
            .map(|index| {
                let (i, j, k) = (index % side, index / side % side, index / (side * side));
                values[(side - 1 - i) + side * ((side - 1 - j) + side * k)]
            })
            .collect()
    };
    let cases: [(&str, usize, Vec<f32>, glam::Vec3); 5] = [
        // Big-endian float, gzip, spacing from `space directions` in LPS.
        ("skull32.nrrd", 32, turned(&skull32, 32), spacing32),
        // Detached header, int16 raw in `skull32_i16.raw`, spacing from `spacings`, no space.
        ("skull32_i16.nhdr", 32, hundredths(&skull32), spacing32),
        // Two components per voxel (kinds `vector domain domain domain`): the first is shown.
        // Directions without an anatomical space: no turn.
        ("skull16_vec.nrrd", 16, skull16.clone(), spacing16),
        // zlib-compressed int16 in the file; `TransformMatrix` the identity, in ITK's LPS.
        ("skull32.mha", 32, turned(&hundredths(&skull32), 32), spacing32),
        // float32 in `skull16.raw`.
        ("skull16.mhd", 16, turned(&skull16, 16), spacing16),
    ];
    for (name, side, expected, spacing) in cases {
        let v = load_default(&repo_data(&format!("volumes/{name}"))).volumes.remove(0);
        assert_eq!(v.dims, [side; 3], "{name}");
        assert!(
            (v.spacing - spacing).abs().max_element() < 1e-4,
            "{name}: {:?}",
            v.spacing
        );
        assert!(v.data == expected, "{name}: voxels differ");
        assert!(v.iso > 0.0, "{name}: iso {}", v.iso);
    }
    // The raw voxels of a MetaImage pair point to their header.
    expect_error_at(&repo_data("volumes/skull16.raw"), "open that header");
}

/// `path` fails to load with an error that names it and mentions `needle`.
fn expect_error_at(path: &Path, needle: &str) {
    let error = load_error(path);
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(error.contains(&*name) && error.contains(needle), "{error}");
}

#[test]
fn nrrd_text_encodings_skips_series_and_bad_headers() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let values: Vec<String> = (0..24).map(|i| (i % 5).to_string()).collect();
    // A 2x2x2 series of three volumes, ascii, two lines to skip: the first volume is shown, its
    // spacing from `spacings` (the time axis has none).
    let text = format!(
        "NRRD0004\n# comment\ntype: unsigned char\ndimension: 4\nsizes: 2 2 2 3\nspacings: 0.5 2 3 nan\n\
         encoding: ascii\nline skip: 2\nunit:=mm\n\nskipped line\nskipped too\n{}\n",
        values.join(" ")
    );
    let v = load_default(&write("series.nrrd", text.as_bytes())).volumes.remove(0);
    assert_eq!(v.dims, [2, 2, 2]);
    assert_eq!(v.spacing, glam::Vec3::new(0.5, 2.0, 3.0));
    assert_eq!(v.data, vec![0.0, 1.0, 2.0, 3.0, 4.0, 0.0, 1.0, 2.0]);
    // Byte skip -1: the voxels are the file's last bytes, whatever precedes them.
    let mut bytes =
        b"NRRD0004\ntype: int16\ndimension: 3\nsizes: 2 2 2\nendian: big\nencoding: raw\nbyte skip: -1\n\nJUNK"
            .to_vec();
    bytes.extend((0..8i16).flat_map(|i| (i * 100 - 300).to_be_bytes()));
    let v = load_default(&write("tail.nrrd", &bytes)).volumes.remove(0);
    assert_eq!(v.data, (0..8).map(|i| (i * 100 - 300) as f32).collect::<Vec<_>>());

    let header = "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
    expect_error(
        "nosizes.nrrd",
        b"NRRD0004\ntype: float\ndimension: 3\nencoding: raw\n\n",
        "'sizes:'",
    );
    expect_error(
        "block.nrrd",
        b"NRRD0004\ntype: block\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n",
        ":2: unsupported NRRD type",
    );
    expect_error(
        "flat.nrrd",
        b"NRRD0004\ntype: float\ndimension: 2\nsizes: 4 4\nencoding: raw\n\n",
        "three spatial axes",
    );
    expect_error(
        "bzip.nrrd",
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: bzip2\n\n",
        "encoding 'bzip2'",
    );
    expect_error("short.nrrd", format!("{header}\n0123").as_bytes(), "truncated");
    expect_error(
        "gz.nrrd",
        format!("{header}\n").replace("raw", "gzip").as_bytes(),
        "gzip",
    );
    expect_error(
        "sizes.nrrd",
        b"NRRD0004\ntype: float\ndimension: 3\nsizes: 2 0 2\nencoding: raw\n\n",
        ":4: sizes",
    );
    // A detached header whose data file is missing names that file.
    let error = load(
        &write("lost.nhdr", format!("{header}data file: lost.raw\n").as_bytes()),
        &LoadOptions::default(),
    )
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(error.contains("lost.raw") && error.contains("lost.nhdr"), "{error}");
}

#[test]
fn metaimage_series_channels_and_bad_headers() {
    let dir = tempfile::tempdir().unwrap();
    let header = |extra: &str| {
        format!("ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 1.5 2\n{extra}ElementType = MET_UCHAR\nElementDataFile = LOCAL\n")
    };
    // Two interleaved channels: the first is shown.
    let mut bytes = header("ElementNumberOfChannels = 2\n").into_bytes();
    bytes.extend((0..16u8).map(|i| if i % 2 == 0 { i / 2 } else { 200 }));
    let path = dir.path().join("channels.mha");
    std::fs::write(&path, &bytes).unwrap();
    let v = load_default(&path).volumes.remove(0);
    assert_eq!((v.dims, v.spacing), ([2, 2, 2], glam::Vec3::new(1.0, 1.5, 2.0)));
    assert_eq!(v.data, (0..8).map(|i| i as f32).collect::<Vec<_>>());
    // A series (NDims 4, big-endian uint16): the first volume.
    let mut bytes = b"NDims = 4\nDimSize = 2 2 2 2\nElementType = MET_USHORT\nBinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n".to_vec();
    bytes.extend((0..16u16).flat_map(|i| (i * 1000).to_be_bytes()));
    let path = dir.path().join("series.mha");
    std::fs::write(&path, &bytes).unwrap();
    let v = load_default(&path).volumes.remove(0);
    assert_eq!(v.data, (0..8).map(|i| (i * 1000) as f32).collect::<Vec<_>>());

    expect_error(
        "flat.mha",
        b"NDims = 2\nDimSize = 4 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n",
        ":1: NDims = 2",
    );
    expect_error(
        "type.mha",
        header("").replace("MET_UCHAR", "MET_FLOAT_MATRIX").as_bytes(),
        "ElementType MET_FLOAT_MATRIX",
    );
    expect_error("list.mhd", header("").replace("LOCAL", "LIST").as_bytes(), "not a list");
    expect_error("short.mha", format!("{}abc", header("")).as_bytes(), "truncated");
    expect_error(
        "zlib.mha",
        format!("{}abcdefgh", header("CompressedData = True\n")).as_bytes(),
        "zlib",
    );
    expect_error("endless.mha", b"ObjectType = Image\nNDims = 3\n", "ElementDataFile");
    expect_error(
        "mesh.mha",
        header("").replace("Image", "Mesh").as_bytes(),
        "only images",
    );
}

/// The atoms of `scene` as (centre, radius), for comparing loaders.
fn atoms(scene: &Scene) -> Vec<(glam::Vec3, f32)> {
    scene.spheres.iter().map(|s| (s.center, s.radius)).collect()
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
        b"x\n\n\n  0  0  0     0  0            999 V3000\nM  V30 BEGIN CTAB\nM  V30 BEGIN ATOM\nM  V30 1 C 0 zero 0 0\n",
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

/// A bumpy 40 x 40 grid, 2 units across with bumps of 0.2, moved by `shift`: vertices (in f64)
/// and quads as vertex indices.
fn terrain(shift: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[usize; 4]>) {
    let n = 40;
    let vertices = (0..n * n)
        .map(|k| {
            let (i, j) = ((k % n) as f64 / (n - 1) as f64, (k / n) as f64 / (n - 1) as f64);
            let height = 0.2 * (i * 9.0).sin() * (j * 7.0).cos();
            [shift[0] + 2.0 * i - 1.0, shift[1] + height, shift[2] + 2.0 * j - 1.0]
        })
        .collect();
    let quads = (0..(n - 1) * (n - 1))
        .map(|k| {
            let (i, j) = (k % (n - 1), k / (n - 1));
            let v = j * n + i;
            [v, v + n, v + n + 1, v + 1]
        })
        .collect();
    (vertices, quads)
}

/// The terrain in OFF, ASCII PLY (doubles) and OBJ text, coordinates with 9 decimals.
fn terrain_files(shift: [f64; 3]) -> [(&'static str, String); 3] {
    let (vertices, quads) = terrain(shift);
    let xyz: Vec<String> = vertices
        .iter()
        .map(|v| format!("{:.9} {:.9} {:.9}", v[0], v[1], v[2]))
        .collect();
    let faces = |base: usize| -> Vec<String> {
        quads
            .iter()
            .map(|q| q.map(|i| (i + base).to_string()).join(" "))
            .collect()
    };
    let off = format!(
        "OFF\n{} {} 0\n{}\n{}\n",
        vertices.len(),
        quads.len(),
        xyz.join("\n"),
        faces(0).iter().map(|f| format!("4 {f}")).collect::<Vec<_>>().join("\n")
    );
    let ply = format!(
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\nproperty double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n{}\n{}\n",
        vertices.len(),
        quads.len(),
        xyz.join("\n"),
        faces(0).iter().map(|f| format!("4 {f}")).collect::<Vec<_>>().join("\n")
    );
    let obj = format!(
        "{}\n{}\n",
        xyz.iter().map(|v| format!("v {v}")).collect::<Vec<_>>().join("\n"),
        faces(1).iter().map(|f| format!("f {f}")).collect::<Vec<_>>().join("\n")
    );
    [("off", off), ("ply", ply), ("obj", obj)]
}

/// Survey-style coordinates (UTM metres: 4.1e6 north, where f32 steps by 0.5) are recentred on
/// load in f64, so the shape keeps its detail; ordinary coordinates are left as they are.
#[test]
fn files_far_from_the_origin_are_recentred_in_double_precision() {
    let dir = tempfile::tempdir().unwrap();
    let shift = [512_000.25, 130.0, 4_100_000.5];
    let near = terrain_files([0.0; 3]);
    let far = terrain_files(shift);
    for ((extension, near_text), (_, far_text)) in near.iter().zip(&far) {
        let write = |name: &str, text: &str| {
            let path = dir.path().join(format!("{name}.{extension}"));
            std::fs::write(&path, text).unwrap();
            load_default(&path)
        };
        let (near, far) = (write("near", near_text), write("far", far_text));
        assert_eq!(near.offset, glam::DVec3::ZERO, "{extension}");
        // The grid's box is centred on the shift, up to its bumps' asymmetry.
        assert!(
            (far.offset - glam::DVec3::from_array(shift)).abs().max_element() < 0.2,
            "{extension}: {}",
            far.offset
        );
        let (a, b) = (&near.meshes[0].positions, &far.meshes[0].positions);
        assert_eq!(a.len(), b.len());
        let worst = a
            .iter()
            .zip(b)
            .map(|(p, q)| (q.as_dvec3() + far.offset - glam::DVec3::from_array(shift) - p.as_dvec3()).length())
            .fold(0.0f64, f64::max);
        assert!(worst < 1e-6, "{extension}: a vertex moved by {worst}");
    }
    // An f32 format (ASCII STL) keeps what precision its file has, but is recentred for the
    // arithmetic after it.
    let stl = "solid t\nfacet normal 0 1 0\nouter loop\nvertex 512000 0 4100000\nvertex 512001 0 4100000\nvertex 512000 0 4100001\nendloop\nendfacet\nendsolid t\n";
    let path = dir.path().join("far.stl");
    std::fs::write(&path, stl).unwrap();
    let scene = load_default(&path);
    assert!(
        (scene.offset - glam::DVec3::new(512_000.5, 0.0, 4_100_000.5)).length() < 1e-9,
        "{}",
        scene.offset
    );
    let (centre, radius) = scene.bounding_sphere().unwrap();
    assert!(
        centre.length() < 1e-6 && (radius - 0.5f32.sqrt()).abs() < 1e-6,
        "{centre} {radius}"
    );
}

/// A 20 x 16 x 12 volume whose voxel axes run posterior, inferior and to the patient's right
/// (ITK directions, spacing 1, 1.5, 2), with a block of 100s at voxels (0..3)^3: its
/// anterior-superior-left corner. Written by SimpleITK 2.5 as NIfTI (sform and qform, and a copy
/// with the sform code cleared), NRRD and MetaImage: each is turned onto the patient's RAS axes
/// alike, the block at low x (left), high y (anterior), high z (superior).
#[test]
fn oriented_volumes_are_turned_onto_the_patients_axes() {
    let names = ["marker.nii.gz", "marker_qform.nii.gz", "marker.nrrd", "marker.mha"];
    let volumes: Vec<_> = names
        .iter()
        .map(|name| load_default(&repo_data(&format!("volumes/oriented/{name}"))))
        .collect();
    for (name, scene) in names.iter().zip(&volumes) {
        let v = &scene.volumes[0];
        assert_eq!(v.dims, [12, 20, 16], "{name}");
        assert!(
            (v.spacing - glam::Vec3::new(2.0, 1.0, 1.5)).length() < 1e-6,
            "{name}: {}",
            v.spacing
        );
        assert_eq!(v.data, volumes[0].volumes[0].data, "{name}");
        // Voxel (i, j, k) of the file is at (k, 19 - i, 15 - j); values as SimpleITK reads them.
        for ((i, j, k), value) in [
            ((5, 7, 2), 3.750_910_3),
            ((19, 0, 11), 0.658_937_7),
            ((3, 15, 0), 5.694_944_4),
        ] {
            assert_eq!(v.voxel(k, 19 - i, 15 - j), value, "{name}");
        }
        let block: Vec<f32> = (0..3)
            .flat_map(|x| (17..20).flat_map(move |y| (13..16).map(move |z| (x, y, z))))
            .map(|(x, y, z)| v.voxel(x, y, z))
            .collect();
        assert!(block.iter().all(|&value| value == 100.0), "{name}");
        // Seen from the front, face (anterior, +y) toward the viewer.
        assert!(
            matches!(scene.view, ssrao_scene::ViewHint::Framing { direction, .. } if direction.y > 0.9),
            "{name}"
        );
    }
}

/// Files written by VTK 9.7 (Python): the skull at every 4th voxel as XML image data
/// (zlib, base64) and legacy binary structured points; its isosurface at 2.9 by VTK's marching
/// cubes (2,024 triangles on 1,028 points) as XML and legacy binary poly data; the tetrahedra of
/// a Delaunay ball (`.vtu`) and a 4 x 3 x 2 block of hexahedra (legacy), drawn as the boundary
/// VTK's own surface filter finds (144 triangles; 52 quads).
#[test]
fn vtk_files_load_as_volumes_and_surfaces() {
    let (skull16, spacing16) = skull_every(4);
    for name in ["skull16.vti", "skull16.vtk"] {
        let v = load_default(&repo_data(&format!("vtk/{name}"))).volumes.remove(0);
        assert_eq!(v.dims, [16; 3], "{name}");
        assert!(
            (v.spacing - spacing16).abs().max_element() < 1e-4,
            "{name}: {}",
            v.spacing
        );
        assert!(v.data == skull16, "{name}: voxels differ");
    }
    let iso: Vec<Scene> = ["skull16_iso.vtp", "skull16_iso.vtk"]
        .iter()
        .map(|name| load_default(&repo_data(&format!("vtk/{name}"))))
        .collect();
    for scene in &iso {
        assert_eq!(triangles(scene), 2024);
        let positions = &scene.meshes[0].positions;
        // VTK's first and last points (smooth normals keep every point once per crease side).
        for point in [
            glam::Vec3::new(110.4054, 47.3166, 14.28278),
            glam::Vec3::new(141.9498, 189.2664, 210.0868),
        ] {
            assert!(positions.iter().any(|p| p.distance(point) < 1e-3), "{point}");
        }
    }
    let ball = load_default(&repo_data("vtk/ball_tets.vtu"));
    assert_eq!(triangles(&ball), 144);
    let block = load_default(&repo_data("vtk/block_hex.vtk"));
    assert_eq!(triangles(&block), 104);
    // Every boundary face is wound outward: seen from outside, each normal points away from the
    // solid's centre.
    for (scene, centre) in [(&ball, glam::Vec3::ZERO), (&block, glam::Vec3::new(2.0, 1.5, 1.0))] {
        let mesh = &scene.meshes[0];
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            let normal = (b - a).cross(c - a);
            assert!(normal.dot((a + b + c) / 3.0 - centre) > 0.0, "a face winds inward");
        }
    }
    expect_error("grid.vtk", b"# vtk DataFile Version 3.0\nx\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 2 2 2\nX_COORDINATES 2 float\n0 1\nY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 float\n0 1\n", "rectilinear");
    expect_error(
        "cut.vtp",
        &std::fs::read(repo_data("vtk/skull16_iso.vtp")).unwrap()[..3000],
        "VTK",
    );
}

/// Parallel VTK files (VTK 9.7's P-writers, two pieces each, from streaming sources): every piece
/// is read, as VTK's own readers read them: a sphere's 672 triangles; the wavelet image's
/// 16 x 12 x 10 samples across its two extents; its tetrahedra's boundary per piece (1,992
/// triangles, VTK's surface filter on the appended pieces).
#[test]
fn parallel_vtk_files_load_every_piece() {
    let sphere = load_default(&repo_data("vtk/parallel/sphere.pvtp"));
    assert_eq!(triangles(&sphere), 672);
    let wavelet = load_default(&repo_data("vtk/parallel/wavelet.pvti")).volumes.remove(0);
    assert_eq!(wavelet.dims, [16, 12, 10]);
    assert_eq!(
        (wavelet.voxel(3, 4, 5), wavelet.voxel(15, 11, 9)),
        (115.898636, 18.130066)
    );
    assert!(wavelet.data.iter().all(|v| v.is_finite()), "a sample no piece covers");
    let tets = load_default(&repo_data("vtk/parallel/wavelet_tets.pvtu"));
    assert_eq!(triangles(&tets), 1992);
    // A piece that is missing is named.
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(repo_data("vtk/parallel/sphere.pvtp"), dir.path().join("sphere.pvtp")).unwrap();
    let error = load_error(&dir.path().join("sphere.pvtp"));
    assert!(error.contains("sphere_0.vtp"), "{error}");
}

/// A CT series written by pydicom 3.0 from the skull (every 2nd voxel across, every 4th slice;
/// int16 with rescale slope 0.01 and intercept -1, axial, LPS identity), its 16 files in
/// shuffled order beside a scout image of another series. Loaded from the directory or from any
/// one of its files: the slices in position order at the spacing of their positions, the
/// modality LUT applied, turned onto RAS (x and y reversed).
#[test]
fn a_dicom_series_loads_as_a_volume_in_slice_order() {
    let skull = committed_skull();
    let series = repo_data("dicom/skull_series");
    for path in [series.clone(), series.join("IM0003")] {
        let v = load_default(&path).volumes.remove(0);
        assert_eq!(v.dims, [32, 32, 16], "{path:?}");
        let expected = glam::Vec3::new(3.94305 * 2.0, 3.94305 * 2.0, 3.65079 * 4.0);
        assert!((v.spacing - expected).abs().max_element() < 1e-3, "{}", v.spacing);
        let mut worst = 0f32;
        for k in 0..16 {
            for j in 0..32 {
                for i in 0..32 {
                    let truth = skull.voxel(2 * (31 - i), 2 * (31 - j), 4 * k);
                    worst = worst.max((v.voxel(i, j, k) - truth).abs());
                }
            }
        }
        // Stored in hundredths.
        assert!(worst <= 0.0051, "{path:?}: worst {worst}");
    }
    // The same series compressed by pydicom (RLE Lossless): decoded to the same voxels.
    let plain = load_default(&series).volumes.remove(0);
    let rle = load_default(&repo_data("dicom/skull_series_rle")).volumes.remove(0);
    assert!(rle.data == plain.data && rle.dims == plain.dims);
    // One image alone is no volume; a folder without DICOM files says so.
    let lone = tempfile::tempdir().unwrap();
    std::fs::copy(series.join("SCOUT"), lone.path().join("scout.dcm")).unwrap();
    let error = load_error(&lone.path().join("scout.dcm"));
    assert!(error.contains("scout.dcm") && error.contains("one image"), "{error}");
    let empty = tempfile::tempdir().unwrap();
    std::fs::write(empty.path().join("notes.txt"), "no images").unwrap();
    let error = load_error(empty.path());
    assert!(error.contains("no DICOM files"), "{error}");
}

/// Microscopy-style TIFF stacks written by tifffile 2026.3 from the skull (every 2nd voxel
/// across, every 4th slice): an ImageJ hyperstack (uint16 x 1000, zlib; x/y spacing in the
/// resolution tags, z in `spacing=`), a two-channel ImageJ stack (the second channel inverted:
/// the first is shown) and an OME-TIFF (float32, `PhysicalSize*`).
#[test]
fn tiff_stacks_load_their_first_channel_at_their_spacing() {
    let skull = committed_skull();
    let expected_spacing = glam::Vec3::new(3.94305 * 2.0, 3.94305 * 2.0, 3.65079 * 4.0);
    for (name, scale) in [
        ("skull_imagej.tif", 1000.0),
        ("skull_2ch_imagej.tif", 1000.0),
        ("skull.ome.tif", 1.0),
    ] {
        let v = load_default(&repo_data(&format!("tiff/{name}"))).volumes.remove(0);
        assert_eq!(v.dims, [32, 32, 16], "{name}");
        assert!(
            (v.spacing - expected_spacing).abs().max_element() < 1e-3,
            "{name}: {}",
            v.spacing
        );
        let mut worst = 0f32;
        for k in 0..16 {
            for j in 0..32 {
                for i in 0..32 {
                    let truth = skull.voxel(2 * i, 2 * j, 4 * k) * scale;
                    let truth = if scale > 1.0 { truth.round().max(0.0) } else { truth };
                    worst = worst.max((v.voxel(i, j, k) - truth).abs());
                }
            }
        }
        assert_eq!(worst, 0.0, "{name}");
    }
    // One page is an image, not a volume.
    let tiff = std::fs::read(repo_data("tiff/skull_imagej.tif")).unwrap();
    expect_error("cut.tif", &tiff[..tiff.len() / 3], "TIFF");
}

/// A plain multi-page TIFF (tifffile without ImageJ or OME metadata, 300 dpi in its resolution
/// tags, as scanners and image editors write): unit spacing, not 1/300 across.
#[test]
fn a_plain_tiff_stack_keeps_unit_spacing() {
    let v = load_default(&repo_data("tiff/plain_300dpi.tif")).volumes.remove(0);
    assert_eq!((v.dims, v.spacing), ([8, 6, 4], glam::Vec3::ONE));
}

/// Point clouds: a PLY or OBJ file of vertices without faces and an `.xyz` list of bare coordinates
/// load as a sphere per point, of the file's radius, the option's, or the automatic one (half
/// the spacing of an ordered cloud); colours as the meshes' are.
#[test]
fn point_clouds_load_as_spheres() {
    let dir = tempfile::tempdir().unwrap();
    // A 10 x 10 x 3 lattice of spacing 0.2, red, in a binary-free ASCII PLY.
    let mut ply = String::from(
        "ply\nformat ascii 1.0\nelement vertex 300\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
    );
    for k in 0..3 {
        for j in 0..10 {
            for i in 0..10 {
                ply.push_str(&format!(
                    "{} {} {} 255 0 0\n",
                    i as f32 * 0.2,
                    j as f32 * 0.2,
                    k as f32 * 0.2
                ));
            }
        }
    }
    let path = dir.path().join("lattice.ply");
    std::fs::write(&path, &ply).unwrap();
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 300);
    assert!(scene.meshes.is_empty());
    for sphere in &scene.spheres {
        assert!((sphere.radius - 0.1).abs() < 1e-5, "radius {}", sphere.radius);
        assert_eq!(sphere.color, [1.0, 0.0, 0.0]);
    }
    assert!(scene.name.contains("300 points"), "{}", scene.name);
    let mut options = LoadOptions::default();
    options.mesh.point_radius = Some(0.05);
    assert!(load(&path, &options).unwrap().spheres.iter().all(|s| s.radius == 0.05));

    // The file's own radii win over the option.
    let radii = "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n\
                 property double z\nproperty float radius\nend_header\n0 0 0 0.5\n3 0 0 1.25\n";
    let path = dir.path().join("radii.ply");
    std::fs::write(&path, radii).unwrap();
    let spheres = load(&path, &options).unwrap().spheres;
    assert_eq!(spheres.iter().map(|s| s.radius).collect::<Vec<_>>(), [0.5, 1.25]);
    expect_error("bad_radius.ply", radii.replace("1.25", "-1").as_bytes(), "radius -1");

    // An .xyz list of bare coordinates, commas and a colour per point, and a comment.
    let list =
        "# x, y, z, r, g, b\n0,0,0,255,255,255\n1,0,0,0,0,0\n0,1,0,255,255,255\n1,1,0,255,255,255\n0,0,1,255,255,255\n";
    let path = dir.path().join("points.xyz");
    std::fs::write(&path, list).unwrap();
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 5);
    assert_eq!(scene.spheres[1].color, [0.0; 3]);
    assert_eq!(scene.spheres[0].color, [1.0; 3]);
    // Unit spacing, every point's two nearest neighbours 1 away: ordered, touching spheres.
    let radius = scene.spheres[0].radius;
    assert!((radius - 0.5).abs() < 1e-6, "radius {radius}");
    // An OBJ of `v` lines alone (with MeshLab's colours) is a point cloud too.
    let obj = dir.path().join("points.obj");
    std::fs::write(
        &obj,
        "# scan\nv 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nv 1 1 0 1 0 0\n",
    )
    .unwrap();
    let scene = load_default(&obj);
    assert_eq!(scene.spheres.len(), 4);
    assert!(scene
        .spheres
        .iter()
        .all(|s| s.radius == 0.5 && s.color == [1.0, 0.0, 0.0]));
    expect_error("vertex.obj", b"v 0 0 0\nv 1 x 0\n", "OBJ: position parse error");
    // Leica's .pts: a count line, then x y z intensity r g b.
    let pts = dir.path().join("scan.pts");
    std::fs::write(&pts, "3\n0 0 0 -120 255 0 0\n1 0 0 -80 255 0 0\n0 1 0 -100 255 0 0\n").unwrap();
    let scene = load_default(&pts);
    assert_eq!(scene.spheres.len(), 3);
    assert!(
        scene.spheres.iter().all(|s| s.color == [1.0, 0.0, 0.0]),
        "{:?}",
        scene.spheres[0]
    );
    // A CSV with a header names its columns, in any order.
    let csv = dir.path().join("points.csv");
    std::fs::write(
        &csv,
        "id,Z,X,Y,red,green,blue\n1,5,0,0,0,0,255\n2,5,1,0,0,0,255\n3,5,0,1,0,0,255\n",
    )
    .unwrap();
    let scene = load_default(&csv);
    assert_eq!(scene.spheres[1].center.to_array(), [1.0, 0.0, 5.0]);
    assert_eq!(scene.spheres[1].color, [0.0, 0.0, 1.0]);
    expect_error("noz.csv", b"x,y,w\n0,0,0\n", "names no x, y and z columns");
    // An XYZ molecule is still a molecule.
    let water = dir.path().join("water.xyz");
    std::fs::write(&water, "3\nwater\nO 0 0 0\nH 0.96 0 0\nH -0.24 0.93 0\n").unwrap();
    assert_eq!(load_default(&water).spheres.len(), 3);
    assert!(load_default(&water).molecule.is_some());

    expect_error("columns.xyz", b"0 0 0\n1 0 0 7\n", "columns.xyz:2: 4 columns");
    expect_error("word.xyz", b"0 0 0\n1 zero 0\n", "'zero' is not a number");
    expect_error("same.xyz", b"1 2 3\n1 2 3\n", "--point-radius");
}

/// LAMMPS dumps: the first frame's atoms as spheres, scaled coordinates placed in the box, the
/// diameter or radius column as the size, a colour per type; broken dumps name the line.
#[test]
fn lammps_dumps_load_their_first_frame_as_spheres() {
    let dir = tempfile::tempdir().unwrap();
    let dump = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp pp\n\
                0 10\n-5 5\n0 2\nITEM: ATOMS id type xs ys zs diameter\n\
                1 1 0.5 0.5 0.5 1.0\n2 2 0.1 0.0 1.0 0.5\n3 1 0.0 1.0 0.0 2.0\n\
                ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n1\n";
    let path = dir.path().join("grains.lammpstrj");
    std::fs::write(&path, dump).unwrap();
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 3);
    let centres: Vec<[f32; 3]> = scene.spheres.iter().map(|s| s.center.to_array()).collect();
    assert_eq!(centres, [[5.0, 0.0, 1.0], [1.0, -5.0, 2.0], [0.0, 5.0, 0.0]]);
    assert_eq!(
        scene.spheres.iter().map(|s| s.radius).collect::<Vec<_>>(),
        [0.5, 0.25, 1.0]
    );
    assert_eq!(scene.spheres[0].color, scene.spheres[2].color);
    assert_ne!(scene.spheres[0].color, scene.spheres[1].color);

    // `dump atom` style with x y z and no size: the spacing gives one (a line of beads 1 apart).
    let mut atoms = String::from("ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n20\nITEM: BOX BOUNDS ff ff ff\n0 20\n0 1\n0 1\nITEM: ATOMS id type x y z\n");
    for i in 0..20 {
        atoms.push_str(&format!("{} 1 {i}.0 0.5 0.5\n", i + 1));
    }
    let path = dir.path().join("chain.dump");
    std::fs::write(&path, &atoms).unwrap();
    let scene = load_default(&path);
    assert_eq!(scene.spheres.len(), 20);
    assert!(scene.spheres.iter().all(|s| s.radius == 0.5), "{:?}", scene.spheres[0]);

    let header = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n";
    expect_error(
        "short.lammpstrj",
        format!("{header}ITEM: ATOMS id type x y z\n1 1 0 0 0\n").as_bytes(),
        "ends after 1 of its 2 atoms",
    );
    expect_error(
        "columns.lammpstrj",
        format!("{header}ITEM: ATOMS id type x y z\n1 1 0 0 0\n2 1 0 0\n").as_bytes(),
        "columns.lammpstrj:11: LAMMPS dump: 4 columns where the header names 5",
    );
    expect_error(
        "nox.lammpstrj",
        format!("{header}ITEM: ATOMS id type q\n1 1 0\n2 1 0\n").as_bytes(),
        "no x, xu or xs column",
    );
    expect_error(
        "tilted.lammpstrj",
        b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n0 1 0\n0 1 0\n0 1 0\nITEM: ATOMS id xs ys zs\n1 0 0 0\n",
        "scaled coordinates need an orthogonal box",
    );
}

/// Cut-out masks from the textures materials name: an OBJ `map_Kd` with alpha, an OBJ `map_d`
/// (a grey map) with v running up the image, a glTF `MASK` material at its `alphaCutoff` times
/// its base colour alpha; an opaque texture, a missing one and an `OPAQUE` material give none.
#[test]
fn cut_out_masks_come_from_the_materials_textures() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    // 64 x 64: the top half (image rows 0-31) cut away, the bottom half kept.
    let alpha = |_x: u32, y: u32| if y < 32 { 40u8 } else { 230u8 };
    image::RgbaImage::from_fn(64, 64, |x, y| image::Rgba([200, 180, 150, alpha(x, y)]))
        .save(dir.path().join("top-cut.png"))
        .unwrap();
    image::GrayImage::from_fn(64, 64, |x, y| image::Luma([alpha(x, y)]))
        .save(dir.path().join("top-cut-grey.png"))
        .unwrap();
    image::RgbImage::from_pixel(8, 8, image::Rgb([9, 9, 9]))
        .save(dir.path().join("opaque.png"))
        .unwrap();
    write(
        "cards.mtl",
        b"newmtl kd\nmap_Kd top-cut.png\nnewmtl d\nmap_d top-cut-grey.png\n\
          newmtl plain\nmap_Kd opaque.png\nnewmtl gone\nmap_d missing.png\n",
    );
    let quad = |material: &str, first: usize| {
        format!(
            "usemtl {material}\nv {x} 0 0\nv {x1} 0 0\nv {x1} 1 0\nv {x} 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
             f {a}/{a} {b}/{b} {c}/{c} {d}/{d}\n",
            x = first,
            x1 = first + 1,
            a = first * 4 + 1,
            b = first * 4 + 2,
            c = first * 4 + 3,
            d = first * 4 + 4
        )
    };
    let obj: String = ["kd", "d", "plain", "gone"]
        .iter()
        .enumerate()
        .map(|(i, m)| quad(m, i))
        .collect();
    let scene = load_default(&write("cards.obj", format!("mtllib cards.mtl\n{obj}").as_bytes()));
    let mesh_at = |x: f32| {
        scene
            .meshes
            .iter()
            .find(|m| m.positions.iter().all(|p| p.x >= x && p.x <= x + 1.0))
            .unwrap()
    };
    for x in [0.0, 1.0] {
        let mesh = mesh_at(x);
        let mask = mesh.mask.as_ref().expect("a mask");
        // OBJ's v = 0.75 is the image's top quarter: cut; v = 0.25 kept.
        assert!(!mask.covers(glam::Vec2::new(0.5, 1.0 - 0.75)) && mask.covers(glam::Vec2::new(0.5, 1.0 - 0.25)));
        let top = mesh.positions.iter().position(|p| p.y == 1.0).unwrap();
        let bottom = mesh.positions.iter().position(|p| p.y == 0.0).unwrap();
        assert!(mesh.uvs[top].y < 0.01 && mesh.uvs[bottom].y > 0.99, "{:?}", mesh.uvs);
    }
    assert!(mesh_at(2.0).mask.is_none() && mesh_at(3.0).mask.is_none());
    // The map_Kd is also the colour (Kd aside): sRGB (200, 180, 150) in linear RGB. A map_d
    // alone, an opaque map_Kd, a missing file: no colour texture but the opaque one's.
    let srgb = |c: f32| ssrao_core::shading::srgb_to_linear(c / 255.0);
    let textured = mesh_at(0.0);
    assert_eq!(textured.color, [1.0; 3]);
    let sampled = textured
        .texture
        .as_ref()
        .expect("a colour texture")
        .sample(glam::Vec2::new(0.5, 0.6));
    assert!(
        (0..3).all(|c| (sampled[c] - srgb([200.0, 180.0, 150.0][c])).abs() < 1e-3),
        "{sampled:?}"
    );
    assert!(mesh_at(1.0).texture.is_none() && mesh_at(3.0).texture.is_none());
    let opaque = mesh_at(2.0)
        .texture
        .as_ref()
        .expect("the opaque map_Kd colours")
        .sample(glam::Vec2::new(0.3, 0.3));
    assert!((opaque[0] - srgb(9.0)).abs() < 1e-4, "{opaque:?}");

    // glTF: one quad, TEXCOORD_0 (0,0) at the top left, the PNG as a separate file.
    let floats: [f32; 20] = [
        0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0., // positions
        0., 1., 1., 1., 1., 0., 0., 0., // uvs: y = 1 at the bottom
    ];
    let mut bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend([0u16, 1, 2, 0, 2, 3].iter().flat_map(|i| i.to_le_bytes()));
    write("quad.bin", &bin);
    let gltf = |mode: &str, cutoff: f32, factor: f32| {
        let text = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2,"material":0}}]}}],
            "materials":[{{"alphaMode":"{mode}","alphaCutoff":{cutoff},
                "pbrMetallicRoughness":{{"baseColorFactor":[1,1,1,{factor}],"baseColorTexture":{{"index":0}}}}}}],
            "textures":[{{"source":0}}],"images":[{{"uri":"top-cut.png"}}],
            "buffers":[{{"uri":"quad.bin","byteLength":92}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":32}},
                           {{"buffer":0,"byteOffset":80,"byteLength":12}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                         {{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"}},
                         {{"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}}]}}"#
        );
        load_default(&write(&format!("quad-{mode}-{cutoff}-{factor}.gltf"), text.as_bytes()))
    };
    let mask = |scene: &Scene| scene.meshes[0].mask.clone();
    let cut = mask(&gltf("MASK", 0.5, 1.0)).expect("a mask");
    assert!(!cut.covers(glam::Vec2::new(0.5, 0.25)) && cut.covers(glam::Vec2::new(0.5, 0.75)));
    // The cutoff below both alphas: nothing cut, no mask; the factor halves alpha: all cut.
    assert!(mask(&gltf("MASK", 0.1, 1.0)).is_none());
    let halved = mask(&gltf("MASK", 0.5, 0.5)).expect("a mask");
    assert!(!halved.covers(glam::Vec2::new(0.5, 0.75)));
    assert!(mask(&gltf("OPAQUE", 0.5, 1.0)).is_none() && mask(&gltf("BLEND", 0.5, 1.0)).is_none());
    // Every mode takes the base colour texture as the colour, times the factor (here 1).
    let opaque = gltf("OPAQUE", 0.5, 1.0);
    let texture = opaque.meshes[0].texture.as_ref().expect("a colour texture");
    let sampled = texture.sample(glam::Vec2::new(0.5, 0.6));
    assert!((sampled[1] - srgb(180.0)).abs() < 1e-3, "{sampled:?}");
    assert_eq!(opaque.meshes[0].color, [1.0; 3]);
}

/// `KHR_texture_transform` moves a glTF texture's coordinates: scale, rotation (counter-clockwise
/// in v-down UV space, as implementations have it), offset, and its own coordinate set.
#[test]
fn gltf_texture_transforms_move_the_texture_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    image::RgbImage::from_pixel(4, 4, image::Rgb([200, 100, 50]))
        .save(dir.path().join("c.png"))
        .unwrap();
    // A triangle whose TEXCOORD_0 is (1, 0) at every corner, TEXCOORD_1 (0, 1).
    let floats: [f32; 21] = [
        0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 0., 1., 0., 1., 0., 0., 1., 0., 1., 0., 1.,
    ];
    let bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::write(dir.path().join("t.bin"), &bin).unwrap();
    let load_with = |transform: &str| {
        let text = format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_texture_transform"],"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"mesh":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1,"TEXCOORD_1":2}},"material":0}}]}}],
            "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0{transform}}}}}}}],
            "textures":[{{"source":0}}],"images":[{{"uri":"c.png"}}],
            "buffers":[{{"uri":"t.bin","byteLength":84}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}},
                           {{"buffer":0,"byteOffset":60,"byteLength":24}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                         {{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}},
                         {{"bufferView":2,"componentType":5126,"count":3,"type":"VEC2"}}]}}"#
        );
        let path = dir.path().join("t.gltf");
        std::fs::write(&path, text).unwrap();
        let scene = load_default(&path);
        assert!(scene.meshes[0].texture.is_some());
        scene.meshes[0].uvs[0]
    };
    let close = |a: glam::Vec2, b: [f32; 2]| (a - glam::Vec2::from(b)).length() < 1e-5;
    let plain = load_with("");
    assert!(close(plain, [1.0, 0.0]), "{plain}");
    let moved = load_with(r#","extensions":{"KHR_texture_transform":{"offset":[0.25,0.5],"scale":[2,3]}}"#);
    assert!(close(moved, [2.25, 0.5]), "{moved}");
    // A quarter turn takes u = (1, 0) to (0, -1): counter-clockwise with v pointing down.
    let turned = load_with(r#","extensions":{"KHR_texture_transform":{"rotation":1.5707963}}"#);
    assert!(close(turned, [0.0, -1.0]), "{turned}");
    let other_set = load_with(r#","extensions":{"KHR_texture_transform":{"texCoord":1}}"#);
    assert!(close(other_set, [0.0, 1.0]), "{other_set}");
}

/// A PLY file's texture: `comment TextureFile` and per-vertex texture coordinates (`s t`, as
/// MeshLab writes them, v running up): the colour, and a mask where the image has alpha.
#[test]
fn ply_texture_files_colour_and_cut_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    // The image's top half transparent, its colour (200, 100, 50).
    image::RgbaImage::from_fn(8, 8, |_, y| image::Rgba([200, 100, 50, if y < 4 { 0 } else { 255 }]))
        .save(dir.path().join("skin.png"))
        .unwrap();
    let ply = |texture: &str, names: (&str, &str)| {
        let text = format!(
            "ply\nformat ascii 1.0\n{texture}element vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
             property float {}\nproperty float {}\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n4 0 1 2 3\n",
            names.0, names.1
        );
        let path = dir.path().join("quad.ply");
        std::fs::write(&path, text).unwrap();
        load_default(&path)
    };
    for names in [("s", "t"), ("texture_u", "texture_v")] {
        let scene = ply("comment TextureFile skin.png\n", names);
        let mesh = &scene.meshes[0];
        let texture = mesh.texture.as_ref().expect("a colour texture");
        let red = texture.sample(glam::Vec2::new(0.5, 0.75))[0];
        assert!(
            (red - ssrao_core::shading::srgb_to_linear(200.0 / 255.0)).abs() < 1e-3,
            "{red}"
        );
        // The corner at y = 1 has t = 1: the image's top row, cut away.
        let top = mesh.positions.iter().position(|p| p.y == 1.0).unwrap();
        assert!(mesh.uvs[top].y.abs() < 1e-6, "{:?}", mesh.uvs[top]);
        let mask = mesh.mask.as_ref().expect("a mask");
        assert!(!mask.covers(glam::Vec2::new(0.5, 0.25)) && mask.covers(glam::Vec2::new(0.5, 0.75)));
    }
    // No TextureFile, or one that is missing: untextured.
    assert!(ply("", ("s", "t")).meshes[0].texture.is_none());
    assert!(ply("comment TextureFile gone.png\n", ("s", "t")).meshes[0]
        .texture
        .is_none());
}
