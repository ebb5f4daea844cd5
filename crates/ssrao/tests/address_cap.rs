//! `ssrao render` and `ssrao ao` under an 8 GB address-space cap (`ulimit -v`, as hostile-input
//! runs set it) refuse a file that claims more than the process may map with the size it needs:
//! exit status 1 and one error line, never an abort. The memory budget follows the cap (half of
//! it), so each file is refused for the size it claims before any of it is read, and a frame
//! too large for the cap before it is allocated.
#![cfg(target_os = "linux")]

mod common;

use std::path::Path;
use std::process::{Command, Output};

/// `ssrao args` in `dir` under an address-space cap of 8 GB.
fn capped(dir: &Path, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 8000000 && exec \"$@\"")
        .arg("sh")
        .arg(env!("CARGO_BIN_EXE_ssrao"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run ssrao under sh")
}

/// Runs `args` capped, expecting a clean refusal that mentions `needle`.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let out = capped(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {:?}\n{stderr}", out.status);
    assert!(
        stderr.contains(needle),
        "{args:?}: stderr '{stderr}' should mention '{needle}'"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("memory allocation"),
        "{stderr}"
    );
}

#[test]
fn files_that_claim_more_than_the_cap_are_refused_with_the_size_they_need() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        std::fs::write(dir.path().join(name), bytes).unwrap();
        name.to_string()
    };
    // 6 GB of voxels: within half of a 24 GB machine's memory, past half the cap.
    let nrrd = write(
        "big.nrrd",
        b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 800 800 800\nencoding: raw\n\n\0\0\0\0",
    );
    let vtk = write(
        "big.vtk",
        b"# vtk DataFile Version 3.0\nbig\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 900 900 900\n\
          SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 2\nSCALARS v float 1\nLOOKUP_TABLE default\n0 1\n",
    );
    for file in [&nrrd, &vtk] {
        refused(
            dir.path(),
            &["render", file, "--backend", "cpu", "-o", "out.png"],
            "would need",
        );
    }
    // A frame of 16384 x 16384 pixels (32 GB by the frame estimate).
    refused(
        dir.path(),
        &[
            "render",
            "--backend",
            "cpu",
            "--width",
            "16384",
            "--height",
            "16384",
            "-o",
            "out.png",
        ],
        "ulimit -v",
    );
    // A depth image of 8192 x 8192 (256 MB): refused for the frame it would make (8 GB).
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let mut header = "{'descr': '<f4', 'fortran_order': False, 'shape': (8192, 8192), }".to_string();
    while !(10 + header.len() + 1).is_multiple_of(64) {
        header.push(' ');
    }
    header.push('\n');
    npy.extend((header.len() as u16).to_le_bytes());
    npy.extend(header.as_bytes());
    npy.resize(npy.len() + 8192 * 8192 * 4, 0);
    let depth = write("depth.npy", &npy);
    drop(npy);
    refused(dir.path(), &["ao", "--depth", &depth, "-o", "ao.png"], "ulimit -v");
    assert!(!dir.path().join("out.png").exists() && !dir.path().join("ao.png").exists());
}
