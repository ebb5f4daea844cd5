//! End-to-end tests of the `ssrao` binary: `ssrao ao`: AO from another renderer's depth and normal
//! images (EXR, NumPy, PFM, PNG), and its refusals of bad input.

mod common;

use common::*;

#[test]
fn ao_from_exported_depth_and_normal_images_matches_the_render() {
    // `ssrao render --pass all --exr` exports the G-buffer's linear depth and view normals;
    // `ssrao ao` fed those files and the same projection and radius must compute the AO of the
    // render's depth-only CPU path.
    let dir = tempfile::tempdir().unwrap();
    let render = ssrao_ok(
        dir.path(),
        &[
            "render",
            "--backend",
            "cpu",
            "--scene",
            "default",
            // A view whose normals keep clear of grazing, where negating them is not neutral.
            "--eye",
            "5.4942,-5.4431,10.9884",
            "--target",
            "0,1.15,0",
            "--width",
            "96",
            "--height",
            "64",
            "--pass",
            "all",
            "--exr",
            "--guard-band",
            "0",
            "--depth-only",
            "--radius-world",
            "0.5",
            "-o",
            "r.exr",
        ],
    );
    let stdout = String::from_utf8_lossy(&render.stdout);
    let fov = stdout
        .split("fov ")
        .nth(1)
        .and_then(|rest| rest.split('°').next())
        .expect("the render prints its projection")
        .to_string();
    // `ssrao ao` on a depth and a normal file of the directory, with the render's projection and
    // radius: the AO it writes to `output`.
    let ao_of = |depth: &str, normal: &str, extra: &[&str], output: &str| -> Vec<f32> {
        let mut args = vec![
            "ao",
            "--depth",
            depth,
            "--normal",
            normal,
            "--fov",
            &fov,
            "--radius-world",
            "0.5",
            "--exr",
            "-o",
            output,
        ];
        args.extend_from_slice(extra);
        ssrao_ok(dir.path(), &args);
        read_exr(&dir.path().join(output)).2
    };
    let from_images = ao_of("r-depth.exr", "r-normal.exr", &[], "a.exr");
    let (w, h, rendered) = read_exr(&dir.path().join("r-ao.exr"));
    assert_eq!(rendered.len(), from_images.len());
    let worst = largest_difference(&rendered, &from_images);
    assert!(worst < 1e-4, "largest difference {worst}");
    assert!(rendered.iter().any(|&v| v < 0.9), "the scene has occluded pixels");
    let (_, _, depth) = read_exr(&dir.path().join("r-depth.exr"));
    assert!(depth.contains(&0.0), "the scene has background");

    // Blender-style empty pixels (depth 1e10) are background too.
    let marked: Vec<f32> = depth.iter().map(|&d| if d > 0.0 { d } else { 1e10 }).collect();
    write_exr(&dir.path().join("z.exr"), (w, h), vec![("Z", marked)]);
    assert_eq!(ao_of("z.exr", "r-normal.exr", &[], "z-ao.exr"), from_images);

    // The same normals in a world where the camera is turned and moved (as Blender's Normal pass
    // stores them), with the camera-to-world matrix as Blender prints it: the same AO.
    let image = exr::prelude::read_first_flat_layer_from_file(dir.path().join("r-normal.exr")).unwrap();
    let channel = |name: &str| -> Vec<f32> {
        let list = &image.layer_data.channel_data.list;
        let found = list
            .iter()
            .find(|c| c.name.to_string().ends_with(name))
            .expect("an R, G and B channel");
        found.sample_data.values_as_f32().collect()
    };
    let view_normals = [channel("R"), channel("G"), channel("B")];
    let camera_to_world = glam::Mat3::from_axis_angle(glam::Vec3::new(0.3, -0.8, 0.52).normalize(), 2.1);
    let world: Vec<glam::Vec3> = (0..w * h)
        .map(|i| camera_to_world * glam::Vec3::new(view_normals[0][i], view_normals[1][i], view_normals[2][i]))
        .collect();
    let world_channels = ["R", "G", "B"].iter().enumerate();
    let world_channels = world_channels.map(|(axis, name)| (*name, world.iter().map(|n| n[axis]).collect()));
    write_exr(&dir.path().join("world-normal.exr"), (w, h), world_channels.collect());
    let m = camera_to_world;
    let printed = format!(
        "Matrix((({}, {}, {}, 4.0), ({}, {}, {}, -2.5), ({}, {}, {}, 7.0), (0.0, 0.0, 0.0, 1.0)))",
        m.x_axis.x, m.y_axis.x, m.z_axis.x, m.x_axis.y, m.y_axis.y, m.z_axis.y, m.x_axis.z, m.y_axis.z, m.z_axis.z
    );
    let from_world = |extra: &[&str], output: &str| ao_of("r-depth.exr", "world-normal.exr", extra, output);
    let turned = from_world(&["--normal-space", "world", "--camera-to-world", &printed], "w-ao.exr");
    let worst = largest_difference(&turned, &from_images);
    assert!(worst < 1e-3, "world normals: largest difference {worst}");
    // Read as view-space normals they are wrong, and the AO shows it.
    let unturned = from_world(&[], "u-ao.exr");
    let mean_error = unturned
        .iter()
        .zip(&from_images)
        .map(|(a, b)| (a - b).abs())
        .sum::<f32>()
        / from_images.len() as f32;
    assert!(mean_error > 0.01, "the rotation matters: mean difference {mean_error}");

    // Normals as a renderer may write them: negated everywhere (a two-sided surface seen from
    // behind) gives the same AO; turned to face a little away from the eye wherever they are
    // within 9 degrees of grazing (smooth normals along silhouettes) gives an AO closer to the
    // render's than the same normals negated into the surface (the rule before: black rims).
    let tan_half = (fov.parse::<f32>().unwrap().to_radians() * 0.5).tan();
    let ray = |i: usize| {
        let (x, y) = ((i % w) as f32, (i / w) as f32);
        let ndc = glam::Vec2::new(
            (2.0 * x + 1.0 - w as f32) / w as f32,
            (h as f32 - 2.0 * y - 1.0) / h as f32,
        );
        glam::Vec3::new(ndc.x * tan_half * w as f32 / h as f32, ndc.y * tan_half, -1.0).normalize()
    };
    let view: Vec<glam::Vec3> = (0..w * h)
        .map(|i| glam::Vec3::new(view_normals[0][i], view_normals[1][i], view_normals[2][i]))
        .collect();
    let write_normals = |name: &str, normals: &[glam::Vec3]| {
        let channels = ["R", "G", "B"].iter().enumerate();
        let channels = channels.map(|(axis, label)| (*label, normals.iter().map(|n| n[axis]).collect()));
        write_exr(&dir.path().join(name), (w, h), channels.collect());
    };
    let negated: Vec<glam::Vec3> = view.iter().map(|n| -*n).collect();
    write_normals("negated.exr", &negated);
    let worst = largest_difference(&ao_of("r-depth.exr", "negated.exr", &[], "n-ao.exr"), &from_images);
    assert!(worst < 1e-4, "negated normals: largest difference {worst}");
    let mut turned_away = 0;
    let away: Vec<glam::Vec3> = (0..w * h)
        .map(|i| {
            let (n, ray) = (view[i], ray(i));
            if n == glam::Vec3::ZERO || -n.dot(ray) > 0.15 {
                return n;
            }
            turned_away += 1;
            let across = (n - ray * n.dot(ray)).normalize();
            across * (1.0f32 - 0.1 * 0.1).sqrt() + ray * 0.1
        })
        .collect();
    assert!(turned_away >= 5, "only {turned_away} grazing normals");
    write_normals("away.exr", &away);
    let negated_away: Vec<glam::Vec3> = (0..w * h)
        .map(|i| if away[i] == view[i] { view[i] } else { -away[i] })
        .collect();
    write_normals("negated-away.exr", &negated_away);
    let mean_error =
        |ao: &[f32]| ao.iter().zip(&from_images).map(|(a, b)| (a - b).abs()).sum::<f32>() / ao.len() as f32;
    let bent_error = mean_error(&ao_of("r-depth.exr", "away.exr", &[], "away-ao.exr"));
    let negated_error = mean_error(&ao_of("r-depth.exr", "negated-away.exr", &[], "negated-away-ao.exr"));
    assert!(
        bent_error < 0.5 * negated_error,
        "normals facing away along the silhouettes: mean error {bent_error}, {negated_error} negated"
    );

    // A 16-bit PNG of the depth normalised from near to far, without normals (reconstructed from
    // depth): close to the same AO, not equal (quantised depth, depth normals).
    let (near, far) = (1.0f32, 40.0f32);
    assert!(depth.iter().all(|&d| d == 0.0 || (near..far).contains(&d)));
    let grey: Vec<u16> = depth
        .iter()
        .map(|&d| {
            if d > 0.0 {
                ((d - near) / (far - near) * 65535.0).round() as u16
            } else {
                65535
            }
        })
        .collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w as u32, h as u32, grey)
        .unwrap()
        .save(dir.path().join("d.png"))
        .unwrap();
    ssrao_ok(
        dir.path(),
        &[
            "ao",
            "--depth",
            "d.png",
            "--near",
            "1",
            "--far",
            "40",
            "--fov",
            &fov,
            "--radius-world",
            "0.5",
            "--exr",
            "-o",
            "p.exr",
        ],
    );
    let (_, _, from_png) = read_exr(&dir.path().join("p.exr"));
    // Over the covered pixels (the background is 1 in both).
    let covered: Vec<usize> = (0..depth.len()).filter(|&i| depth[i] > 0.0).collect();
    let mean_error = covered.iter().map(|&i| (rendered[i] - from_png[i]).abs()).sum::<f32>() / covered.len() as f32;
    assert!(mean_error < 0.02, "mean difference {mean_error}");

    // A depth camera's 16-bit PNG of millimetres (0: no data), with the render's normals: the
    // same AO but for the millimetre rounding.
    let millimetres: Vec<u16> = depth.iter().map(|&d| (d * 1000.0).round() as u16).collect();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w as u32, h as u32, millimetres)
        .unwrap()
        .save(dir.path().join("mm.png"))
        .unwrap();
    let from_mm = ao_of("mm.png", "r-normal.exr", &["--depth-scale", "0.001"], "mm.exr");
    let worst = largest_difference(&from_mm, &from_images);
    assert!(worst < 0.02, "millimetre PNG: largest difference {worst}");
    // A float image in millimetres takes the same scale.
    let float_mm: Vec<f32> = depth.iter().map(|&d| d * 1000.0).collect();
    write_exr(&dir.path().join("mm.exr"), (w, h), vec![("Z", float_mm)]);
    let worst = largest_difference(
        &ao_of("mm.exr", "r-normal.exr", &["--depth-scale", "0.001"], "mm-ao.exr"),
        &from_images,
    );
    assert!(worst < 1e-3, "millimetre EXR: largest difference {worst}");
    // The reversed-Z depth of an infinite far plane (near / z, 0 = background), as most engines
    // now write it: `--far inf`.
    let reversed: Vec<f32> = depth.iter().map(|&d| if d > 0.0 { 0.05 / d } else { 0.0 }).collect();
    write_exr(&dir.path().join("rz.exr"), (w, h), vec![("Z", reversed)]);
    let from_reversed = ao_of(
        "rz.exr",
        "r-normal.exr",
        &["--depth-encoding", "reversed-ndc", "--near", "0.05", "--far", "inf"],
        "rz-ao.exr",
    );
    let worst = largest_difference(&from_reversed, &from_images);
    assert!(
        worst < 2e-3,
        "reversed-Z with an infinite far plane: largest difference {worst}"
    );
}

