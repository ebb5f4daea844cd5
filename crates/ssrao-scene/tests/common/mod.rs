//! What the loader tests share: where the committed and the shared data lie, and small
//! helpers. Each test crate uses some of them.
#![allow(dead_code)]

use ssrao_scene::{load, LoadOptions, Scene};
use std::path::{Path, PathBuf};

pub fn repo_data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rel)
}

/// A file of the shared data set; `None` (with a notice) when it is absent outside CI.
pub fn shared_data(rel: &str) -> Option<PathBuf> {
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

pub fn load_default(path: &Path) -> Scene {
    load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

pub fn gunzip(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_end(&mut out)
        .unwrap();
    out
}

pub fn triangles(scene: &Scene) -> usize {
    scene.meshes.iter().map(|m| m.triangles.len()).sum()
}

/// Writes `bytes` to a temporary file named `name` and loads it: must fail, naming the file.
pub fn expect_error(name: &str, bytes: &[u8], needle: &str) {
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

/// The atoms of `scene` as (centre, radius), for comparing loaders.
pub fn atoms(scene: &Scene) -> Vec<(glam::Vec3, f32)> {
    scene.spheres.iter().map(|s| (s.center, s.radius)).collect()
}

/// The area-weighted normal of every triangle of a scene: equal for two meshes that cover the
/// same surface with the same winding.
pub fn area_vector(scene: &Scene) -> glam::Vec3 {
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

/// The error loading `path` gives (which must fail).
pub fn load_error(path: &Path) -> String {
    load(path, &LoadOptions::default()).map(|_| ()).unwrap_err().to_string()
}

/// `path` fails to load with an error that names it and mentions `needle`.
pub fn expect_error_at(path: &Path, needle: &str) {
    let error = load_error(path);
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(error.contains(&*name) && error.contains(needle), "{error}");
}

/// A single-file NIfTI-1 (`n+1`) of uint8 voxels: the header with `dims` (x, y, z), unit voxel
/// sizes and `slope` (`scl_slope`; 0 means none), then `voxels`.
pub fn nifti1_uint8(dims: [i16; 3], slope: f32, voxels: &[u8]) -> Vec<u8> {
    let mut nifti = vec![0u8; 352];
    nifti[..4].copy_from_slice(&348i32.to_le_bytes());
    for (k, d) in [3, dims[0], dims[1], dims[2]].iter().enumerate() {
        nifti[40 + 2 * k..42 + 2 * k].copy_from_slice(&d.to_le_bytes());
    }
    nifti[70..72].copy_from_slice(&2i16.to_le_bytes()); // datatype: uint8
    nifti[72..74].copy_from_slice(&8i16.to_le_bytes()); // bitpix
    for k in 0..4 {
        nifti[76 + 4 * k..80 + 4 * k].copy_from_slice(&1f32.to_le_bytes()); // pixdim
    }
    nifti[108..112].copy_from_slice(&352f32.to_le_bytes()); // vox_offset
    nifti[112..116].copy_from_slice(&slope.to_le_bytes()); // scl_slope
    nifti[344..348].copy_from_slice(b"n+1\0");
    nifti.extend_from_slice(voxels);
    nifti
}
