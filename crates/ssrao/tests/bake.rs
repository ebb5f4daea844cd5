//! End-to-end tests of `ssrao bake` and the per-vertex truth (`ssrao reference --per-vertex`,
//! `ssrao eval --per-vertex`): the files written load back with their values, a baked PDB keeps
//! every byte but the B-factors, bad requests fail cleanly.

mod common;

use common::*;
use std::path::Path;

const TEDDY: &str = "meshes/teddyBear/teddyBear.obj";
/// Few, small views: the tests check the files and the plumbing; the quality is measured in
/// BENCHMARKS.md and by `ssrao-trace`'s tests.
const QUICK: [&str; 4] = ["--views", "24", "--view-size", "96"];

/// The vertices of a PLY that `ssrao bake` wrote: position and `ao`, read from its header's
/// layout.
fn read_baked_ply(path: &Path) -> Vec<([f32; 3], [u8; 3], f32)> {
    let bytes = std::fs::read(path).unwrap();
    let end = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    assert!(header.contains("format binary_little_endian 1.0"));
    assert!(header.contains("property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float ao\n"));
    let count: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    let f = |at: usize| f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    (0..count)
        .map(|i| {
            let at = end + i * 31;
            (
                [f(at), f(at + 4), f(at + 8)],
                [bytes[at + 24], bytes[at + 25], bytes[at + 26]],
                f(at + 27),
            )
        })
        .collect()
}

#[test]
fn a_baked_mesh_loads_back_in_every_format_with_the_same_values() {
    let dir = tempfile::tempdir().unwrap();
    let teddy = data(TEDDY);
    for name in ["teddy.ply", "teddy.obj", "teddy.glb"] {
        let args: Vec<&str> = ["bake", teddy.as_str(), "-o", name].into_iter().chain(QUICK).collect();
        let out = ssrao_ok(dir.path(), &args);
        let report = String::from_utf8_lossy(&out.stdout);
        assert!(report.contains("17693 vertices, 27552 triangles ("), "{report}");
    }
    let vertices = read_baked_ply(&dir.path().join("teddy.ply"));
    let ao: Vec<f32> = vertices.iter().map(|v| v.2).collect();
    assert!(ao.iter().all(|a| (0.0..=1.0).contains(a)));
    // The bear's open back and its creases (under the arms, between the legs) both show.
    let mean = ao.iter().sum::<f32>() / ao.len() as f32;
    assert!(ao.iter().filter(|&&a| a > 0.9).count() > ao.len() / 4, "mean {mean}");
    assert!(
        ao.iter().filter(|&&a| a > 0.0 && a < 0.6).count() > ao.len() / 50,
        "mean {mean}"
    );
    for (_, rgb, a) in &vertices {
        assert_eq!(*rgb, [(a * 255.0).round() as u8; 3]);
    }
    // The OBJ holds the same vertices with the same values as colours.
    let obj = std::fs::read_to_string(dir.path().join("teddy.obj")).unwrap();
    let obj_vertices: Vec<Vec<f32>> = obj
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(obj_vertices.len(), vertices.len());
    for (v, (p, _, a)) in obj_vertices.iter().zip(&vertices) {
        assert_eq!(&v[..3], p);
        assert!((v[3] - a).abs() < 1e-4 && v[3] == v[4] && v[4] == v[5]);
    }
    // Each loads in ssrao as the same mesh, the values as its vertex colours.
    for name in ["teddy.ply", "teddy.obj", "teddy.glb"] {
        let scene = ssrao_scene::load::load(&dir.path().join(name), &Default::default()).unwrap();
        let colors: Vec<[f32; 3]> = scene.meshes.iter().flat_map(|m| m.colors.iter().copied()).collect();
        let positions: usize = scene.meshes.iter().map(|m| m.positions.len()).sum();
        let triangles: usize = scene.meshes.iter().map(|m| m.triangles.len()).sum();
        assert!(positions >= vertices.len(), "{name}: {positions} vertices");
        assert!(triangles > 20_000, "{name}: {triangles} triangles");
        assert_eq!(colors.len(), positions, "{name}: a colour per vertex");
        assert!(colors.iter().all(|c| c[0] == c[1] && c[1] == c[2]), "{name}: grey");
        let spread =
            colors.iter().map(|c| c[0]).fold(0.0f32, f32::max) - colors.iter().map(|c| c[0]).fold(1.0f32, f32::min);
        assert!(spread > 0.5, "{name}: colours spread {spread}");
    }
}