/// A depth camera's noise (here 0.2% of the depth, pixel by pixel) darkens the AO all over, as
/// the march takes it for occluders; `--depth-denoise 2` takes most of that error away.
#[test]
fn depth_denoise_takes_out_most_of_the_error_of_noisy_depth() {
    let dir = tempfile::tempdir().unwrap();
    let common = ["--width", "160", "--height", "120", "--radius-world", "0.5", "--exr"];
    let render = [
        &[
            "render",
            "--backend",
            "cpu",
            "--scene",
            "default",
            "--pass",
            "all",
            "--guard-band",
            "0",
            "--depth-only",
        ][..],
        &common,
        &["-o", "r.exr"],
    ]
    .concat();
    ssrao_ok(dir.path(), &render);
    let (w, h, depth) = read_exr(&dir.path().join("r-depth.exr"));
    let (_, _, clean) = read_exr(&dir.path().join("r-ao.exr"));
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let noisy: Vec<f32> = depth
        .iter()
        .map(|&d| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            // Uniform in [-1, 1), scaled to a standard deviation of 0.2%.
            let unit = (state >> 40) as f32 / (1u64 << 23) as f32 - 1.0;
            d * (1.0 + 0.002 * 3f32.sqrt() * unit)
        })
        .collect();
    write_exr(&dir.path().join("noisy.exr"), (w, h), vec![("Z", noisy)]);
    let error_of = |extra: &[&str], output: &str| {
        let fov = ["--fov", "45"];
        let args = [
            &["ao", "--depth", "noisy.exr"][..],
            &fov,
            &common[4..6],
            &["--exr", "-o", output],
            extra,
        ]
        .concat();
        ssrao_ok(dir.path(), &args);
        let (_, _, ao) = read_exr(&dir.path().join(output));
        let covered: Vec<usize> = (0..depth.len()).filter(|&i| depth[i] > 0.0).collect();
        covered.iter().map(|&i| (ao[i] - clean[i]).abs()).sum::<f32>() / covered.len() as f32
    };
    let (raw, denoised) = (
        error_of(&[], "raw.exr"),
        error_of(&["--depth-denoise", "2"], "denoised.exr"),
    );
    assert!(raw > 0.02, "the noise should show: mean error {raw}");
    assert!(denoised < 0.5 * raw, "denoised mean error {denoised}, raw {raw}");
}

