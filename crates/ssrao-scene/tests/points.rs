//! Point-cloud and particle loaders (vertex-only PLY and OBJ, .xyz, .pts, .csv, LAMMPS dumps): a sphere per point.

mod common;

use common::*;
use ssrao_scene::{load, LoadOptions};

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
    let mut atoms = String::from(
        "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n20\nITEM: BOX BOUNDS \
        ff ff ff\n0 20\n0 1\n0 1\nITEM: ATOMS id type x y z\n",
    );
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
        b"ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n0 1 0\n\
            0 1 0\n0 1 0\nITEM: ATOMS id xs ys zs\n1 0 0 0\n",
        "scaled coordinates need an orthogonal box",
    );
}
