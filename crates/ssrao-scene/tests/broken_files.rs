//! Broken and hostile input: every loader gives an error naming the file, never a panic.

mod common;

use common::*;
use ssrao_scene::{load, LoadOptions};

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
    // The refusal lists what is read, the point and particle formats included.
    for extension in [".pts .csv", ".lammpstrj .dump", ".mol2", ".pvtu", ".dcm"] {
        expect_error("nothing.abc", b"hello", extension);
    }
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