#[test]
fn ao_from_images_rejects_bad_input_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    image::GrayImage::from_raw(4, 4, vec![128; 16])
        .unwrap()
        .save(dir.path().join("d.png"))
        .unwrap();
    image::RgbImage::from_raw(2, 2, vec![128; 12])
        .unwrap()
        .save(dir.path().join("n.png"))
        .unwrap();
    let run = |args: &[&str], needle: &str| {
        let out = ssrao(dir.path(), args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(
            stderr.contains(needle),
            "{args:?}: '{stderr}' should mention '{needle}'"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!dir.path().join("ao.png").exists(), "{args:?} left ao.png behind");
    };
    run(&["ao", "--depth", "missing.exr"], "missing.exr");
    // World-space normals: what is missing or wrong in the camera matrix is named.
    let identity = "1,0,0,0,1,0,0,0,1";
    for (extra, needle) in [
        (&["--normal-space", "world"][..], "needs --camera-to-world"),
        (&["--camera-to-world", identity], "--normal-space world"),
        (
            &["--normal-space", "world", "--camera-to-world", identity],
            "describes a --normal image",
        ),
        (
            &["--normal-space", "world", "--camera-to-world", "1,0,0,0,1,0,0,0"],
            "16, 12 or 9 numbers",
        ),
        (
            &["--normal-space", "world", "--camera-to-world", "1,0,0,0,0,0,0,0,1"],
            "singular",
        ),
        (
            &["--normal-space", "world", "--camera-to-world", "1,0,0,0,x,0,0,0,1"],
            "'x' is not a finite number",
        ),
        (&["--depth-scale", "0"], "--depth-scale must be a finite number > 0"),
        (&["--depth-denoise", "100"], "at most 32"),
        (
            &["--depth-scale", "0.001", "--depth-encoding", "ndc"],
            "does not go with another --depth-encoding",
        ),
    ] {
        let args = [&["ao", "--depth", "d.png", "--near", "1", "--far", "2"][..], extra].concat();
        run(&args, needle);
    }
    run(&["ao", "--depth", "d.png"], "--near and --far");
    run(
        &[
            "ao", "--depth", "d.png", "--near", "1", "--far", "2", "--normal", "n.png",
        ],
        "2x2 pixels",
    );
    run(
        &["ao", "--depth", "d.png", "--near", "2", "--far", "1"],
        "0 < --near < --far",
    );
    run(
        &["ao", "--depth", "d.png", "--near", "1", "--far", "2", "--fov", "200"],
        "--fov",
    );
    // An orthographic view wider than floats reach: the points are infinite, not the scene.
    run(
        &[
            "ao",
            "--depth",
            "d.png",
            "--near",
            "1",
            "--far",
            "2",
            "--ortho-half-height",
            "1e30",
        ],
        "span more than a 32-bit float",
    );
}

