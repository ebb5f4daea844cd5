//! What the fuzz targets share. An input is a file name's extension, a NUL byte, then the file's
//! contents (`pdb\0ATOM ...`), so that one corpus serves every target, the fuzzer can mutate the
//! format as well as the bytes, and a finding reproduces as `ssrao render crash.<extension>`.
//! Each target reads only its own extensions and returns at once on any other.

use ssrao_scene::load::VolumeOptions;
use ssrao_scene::LoadOptions;
use std::path::{Path, PathBuf};

/// Molecule and point formats (`molecules`).
pub const MOLECULES: &[&str] = &["pdb", "ent", "cif", "pqr", "xyz", "gro", "sdf", "mol", "mol2", "lammpstrj", "pts", "csv"];
/// Mesh formats (`meshes`), VTK's mesh kinds with them.
pub const MESHES: &[&str] = &["obj", "ply", "stl", "off", "gltf", "glb", "vtk", "vtp", "vtu"];
/// Volume formats read from one file (`volumes`); DICOM has its own target.
pub const VOLUMES: &[&str] = &["nii", "hdr", "inr", "nrrd", "nhdr", "mha", "mhd", "vti", "vtk", "tif", "tiff"];
/// Formats of `ssrao ao`'s depth and normal buffers (`buffers`).
pub const BUFFERS: &[&str] = &["exr", "npy", "pfm", "png"];

/// The most memory a fuzzed volume may claim: well inside libFuzzer's 2 GB RSS limit, so that a
/// file claiming more is refused by ssrao's budget (the behaviour under test) rather than
/// stopping the fuzzer.
pub const FUZZ_MEMORY_BUDGET: u64 = 256 << 20;

/// Run once before fuzzing (`fuzz_target!(init: ...)`): a panic raised outside ssrao's own
/// crates while a third-party parser runs, which the loaders catch and report as an error naming
/// the file, is let through; any other panic, ssrao's own code's included where a loader ran it
/// under that catch, still ends the run as libFuzzer's hook does. Without this every caught parser panic would count as a crash.
pub fn init() {
    let fuzzer_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        // Raised in a registry crate, or in the standard library on its behalf (vtkio's
        // `vec![0; n]` overflowing its capacity is located in alloc): not in ssrao's crates.
        let ours = info
            .location()
            .is_none_or(|location| location.file().contains("crates/ssrao"));
        if ours || !ssrao_scene::load::in_foreign_parser() {
            fuzzer_hook(info);
        }
    }));
}

/// The extension and the contents of an input, where its extension is one of `accepted`.
pub fn split<'a>(data: &'a [u8], accepted: &[&str]) -> Option<(&'a str, &'a [u8])> {
    let nul = data.iter().take(16).position(|&b| b == 0)?;
    let extension = std::str::from_utf8(&data[..nul]).ok()?;
    accepted.contains(&extension).then_some((extension, &data[nul + 1..]))
}

/// Load options as `ssrao render` uses them, with [`FUZZ_MEMORY_BUDGET`].
pub fn options() -> LoadOptions {
    LoadOptions {
        volume: VolumeOptions {
            max_memory: Some(FUZZ_MEMORY_BUDGET),
            ..VolumeOptions::default()
        },
        ..LoadOptions::default()
    }
}

/// A name for an input in a folder that does not exist, so that a file it references (an NRRD
/// data file, a glTF buffer, an OBJ material library) is looked for and not found, never read
/// from the machine running the fuzzer.
pub fn detached_name(extension: &str) -> PathBuf {
    Path::new("/nonexistent-ssrao-fuzz").join(format!("input.{extension}"))
}

/// Loads `contents` as a file named `input.<extension>`. An error is a pass: the target checks
/// that no input panics, hangs or exhausts memory, and that a scene loaded is one ssrao can draw.
pub fn load(extension: &str, contents: &[u8]) {
    if let Ok(scene) = ssrao_scene::load::load_bytes(&detached_name(extension), contents, &options()) {
        check_scene(&scene);
    }
}

/// What a loader promises of a scene it returns: finite bounds of some geometry, meshes whose
/// triangles index their own vertices, volumes whose finite voxels fill their dimensions.
pub fn check_scene(scene: &ssrao_scene::Scene) {
    let (min, max) = scene.bounds().expect("a loaded scene holds geometry");
    assert!(min.is_finite() && max.is_finite(), "bounds {min} .. {max}");
    for mesh in &scene.meshes {
        let vertices = mesh.positions.len();
        assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < vertices));
    }
    for volume in &scene.volumes {
        let voxels = volume.dims.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
        assert_eq!(voxels, Some(volume.data.len()), "dims {:?}", volume.dims);
        assert!(volume.iso.is_finite() && volume.data.iter().all(|v| v.is_finite()));
    }
}
