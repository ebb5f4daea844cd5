//! Data is read from regular files only: a scene file, or a file it names (a material library,
//! a data file, a glTF buffer), that is a FIFO or a device is refused or passed over at once,
//! where reading it would block forever (a FIFO) or never end (`/dev/zero`). The loads here let
//! files name files anywhere: a device outside the folder is refused by the folder rule too
//! (`references.rs`), and this is the rule for one the user allowed.
#![cfg(unix)]

use ssrao_scene::{load, LoadOptions, Scene};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Loads `path` on a thread and gives its result, failing the test if the load takes longer than
/// a few seconds (it would block or read forever).
fn load_promptly(path: PathBuf) -> Result<Scene, String> {
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let options = LoadOptions {
            references: ssrao_scene::load::References::Anywhere,
            ..Default::default()
        };
        let _ = send.send(load(&path, &options).map_err(|e| e.to_string()));
    });
    receive
        .recv_timeout(Duration::from_secs(20))
        .expect("the load did not end: it read a FIFO or a device")
}

fn fifo(path: &Path) {
    let status = std::process::Command::new("mkfifo").arg(path).status().unwrap();
    assert!(status.success());
}

#[test]
fn a_fifo_given_as_the_scene_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pipe.pdb");
    fifo(&path);
    let error = load_promptly(path).unwrap_err();
    assert!(error.contains("pipe.pdb") && error.contains("a FIFO"), "{error}");
}

#[test]
fn a_material_library_that_is_a_device_is_passed_over() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tri.obj");
    std::fs::write(
        &path,
        "mtllib /dev/zero\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    )
    .unwrap();
    let scene = load_promptly(path).unwrap();
    assert_eq!(scene.meshes.iter().map(|m| m.triangles.len()).sum::<usize>(), 1);
}

#[test]
fn a_data_file_that_is_a_device_or_a_fifo_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let header =
        |data: &str| format!("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: {data}\n");
    let path = dir.path().join("zero.nhdr");
    std::fs::write(&path, header("/dev/zero")).unwrap();
    let error = load_promptly(path).unwrap_err();
    assert!(error.contains("/dev/zero") && error.contains("a device"), "{error}");

    fifo(&dir.path().join("voxels.raw"));
    let path = dir.path().join("pipe.nhdr");
    std::fs::write(&path, header("voxels.raw")).unwrap();
    let error = load_promptly(path).unwrap_err();
    assert!(error.contains("voxels.raw") && error.contains("a FIFO"), "{error}");
}

#[test]
fn a_gltf_buffer_that_names_a_device_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("zero.gltf");
    let gltf = r#"{"asset": {"version": "2.0"},
        "buffers": [{"uri": "/dev/zero", "byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0}"#;
    std::fs::write(&path, gltf).unwrap();
    let error = load_promptly(path).unwrap_err();
    assert!(error.contains("zero.gltf") && error.contains("a device"), "{error}");
}