/// The buffers as NumPy arrays and PFM files, the forms Python pipelines and PBRT or Mitsuba
/// write: `render -o x.npy` writes them, `ssrao ao` reads them back (float64 Fortran order,
/// float16 channels first, both PFM byte orders) and gives the render's AO.
#[test]
fn numpy_and_pfm_buffers_give_the_render_its_ao() {
    let dir = tempfile::tempdir().unwrap();
    let common = ["--width", "96", "--height", "64", "--radius-world", "0.5"];
    ssrao_ok(
        dir.path(),
        &[
            &[
                "render",
                "--backend",
                "cpu",
                "--pass",
                "all",
                "--guard-band",
                "0",
                "--depth-only",
                "-o",
                "r.npy",
            ],
            &common[..],
        ]
        .concat(),
    );
    let (ao_shape, rendered) = read_npy(&dir.path().join("r-ao.npy"));
    let (depth_shape, depth) = read_npy(&dir.path().join("r-depth.npy"));
    let (normal_shape, normal) = read_npy(&dir.path().join("r-normal.npy"));
    assert_eq!(
        (ao_shape, depth_shape.clone(), normal_shape),
        (vec![64, 96], vec![64, 96], vec![64, 96, 3])
    );
    assert!(rendered.iter().any(|&v| v < 0.9) && depth.contains(&0.0));
    let (h, w) = (64usize, 96usize);
    let ao_of = |depth: &str, normal: &str| -> Vec<f32> {
        ssrao_ok(
            dir.path(),
            &[
                &["ao", "--depth", depth, "--normal", normal, "--fov", "45", "-o", "a.npy"],
                &common[4..],
            ]
            .concat(),
        );
        read_npy(&dir.path().join("a.npy")).1
    };
    let from_npy = ao_of("r-depth.npy", "r-normal.npy");
    assert!(largest_difference(&rendered, &from_npy) < 1e-4);

    // Depth as float64 in Fortran (column-major) order; normals as float16, channels first.
    let column_major: Vec<f64> = (0..w)
        .flat_map(|x| (0..h).map(move |y| (x, y)))
        .map(|(x, y)| depth[y * w + x] as f64)
        .collect();
    write_npy(
        &dir.path().join("d64.npy"),
        "<f8",
        &[64, 96],
        npyz::Order::Fortran,
        column_major,
    );
    let planar: Vec<npyz::half::f16> = (0..3)
        .flat_map(|c| normal.iter().skip(c).step_by(3).map(|&v| npyz::half::f16::from_f32(v)))
        .collect();
    write_npy(&dir.path().join("n16.npy"), "<f2", &[3, 64, 96], npyz::Order::C, planar);
    assert_eq!(ao_of("d64.npy", "r-normal.npy"), from_npy);
    // Half-precision normals move the AO a little.
    assert!(largest_difference(&ao_of("r-depth.npy", "n16.npy"), &from_npy) < 0.02);

    // A pinhole camera's focal length in pixels: fy = (h / 2) / tan(fov / 2).
    let focal = format!("{}", 32.0 / 22.5f64.to_radians().tan());
    ssrao_ok(
        dir.path(),
        &[
            &[
                "ao",
                "--depth",
                "r-depth.npy",
                "--normal",
                "r-normal.npy",
                "--focal-px",
                &focal,
                "-o",
                "f.npy",
            ],
            &common[4..],
        ]
        .concat(),
    );
    assert!(largest_difference(&read_npy(&dir.path().join("f.npy")).1, &from_npy) < 1e-4);
    let depth_file = dir.path().join("r-depth.npy").to_string_lossy().into_owned();
    assert_clean_failure(
        &["ao", "--depth", &depth_file, "--focal-px", "0"],
        "--focal-px must be > 0",
    );

    write_pfm(&dir.path().join("d.pfm"), (w, h), 1, &depth, true);
    write_pfm(&dir.path().join("n.pfm"), (w, h), 3, &normal, false);
    assert_eq!(ao_of("d.pfm", "n.pfm"), from_npy);

    // A grey file cannot be the normals; a 4D array is no image.
    assert_clean_failure(
        &[
            "ao",
            "--depth",
            &dir.path().join("d.pfm").to_string_lossy(),
            "--normal",
            &dir.path().join("d.pfm").to_string_lossy(),
        ],
        "holds 1 channels; 3 are needed",
    );
    write_npy(
        &dir.path().join("cube.npy"),
        "<f4",
        &[2, 2, 2, 2],
        npyz::Order::C,
        vec![1.0f32; 16],
    );
    assert_clean_failure(
        &["ao", "--depth", &dir.path().join("cube.npy").to_string_lossy()],
        "array of shape [2, 2, 2, 2]",
    );
    std::fs::write(dir.path().join("short.pfm"), b"Pf\n4 4\n-1.0\n\0\0\0\0").unwrap();
    assert_clean_failure(
        &["ao", "--depth", &dir.path().join("short.pfm").to_string_lossy()],
        "truncated",
    );
}

