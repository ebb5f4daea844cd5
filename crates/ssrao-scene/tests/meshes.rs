//! Mesh loaders (OBJ, PLY, STL, OFF, glTF) on real files and as exporters write them: triangles,
//! normals, colours, textures, cut-out masks, recentring.

mod common;

use common::*;
use ssrao_scene::{load, LoadOptions, Scene};

#[test]
fn ply_and_stl_in_ascii_and_binary() {
    use glam::Vec3;
    // A tetrahedron, written in the four encodings.
    let v = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
    let faces = [[0u32, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    let dir = tempfile::tempdir().unwrap();
    let mut ascii_ply = String::from(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n\
        property float y\nproperty float z\nelement face 4\nproperty list uchar int \
        vertex_indices\nend_header\n",
    );
    for p in v {
        ascii_ply += &format!("{} {} {}\n", p.x, p.y, p.z);
    }
    for f in faces {
        ascii_ply += &format!("3 {} {} {}\n", f[0], f[1], f[2]);
    }
    std::fs::write(dir.path().join("a.ply"), ascii_ply).unwrap();
    let mut binary_ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float \
        x\nproperty float y\nproperty float z\nelement face 4\nproperty list uchar int \
        vertex_indices\nend_header\n"
        .to_vec();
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
            "accessors":[{{"bufferView":0,"componentType":5122,"normalized":true,"count":3,"type":"VEC3",
                           "min":[0,0,0],"max":[1,1,0]}},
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
        "ply\nformat ascii 1.0\nelement vertex {}\nproperty double x\nproperty double y\nproperty \
            double z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n{}\n{}\n",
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
    let stl = "solid t\nfacet normal 0 1 0\nouter loop\nvertex 512000 0 4100000\nvertex 512001 0 \
        4100000\nvertex 512000 0 4100001\nendloop\nendfacet\nendsolid t\n";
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
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_texture_transform"],"scene":0,
            "scenes":[{{"nodes":[0]}}],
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
