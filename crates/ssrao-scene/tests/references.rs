//! The files a file names (NRRD data files, glTF buffers, OBJ material libraries, VTK pieces)
//! are read from its own folder and the folders below it unless the caller allows more: a file
//! from elsewhere could otherwise name `../../../etc/shadow` and render what it holds.

mod common;

use common::repo_data;
use ssrao_scene::load::References;
use ssrao_scene::{load, LoadOptions};
use std::path::Path;

fn anywhere() -> LoadOptions {
    LoadOptions {
        references: References::Anywhere,
        ..Default::default()
    }
}

/// Loads `path` with the default options, expecting the refusal of the reference `name`.
fn expect_refused(path: &Path, name: &str) {
    let error = load(path, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        error.contains(&path.display().to_string())
            && error.contains(&format!("'{name}' is outside the folder"))
            && error.contains("--references-anywhere"),
        "{error}"
    );
}

/// A 4^3 uint8 volume with a 2^3 cube of 255 in its middle.
fn cube_voxels() -> Vec<u8> {
    (0..64)
        .map(|i: usize| {
            let inside = |c: usize| (1..3).contains(&c);
            if inside(i % 4) && inside(i / 4 % 4) && inside(i / 16) {
                255
            } else {
                0
            }
        })
        .collect()
}

fn nrrd_header(data_file: &str) -> String {
    format!("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: {data_file}\n\n")
}

#[test]
fn an_nrrd_data_file_outside_the_folder_is_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("inner");
    std::fs::create_dir_all(inner.join("sub")).unwrap();
    std::fs::write(dir.path().join("outside.raw"), cube_voxels()).unwrap();
    std::fs::write(inner.join("sub/inside.raw"), cube_voxels()).unwrap();

    let up = inner.join("up.nhdr");
    std::fs::write(&up, nrrd_header("../outside.raw")).unwrap();
    expect_refused(&up, "../outside.raw");
    assert!(load(&up, &anywhere()).unwrap().volumes.len() == 1);

    // An absolute name is no way round it.
    let absolute = inner.join("absolute.nhdr");
    let outside = dir.path().join("outside.raw").canonicalize().unwrap();
    std::fs::write(&absolute, nrrd_header(&outside.display().to_string())).unwrap();
    expect_refused(&absolute, &outside.display().to_string());

    // Nor a link in the folder that points out of it.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(&outside, inner.join("link.raw")).unwrap();
        let linked = inner.join("linked.nhdr");
        std::fs::write(&linked, nrrd_header("link.raw")).unwrap();
        expect_refused(&linked, "link.raw");
    }

    // Below the folder is the file's own.
    let below = inner.join("below.nhdr");
    std::fs::write(&below, nrrd_header("sub/inside.raw")).unwrap();
    let scene = load(&below, &LoadOptions::default()).unwrap();
    assert_eq!(scene.volumes[0].dims, [4, 4, 4]);
}

#[test]
fn a_gltf_buffer_outside_the_folder_is_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("inner");
    std::fs::create_dir(&inner).unwrap();
    let triangle: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(dir.path().join("triangle.bin"), &triangle).unwrap();
    let gltf = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                      "min":[0,0,0],"max":[1,1,0]}],
        "bufferViews":[{"buffer":0,"byteLength":36}],
        "buffers":[{"uri":"../triangle.bin","byteLength":36}]}"#;
    let path = inner.join("triangle.gltf");
    std::fs::write(&path, gltf).unwrap();
    expect_refused(&path, "../triangle.bin");
    let scene = load(&path, &anywhere()).unwrap();
    assert_eq!(scene.meshes[0].triangles.len(), 1);
}

#[test]
fn an_obj_material_library_outside_the_folder_is_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("inner");
    std::fs::create_dir(&inner).unwrap();
    std::fs::write(dir.path().join("red.mtl"), "newmtl red\nKd 1 0 0\n").unwrap();
    let path = inner.join("triangle.obj");
    std::fs::write(
        &path,
        "mtllib ../red.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
    )
    .unwrap();
    expect_refused(&path, "../red.mtl");
    let scene = load(&path, &anywhere()).unwrap();
    assert_eq!(scene.meshes[0].triangles.len(), 1);
}

#[test]
fn a_vtk_piece_outside_the_folder_is_refused_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("inner");
    std::fs::create_dir(&inner).unwrap();
    for piece in ["sphere_0.vtp", "sphere_1.vtp"] {
        std::fs::copy(repo_data(&format!("vtk/parallel/{piece}")), dir.path().join(piece)).unwrap();
    }
    let header = std::fs::read_to_string(repo_data("vtk/parallel/sphere.pvtp"))
        .unwrap()
        .replace("Source=\"sphere_", "Source=\"../sphere_");
    let path = inner.join("sphere.pvtp");
    std::fs::write(&path, header).unwrap();
    expect_refused(&path, "../sphere_0.vtp");
    let whole = common::load_default(&repo_data("vtk/parallel/sphere.pvtp"));
    let allowed = load(&path, &anywhere()).unwrap();
    assert_eq!(common::triangles(&allowed), common::triangles(&whole));
}