#[test]
fn a_baked_pdb_changes_the_b_factors_alone() {
    let dir = tempfile::tempdir().unwrap();
    let input = data("molecules/1ejg_crambin.pdb");
    let quick = ["--views", "16", "--view-size", "96", "--atom-samples", "8"];
    for name in ["crambin.pdb", "crambin.csv"] {
        let args: Vec<&str> = ["bake", input.as_str(), "-o", name].into_iter().chain(quick).collect();
        ssrao_ok(dir.path(), &args);
    }
    let before = std::fs::read_to_string(&input).unwrap();
    let after = std::fs::read_to_string(dir.path().join("crambin.pdb")).unwrap();
    assert_eq!(before.lines().count(), after.lines().count());
    let mut b_factors = Vec::new();
    for (a, b) in before.lines().zip(after.lines()) {
        if a.starts_with("ATOM  ") || a.starts_with("HETATM") {
            assert_eq!(a.len(), b.len());
            assert_eq!(a[..60], b[..60]);
            assert_eq!(a[66..], b[66..]);
            b_factors.push(b[60..66].trim().parse::<f32>().unwrap());
        } else {
            assert_eq!(a, b);
        }
    }
    assert!(b_factors.iter().all(|b| (0.0..=100.0).contains(b)));
    // Buried atoms are dark, exposed ones light.
    assert!(b_factors.iter().filter(|&&b| b < 5.0).count() > b_factors.len() / 10);
    assert!(b_factors.iter().filter(|&&b| b > 30.0).count() > b_factors.len() / 10);
    let csv = std::fs::read_to_string(dir.path().join("crambin.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("record,serial,atom,residue,chain,resseq,icode,x,y,z,ao")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), b_factors.len());
    for (row, b) in rows.iter().zip(&b_factors) {
        let ao = row.rsplit(',').next().unwrap();
        if *b > 0.0 {
            assert!(
                (ao.parse::<f32>().unwrap() * 100.0 - b).abs() < 0.01,
                "{row} against {b}"
            );
        }
    }
}

#[test]
fn a_baked_mmcif_changes_the_b_iso_values_alone() {
    let dir = tempfile::tempdir().unwrap();
    let input = data("molecules/3o21.cif.gz");
    let quick = ["--views", "8", "--view-size", "64", "--atom-samples", "4"];
    let args: Vec<&str> = ["bake", input.as_str(), "-o", "3o21.cif"]
        .into_iter()
        .chain(quick)
        .collect();
    ssrao_ok(dir.path(), &args);
    let before = String::from_utf8(ssrao_scene::load::read_bytes(Path::new(&input)).unwrap()).unwrap();
    let after = std::fs::read_to_string(dir.path().join("3o21.cif")).unwrap();
    assert_eq!(before.lines().count(), after.lines().count());
    let columns: Vec<&str> = before.lines().filter(|l| l.starts_with("_atom_site.")).collect();
    let b = columns
        .iter()
        .position(|c| c.trim() == "_atom_site.B_iso_or_equiv")
        .unwrap();
    let (mut atoms, mut lit) = (0, 0);
    for (x, y) in before.lines().zip(after.lines()) {
        if !(x.starts_with("ATOM") || x.starts_with("HETATM")) {
            assert_eq!(x, y);
            continue;
        }
        let (xs, ys): (Vec<&str>, Vec<&str>) = (x.split_whitespace().collect(), y.split_whitespace().collect());
        assert_eq!(xs.len(), columns.len());
        assert_eq!(ys.len(), columns.len());
        for (i, (u, v)) in xs.iter().zip(&ys).enumerate() {
            if i != b {
                assert_eq!(u, v, "column {} of {x}", columns[i]);
            }
        }
        let value: f32 = ys[b].parse().unwrap();
        assert!((0.0..=100.0).contains(&value));
        atoms += 1;
        lit += usize::from(value > 30.0);
    }
    assert!(atoms > 5000 && lit > atoms / 10, "{lit} of {atoms} atoms light");
}

#[test]
fn reference_and_eval_per_vertex_measure_a_bake() {
    let dir = tempfile::tempdir().unwrap();
    let teddy = data(TEDDY);
    ssrao_ok(
        dir.path(),
        &[
            "reference",
            "--per-vertex",
            teddy.as_str(),
            "--samples",
            "16",
            "-o",
            "truth.ply",
        ],
    );
    let truth = read_baked_ply(&dir.path().join("truth.ply"));
    assert!(truth.len() > 10_000);
    assert!(truth.iter().any(|v| v.2 < 0.5) && truth.iter().any(|v| v.2 == 1.0));
    let args = [
        "eval",
        "--per-vertex",
        teddy.as_str(),
        "--samples",
        "64",
        "--views",
        "64",
        "--view-size",
        "256",
        "--json",
        "-",
    ];
    let out = ssrao_ok(dir.path(), &args);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // Measured 0.029 and +0.015 with these few small views and rays (the default bake's figures
    // are in BENCHMARKS.md).
    let mae = json["mae"].as_f64().unwrap();
    assert!(mae > 0.01 && mae < 0.045, "MAE {mae}");
    assert!(json["bias"].as_f64().unwrap().abs() < 0.03, "{json}");
    // The local mode answers every vertex: none is left out.
    assert_eq!(json["unseen"].as_u64(), Some(0));
    assert_eq!(json["points"].as_u64().unwrap(), truth.len() as u64);
    // The screen-space mode has no value for the vertices no view sees (inside the bear).
    let screen = ssrao_ok(dir.path(), &[&args[..], &["--mode", "screen"]].concat());
    let screen: serde_json::Value = serde_json::from_slice(&screen.stdout).unwrap();
    assert!(screen["unseen"].as_u64().unwrap() > 1000, "{screen}");
    assert!(screen["mae"].as_f64().unwrap() > mae, "{screen}");
    assert!(
        files_in(dir.path()).len() == 1,
        "eval --per-vertex writes nothing but --json"
    );
}

#[test]
fn bad_bakes_fail_cleanly() {
    let teddy = data(TEDDY);
    let crambin = data("molecules/1ejg_crambin.pdb");
    let caffeine = data("molecules/caffeine.sdf");
    let volume = data("volumes/skull32.mha");
    assert_clean_failure(
        &["bake", &teddy, "-o", "teddy.png"],
        "a baked file is .ply, .obj or .glb",
    );
    assert_clean_failure(&["bake", &teddy, "-o", "teddy.pdb"], "the input is a mesh");
    assert_clean_failure(&["bake", &crambin, "-o", "crambin.ply"], "the input is spheres");
    assert_clean_failure(&["bake", &caffeine, "-o", "caffeine.pdb"], "not a PDB file");
    assert_clean_failure(&["bake", &crambin, "-o", "crambin.cif"], "not an mmCIF file");
    assert_clean_failure(&["bake", &volume, "-o", "skull.ply"], "nothing to bake");
    assert_clean_failure(&["bake", &teddy, "-o", "t.ply", "--views", "0"], "--views must be");
    assert_clean_failure(
        &["bake", &teddy, "-o", "t.ply", "--view-size", "8"],
        "--view-size must be",
    );
    assert_clean_failure(
        &["bake", &crambin, "-o", "c.csv", "--atom-samples", "0"],
        "--atom-samples must be",
    );
    assert_clean_failure(
        &["reference", "--per-vertex", &teddy, "-o", "t.png"],
        "--per-vertex writes a mesh",
    );
    // The input is never the output.
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("copy.pdb");
    std::fs::copy(&crambin, &copy).unwrap();
    let out = ssrao(
        dir.path(),
        &["bake", copy.to_str().unwrap(), "-o", copy.to_str().unwrap()],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("it is the input"));
    assert_eq!(std::fs::read(&copy).unwrap(), std::fs::read(&crambin).unwrap());
}