#[cfg(unix)]
#[test]
fn a_depth_image_that_is_a_device_or_a_fifo_is_refused_at_once() {
    assert_clean_failure(
        &["ao", "--depth", "/dev/zero", "--fov", "45", "-o", "a.png"],
        "is a device",
    );
    let dir = tempfile::tempdir().unwrap();
    let status = std::process::Command::new("mkfifo")
        .arg(dir.path().join("d.npy"))
        .status()
        .unwrap();
    assert!(status.success());
    let out = common::ssrao(dir.path(), &["ao", "--depth", "d.npy", "--fov", "45", "-o", "a.png"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a FIFO"));
}

#[test]
fn buffer_sizes_a_header_claims_are_checked_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    // A NumPy header whose shape's product wraps to 0 in 64 bits, then 16 bytes of data: once
    // read as an empty array and indexed past its end.
    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296), }";
    let mut header = dict.to_string();
    while !(10 + header.len() + 1).is_multiple_of(64) {
        header.push(' ');
    }
    header.push('\n');
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    npy.extend((header.len() as u16).to_le_bytes());
    npy.extend(header.as_bytes());
    npy.extend([0u8; 16]);
    std::fs::write(dir.path().join("wraps.npy"), npy).unwrap();
    let out = ssrao(
        dir.path(),
        &["ao", "--depth", "wraps.npy", "--fov", "45", "-o", "a.png"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    // npyz's unchecked product panics in a debug build (caught) and wraps in a release one.
    let refused = stderr.contains("needs more data") || stderr.contains("malformed input");
    assert!(
        !out.status.success() && stderr.contains("wraps.npy") && refused,
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");

    // An OpenEXR file whose data window claims 65536 x 65536 pixels (17 GB as f32).
    let small = dir.path().join("small.exr");
    write_exr(&small, (4, 4), vec![("Z", vec![1.0; 16])]);
    let mut exr = std::fs::read(&small).unwrap();
    for name in [&b"dataWindow\0box2i\0"[..], &b"displayWindow\0box2i\0"[..]] {
        let at = exr.windows(name.len()).position(|w| w == name).unwrap() + name.len() + 4;
        for (k, value) in [0i32, 0, 65535, 65535].iter().enumerate() {
            exr[at + 4 * k..at + 4 * k + 4].copy_from_slice(&value.to_le_bytes());
        }
    }
    std::fs::write(dir.path().join("huge.exr"), exr).unwrap();
    let out = ssrao(dir.path(), &["ao", "--depth", "huge.exr", "--fov", "45", "-o", "a.png"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && stderr.contains("65536x65536"), "{stderr}");
    assert!(!dir.path().join("a.png").exists());
}

/// World-space normals through a camera matrix in OpenCV's axes give the view normals' AO with
/// `--camera-convention opencv`; read as OpenGL's, most of them face away, and `ao` warns.
#[test]
fn camera_conventions_and_normals_facing_away() {
    let dir = tempfile::tempdir().unwrap();
    ssrao_ok(
        dir.path(),
        &[
            "render",
            "--backend",
            "cpu",
            "--width",
            "96",
            "--height",
            "64",
            "--pass",
            "all",
            "--guard-band",
            "0",
            "-o",
            "r.npy",
        ],
    );
    let (shape, normal) = read_npy(&dir.path().join("r-normal.npy"));
    // The identity camera-to-world in OpenCV's axes: world = (x, -y, -z) of the view normal.
    let world: Vec<f32> = normal.chunks(3).flat_map(|n| [n[0], -n[1], -n[2]]).collect();
    write_npy(&dir.path().join("world.npy"), "<f4", &shape, npyz::Order::C, world);
    let common = ["ao", "--depth", "r-depth.npy", "--fov", "45"];
    let world_args = [
        "--normal",
        "world.npy",
        "--normal-space",
        "world",
        "--camera-to-world",
        "1 0 0 0 1 0 0 0 1",
    ];
    ssrao_ok(
        dir.path(),
        &[&common[..], &["--normal", "r-normal.npy", "-o", "view.npy"]].concat(),
    );
    let right = ssrao_ok(
        dir.path(),
        &[
            &common[..],
            &world_args[..],
            &["--camera-convention", "opencv", "-o", "cv.npy"],
        ]
        .concat(),
    );
    assert!(!String::from_utf8_lossy(&right.stderr).contains("face away"));
    let (_, view) = read_npy(&dir.path().join("view.npy"));
    let (_, cv) = read_npy(&dir.path().join("cv.npy"));
    assert!(largest_difference(&view, &cv) < 1e-5);
    let wrong = ssrao_ok(dir.path(), &[&common[..], &world_args[..], &["-o", "gl.npy"]].concat());
    let stderr = String::from_utf8_lossy(&wrong.stderr);
    assert!(
        stderr.contains("warning: world.npy")
            && stderr.contains("normals face away")
            && stderr.contains("--camera-convention"),
        "{stderr}"
    );
}
