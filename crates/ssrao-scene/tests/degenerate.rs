//! Files that load but whose numbers or geometry would once have made a useless picture or an
//! unbounded load: a stray far point, a node graph that explodes.

mod common;

use common::load_default;

/// An XYZ file of a 6^3 lattice of carbon atoms 1.5 apart, and `extra` more atoms.
fn lattice_xyz(extra: &[[f64; 3]]) -> String {
    let mut atoms: Vec<[f64; 3]> = (0..216)
        .map(|i| [(i % 6) as f64 * 1.5, (i / 6 % 6) as f64 * 1.5, (i / 36) as f64 * 1.5])
        .collect();
    atoms.extend_from_slice(extra);
    let mut text = format!("{}\nlattice\n", atoms.len());
    for [x, y, z] in atoms {
        text += &format!("C {x} {y} {z}\n");
    }
    text
}

#[test]
fn a_far_stray_point_is_left_out_of_the_framing_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let clean_path = dir.path().join("clean.xyz");
    std::fs::write(&clean_path, lattice_xyz(&[])).unwrap();
    let clean = load_default(&clean_path);
    assert!(
        clean.warnings.is_empty() && clean.bulk.is_none(),
        "{:?}",
        clean.warnings
    );

    let stray_path = dir.path().join("stray.xyz");
    std::fs::write(&stray_path, lattice_xyz(&[[1e6, 0.0, 0.0]])).unwrap();
    let stray = load_default(&stray_path);
    let (_, whole) = stray.bounding_sphere().unwrap();
    let (center, radius) = stray.framing_sphere().unwrap();
    let (clean_center, clean_radius) = clean.framing_sphere().unwrap();
    // The whole scene still holds the stray atom (it is drawn where the view reaches it)...
    assert!(whole > 4e5, "{whole}");
    // ...but the view frames the lattice, as it does without it.
    assert!(
        (radius - clean_radius).abs() < 1e-3 * clean_radius,
        "{radius} vs {clean_radius}"
    );
    assert!(center.distance(clean_center + stray.offset.as_vec3() - clean.offset.as_vec3()) < 1e-2);
    assert_eq!(stray.warnings.len(), 1, "{:?}", stray.warnings);
    assert!(
        stray.warnings[0].starts_with("1 of 217 points lie far from the rest"),
        "{}",
        stray.warnings[0]
    );

    // Two lattices far apart are two objects, not one and a stray: both framed.
    let pair_path = dir.path().join("pair.xyz");
    let second: Vec<[f64; 3]> = (0..216)
        .map(|i| [1e3 + (i % 6) as f64, (i / 6 % 6) as f64, (i / 36) as f64])
        .collect();
    std::fs::write(&pair_path, lattice_xyz(&second)).unwrap();
    let pair = load_default(&pair_path);
    assert!(pair.bulk.is_none() && pair.warnings.is_empty(), "{:?}", pair.warnings);
}

/// A glTF file of `levels + 1` nodes, each but the last listing the next one twice as a child,
/// the last placing a one-triangle mesh: 2^levels triangles.
fn doubling_gltf(dir: &std::path::Path, levels: usize) -> std::path::PathBuf {
    let triangle: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0.]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    std::fs::write(dir.join("triangle.bin"), &triangle).unwrap();
    let mut nodes: Vec<String> = (0..levels)
        .map(|i| {
            format!(
                r#"{{"children":[{0},{0}],"translation":[0,0,{1}]}}"#,
                i + 1,
                i as f32 * 0.01
            )
        })
        .collect();
    nodes.push(r#"{"mesh":0}"#.into());
    let gltf = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                      "min":[0,0,0],"max":[1,1,0]}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "buffers":[{{"uri":"triangle.bin","byteLength":36}}]}}"#,
        nodes.join(",")
    );
    let path = dir.join(format!("doubling{levels}.gltf"));
    std::fs::write(&path, gltf).unwrap();
    path
}

#[test]
fn a_gltf_node_graph_that_explodes_is_refused_with_its_count() {
    let dir = tempfile::tempdir().unwrap();
    // Ten doublings place the triangle 1024 times, as the graph says.
    let scene = load_default(&doubling_gltf(dir.path(), 10));
    assert_eq!(common::triangles(&scene), 1024);
    // Twenty-five once hung the loader (and panicked in the BVH at twenty): refused, counted,
    // before anything is placed.
    let path = doubling_gltf(dir.path(), 25);
    let error = ssrao_scene::load(&path, &Default::default()).unwrap_err().to_string();
    assert!(
        error.contains("doubling25.gltf") && error.contains("places 67108863 nodes and up to 33554432 triangles"),
        "{error}"
    );
}
