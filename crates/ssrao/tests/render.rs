//! End-to-end tests of the `ssrao` binary: `ssrao render` (and a bare `ssrao`): files in and out,
//! golden images, bad input, figures.

mod common;

use common::*;

#[test]
fn no_arguments_writes_ssrao_png_of_the_default_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(dir.path(), &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("scene 'default'") && stdout.contains("timings:"),
        "{stdout}"
    );
    let image = image::open(dir.path().join("ssrao.png")).unwrap();
    assert_eq!((image.width(), image.height()), (1280, 720));
    assert_eq!(files_in(dir.path()).len(), 1);
}

/// Without `-v` a command prints the files it writes and nothing else: no report, no notice of
/// the backend it chose; a reader that closes the pipe early ends neither the run nor its file.
#[test]
fn the_default_output_is_one_line_per_file_written() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_ssrao"))
            .args(args)
            .current_dir(dir.path())
            .env("SSRAO_NO_GPU", "1")
            .output()
            .unwrap()
    };
    let out = run(&[
        "render", "--width", "64", "--height", "48", "--pass", "all", "-o", "fig.png",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "wrote fig-ao.png\nwrote fig-shaded.png\nwrote fig-depth.png\nwrote fig-normal.png\n"
    );
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
    let verbose = run(&["render", "-v", "--width", "64", "--height", "48", "-o", "v.png"]);
    let report = String::from_utf8_lossy(&verbose.stdout);
    assert!(
        report.contains("scene 'default'") && report.contains("  wrote v.png"),
        "{report}"
    );
    assert!(String::from_utf8_lossy(&verbose.stderr).contains("using the CPU backend"));

    // `| head -1`: standard output closed before the report's first line.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ssrao"))
        .args(["-v", "render", "--width", "64", "--height", "48", "-o", "piped.png"])
        .current_dir(dir.path())
        .env("SSRAO_NO_GPU", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let piped = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&piped.stderr);
    assert!(piped.status.success() && !stderr.contains("panicked"), "{stderr}");
    assert!(dir.path().join("piped.png").is_file());
}

#[test]
fn bad_input_gives_one_clear_error_and_no_output() {
    assert_clean_failure(
        &["render", "--radius-fraction", "-0.5", "-o", "x.png"],
        "radius-fraction",
    );
    assert_clean_failure(&["render", "--radius-world", "0", "-o", "x.png"], "radius-world");
    assert_clean_failure(&["render", "--directions", "0", "-o", "x.png"], "directions");
    assert_clean_failure(&["render", "--steps", "0", "-o", "x.png"], "steps");
    assert_clean_failure(&["render", "--width", "0", "-o", "x.png"], "width");
    assert_clean_failure(
        &["render", "--scene", "teapot", "-o", "x.png"],
        "unknown scene 'teapot'",
    );
    assert_clean_failure(&["render", "--preset", "ultra"], "preset");
    assert_clean_failure(&["render", "--thickness", "-1", "-o", "x.png"], "thickness");
    assert_clean_failure(
        &["render", "--point-radius", "0", "-o", "x.png"],
        "--point-radius must be a finite number > 0",
    );
    assert_clean_failure(
        &["render", "--blur-depth-sigma", "0", "-o", "x.png"],
        "blur-depth-sigma",
    );
    assert_clean_failure(
        &[
            "render",
            "--width",
            "64",
            "--height",
            "48",
            "--guard-band",
            "100000",
            "-o",
            "x.png",
        ],
        "guard-band must be at most",
    );
    assert_clean_failure(
        &["render", "--preset", "truth"],
        "expected fast, seed, horizon, default, high, author",
    );
    assert_clean_failure(&["render", "--eye", "1,2", "-o", "x.png"], "three comma-separated");
    assert_clean_failure(
        &["render", "--eye", "0,1.15,0", "--target", "0,1.15,0", "-o", "x.png"],
        "coincide",
    );
    assert_clean_failure(
        &["render", "--width", "32", "--height", "32", "-o", "no/such/dir/x.png"],
        "cannot write no/such/dir/x.png",
    );
    // No file holds a format its name denies.
    assert_clean_failure(
        &["render", "--width", "32", "--height", "32", "-o", "figure.jpg"],
        "figure.jpg: ssrao writes .png (pictures), .exr and .npy (float buffers), not .jpg",
    );
    assert_clean_failure(
        &["render", "--width", "32", "--height", "32", "--exr", "-o", "ao.png"],
        "--exr writes OpenEXR, which a .png name would deny",
    );
    assert_clean_failure(&["reference", "--samples", "1", "-o", "truth.tif"], "not .tif");
    assert_clean_failure(
        &[
            "render",
            "--width",
            "32",
            "--height",
            "32",
            "--pass",
            "all",
            "-o",
            "no/such/dir/x.png",
        ],
        "cannot write",
    );
}

#[test]
fn a_clamp_meant_as_none_renders_on_the_cpu_and_is_refused_clearly_by_the_gpu() {
    // `--max-radius-px 1e30` once asked the CPU kernel for a tap-table slot per quarter pixel
    // (4 * 10^30 of them: an allocation failure) and the GPU for a distance table to match.
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "render",
        "--width",
        "48",
        "--height",
        "32",
        "--max-radius-px",
        "1e30",
        "-o",
        "x.png",
    ];
    let out = ssrao(dir.path(), &[&args[..], &["--backend", "cpu"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(dir.path().join("x.png").exists());
    // With 1024 steps the GPU's table would take gigabytes: one clear error instead.
    let gpu_args = [&args[..], &["--backend", "gpu", "--steps", "1024"]].concat();
    let out = ssrao(dir.path(), &gpu_args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("no GPU adapter") && std::env::var("CI").as_deref() != Ok("true") {
        eprintln!("no GPU adapter outside CI: the GPU half is not checked here");
        return;
    }
    assert_clean_failure(&gpu_args, "storage-buffer limit");
}

#[test]
fn pass_all_and_exr_write_every_buffer() {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(
        dir.path(),
        &[
            "render", "--scene", "room", "--width", "40", "--height", "30", "--pass", "all", "-o", "r.png",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for pass in ["ao", "shaded", "depth", "normal"] {
        let image = image::open(dir.path().join(format!("r-{pass}.png"))).unwrap();
        assert_eq!((image.width(), image.height()), (40, 30));
    }
    let out = ssrao(
        dir.path(),
        &[
            "render", "--width", "40", "--height", "30", "--pass", "ao", "--exr", "-o", "a.exr",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(dir.path().join("a.exr")).unwrap();
    assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "OpenEXR magic number");
    assert_eq!(files_in(dir.path()).len(), 5);
}

/// The note's estimator (preset `seed`) on the default scene.
#[test]
fn default_scene_matches_the_golden_image() {
    check_golden("seed", "default-ao-240x160.png");
}

/// The truth-matched estimator (preset `default`) on the default scene.
#[test]
fn default_scene_matches_the_golden_image_of_the_default_preset() {
    check_golden("default", "default-preset-ao-240x160.png");
}

/// Crambin in the QuteMol figure style: flat colour x AO with silhouette outlines.
#[test]
fn the_qutemol_style_matches_its_golden_image() {
    assert!(check_qutemol_golden("cpu"));
}

/// `--style qutemol` is flat shading with outlines; the outlines darken covered pixels only, and
/// more of them the wider they are.
#[test]
fn outlines_darken_the_steps_in_depth_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let crambin = data("molecules/1ejg_crambin.pdb");
    let render = |name: &str, extra: &[&str]| {
        // On a transparent background, whose alpha tells the background from white atoms.
        let mut args = vec![
            "render",
            crambin.as_str(),
            "--backend",
            "cpu",
            "--width",
            "120",
            "--height",
            "90",
            "--background",
            "transparent",
        ];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["-o", name]);
        ssrao_ok(dir.path(), &args);
        image::open(dir.path().join(name)).unwrap().to_rgba8()
    };
    let style = render("style.png", &["--style", "qutemol"]);
    // At 90 rows both line widths are 1 pixel.
    let spelt = render(
        "spelt.png",
        &["--shading", "flat", "--outline", "--outline-jump", "0.01"],
    );
    assert_eq!(
        style, spelt,
        "--style qutemol is --shading flat --outline --outline-jump 0.01"
    );
    let plain = render("plain.png", &["--shading", "flat"]);
    let no_outline = render("off.png", &["--style", "qutemol", "--no-outline"]);
    assert_eq!(plain, no_outline);
    let wide = render("wide.png", &["--shading", "flat", "--outline", "--outline-width", "3"]);
    let darkened = |outlined: &image::RgbaImage| {
        let mut count = 0;
        for (p, q) in outlined.pixels().zip(plain.pixels()) {
            assert!(
                p.0.iter().zip(q.0).take(3).all(|(&a, b)| a <= b),
                "outlines only darken"
            );
            assert_eq!(p[3], q[3], "outlines leave the coverage as it is");
            if p != q {
                assert!(q[3] > 0, "the background is never outlined");
                count += 1;
            }
        }
        count
    };
    let thin = render("thin.png", &["--shading", "flat", "--outline"]);
    let (qutemol, thin, wide) = (darkened(&style), darkened(&thin), darkened(&wide));
    let covered = plain.pixels().filter(|p| p[3] > 0).count();
    assert!(thin > covered / 20 && thin < covered / 2, "{thin} of {covered}");
    assert!(wide > thin * 2, "3-pixel lines {wide}, 1-pixel {thin}");
    // The style's smaller jump rings more atoms.
    assert!(
        qutemol > thin && qutemol < covered,
        "qutemol {qutemol}, default {thin} of {covered}"
    );
}

#[test]
fn render_reads_files_and_rejects_broken_ones() {
    let dir = tempfile::tempdir().unwrap();
    let crambin = data("molecules/1ejg_crambin.pdb");
    let out = ssrao(
        dir.path(),
        &["render", &crambin, "--width", "64", "--height", "48", "-o", "c.png"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("637 spheres"));
    let image = image::open(dir.path().join("c.png")).unwrap().to_rgb8();
    assert!(image.pixels().any(|p| p[0] < 200), "the molecule is in view");
    std::fs::write(dir.path().join("broken.off"), "OFF\n3 1 0\n0 0 0\n1 0 0\n").unwrap();
    let out = ssrao(dir.path(), &["render", "broken.off", "-o", "b.png"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("broken.off") && stderr.contains("file ends"),
        "{stderr}"
    );
    assert!(!dir.path().join("b.png").exists());
    let out = ssrao(dir.path(), &["render", "missing.pdb", "-o", "m.png"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("missing.pdb"));
    // A 4D NIfTI-2 series renders its first volume; a glTF node cycle fails cleanly (it hung).
    let series = data("volumes/example_nifti2.nii.gz");
    let out = ssrao(
        dir.path(),
        &["render", &series, "--width", "48", "--height", "48", "-o", "v.png"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("example_nifti2.nii.gz (volume 1 of 2)"));
    assert!(dir.path().join("v.png").exists());
    let cycle = data("meshes/assimp/RecursiveNodes.gltf");
    let out = ssrao(dir.path(), &["render", &cycle, "-o", "r.png"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("RecursiveNodes.gltf") && stderr.contains("cycle"),
        "{stderr}"
    );
    assert!(!dir.path().join("r.png").exists());
}

#[test]
fn corrupted_molecules_give_one_clean_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let original = std::fs::read(data("molecules/1ejg_crambin.pdb")).unwrap();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut failures = 0;
    for round in 0..12 {
        let mut bytes = original.clone();
        for _ in 0..(5 + round * 5) {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let at = state as usize % bytes.len();
            bytes[at] = (state >> 32) as u8;
        }
        std::fs::write(dir.path().join("bad.pdb"), &bytes).unwrap();
        let out = ssrao(
            dir.path(),
            &["render", "bad.pdb", "--width", "16", "--height", "16", "-o", "bad.png"],
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "round {round}: {stderr}");
        if !out.status.success() {
            failures += 1;
            assert_eq!(stderr.lines().count(), 1, "round {round}: {stderr}");
            assert!(stderr.starts_with("error: ") && stderr.contains("bad.pdb"), "{stderr}");
            assert!(!dir.path().join("bad.png").exists());
        }
    }
    assert!(
        failures > 0,
        "the corruption must trip the parser at least once to test anything"
    );
}

/// `--supersample 3` writes output-size files: depth sampled at the pixel centres (the same rays
/// as without supersampling), AO averaged with the same look (radii scaled with the frame), and
/// silhouettes antialiased. A frame past the size limit fails before anything is written.
#[test]
fn supersampled_renders_keep_the_look_and_smooth_the_edges() {
    let dir = tempfile::tempdir().unwrap();
    let render = |name: &str, factor: &str| {
        ssrao_ok(
            dir.path(),
            &[
                "render",
                "--backend",
                "cpu",
                "--scene",
                "default",
                "--width",
                "240",
                "--height",
                "160",
                "--pass",
                "all",
                "--exr",
                "--supersample",
                factor,
                "-o",
                name,
            ],
        )
    };
    render("one.exr", "1");
    let out = render("three.exr", "3");
    assert!(String::from_utf8_lossy(&out.stdout).contains("rendered at 720x480"));
    let read = |name: &str| {
        let (w, h, values) = read_exr(&dir.path().join(name));
        assert_eq!((w, h), (240, 160), "{name}");
        values
    };
    let (depth_one, depth_three) = (read("one-depth.exr"), read("three-depth.exr"));
    for (a, b) in depth_one.iter().zip(&depth_three) {
        assert!((a - b).abs() <= 1e-4 * a.abs().max(1.0), "depth {a} vs {b}");
    }
    let (ao_one, ao_three) = (read("one-ao.exr"), read("three-ao.exr"));
    let covered: Vec<usize> = (0..depth_one.len()).filter(|&i| depth_one[i] > 0.0).collect();
    let mean = |ao: &[f32]| covered.iter().map(|&i| ao[i] as f64).sum::<f64>() / covered.len() as f64;
    let (mean_one, mean_three) = (mean(&ao_one), mean(&ao_three));
    // Measured 0.9675 and 0.9617; plain renders converge to 0.962 from 480 rows up (a 160-row
    // frame's short rays round to few distinct pixels).
    assert!(mean_one < 0.97, "the scene shows occlusion: mean AO {mean_one}");
    assert!(
        (mean_one - mean_three).abs() < 0.01,
        "mean AO {mean_one} vs {mean_three}"
    );
    let (_, _, shaded_one) = read_exr(&dir.path().join("one-shaded.exr"));
    let (_, _, shaded_three) = read_exr(&dir.path().join("three-shaded.exr"));
    // Background pixels (depth 0) next to a covered one: partly covered in the supersampled frame.
    let edge: Vec<usize> = (0..depth_one.len())
        .filter(|&i| {
            depth_one[i] == 0.0
                && [i.wrapping_sub(1), i + 1]
                    .iter()
                    .any(|&j| depth_one.get(j).is_some_and(|&d| d > 0.0))
        })
        .collect();
    assert!(edge.len() > 20, "{} edge pixels", edge.len());
    let mixed = |shaded: &[f32]| edge.iter().filter(|&&i| shaded[i] < 0.99).count();
    assert_eq!(
        mixed(&shaded_one),
        0,
        "without supersampling, background pixels are background"
    );
    assert!(
        mixed(&shaded_three) * 2 > edge.len(),
        "{} of {} edge pixels blended",
        mixed(&shaded_three),
        edge.len()
    );

    let big = ssrao(
        dir.path(),
        &[
            "render",
            "--width",
            "6000",
            "--height",
            "100",
            "--supersample",
            "3",
            "-o",
            "big.png",
        ],
    );
    assert!(!big.status.success());
    assert!(String::from_utf8_lossy(&big.stderr).contains("at most 16384"));
    assert!(!dir.path().join("big.png").exists());
}

#[test]
fn background_colour_and_transparency() {
    let dir = tempfile::tempdir().unwrap();
    let render = |extra: &[&str], output: &str| {
        let mut args = vec![
            "render",
            "--backend",
            "cpu",
            "--width",
            "64",
            "--height",
            "48",
            "-o",
            output,
        ];
        args.extend_from_slice(extra);
        let out = ssrao(dir.path(), &args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        image::open(dir.path().join(output)).unwrap()
    };
    // The corner is background in the default scene's framing; the centre is the scene.
    let coloured = render(&["--background", "#ff8000"], "c.png").to_rgb8();
    assert_eq!(coloured.get_pixel(0, 0).0, [255, 128, 0]);
    let transparent = render(&["--background", "transparent"], "t.png");
    assert!(transparent.color().has_alpha());
    let transparent = transparent.to_rgba8();
    assert_eq!(transparent.get_pixel(0, 0).0[3], 0);
    assert_eq!(transparent.get_pixel(32, 24).0[3], 255);
    // Where the scene covers the pixel, the colour is the one over any background.
    let white = render(&[], "w.png").to_rgb8();
    let (a, b) = (transparent.get_pixel(32, 24).0, white.get_pixel(32, 24).0);
    assert!(
        (0..3).all(|c| (a[c] as i32 - b[c] as i32).abs() <= 1),
        "{a:?} against {b:?}"
    );
    // Supersampled edges are partly covered.
    let edges = render(&["--background", "transparent", "--supersample", "2"], "s.png").to_rgba8();
    assert!(edges.pixels().any(|p| p.0[3] > 0 && p.0[3] < 255));
    assert_clean_failure(&["render", "--background", "#12345"], "--background");
}

/// The fence moved to survey coordinates (UTM metres, where f32 steps by 0.5) renders the AO it
/// renders at home, from the camera given in the file's coordinates: the file is recentred on
/// load and `--eye`/`--target` are brought along in f64.
#[test]
fn a_mesh_far_from_the_origin_renders_as_it_does_at_home() {
    let dir = tempfile::tempdir().unwrap();
    let shift = [512_000.0, 250.0, 4_100_000.0];
    let fence = std::fs::read_to_string(data("meshes/fence/fence.obj")).unwrap();
    let moved: String = fence
        .lines()
        .map(|line| match line.strip_prefix("v ") {
            Some(xyz) => {
                let v: Vec<f64> = xyz.split_whitespace().map(|t| t.parse().unwrap()).collect();
                format!(
                    "v {:.6} {:.6} {:.6}\n",
                    v[0] + shift[0],
                    v[1] + shift[1],
                    v[2] + shift[2]
                )
            }
            None => format!("{line}\n"),
        })
        .collect();
    std::fs::write(dir.path().join("far.obj"), moved).unwrap();
    let common = ["--backend", "cpu", "--width", "160", "--height", "120", "--pass", "ao"];
    let home = ssrao_ok(
        dir.path(),
        &[
            &["render", &data("meshes/fence/fence.obj"), "-o", "home.png"],
            &common[..],
        ]
        .concat(),
    );
    let report = String::from_utf8_lossy(&home.stdout);
    let at = |label: &str| {
        let p = point_after(&report, label);
        format!("{},{},{}", p[0] + shift[0], p[1] + shift[1], p[2] + shift[2])
    };
    let (eye, target) = (at("camera eye"), at("target"));
    let far = ssrao_ok(
        dir.path(),
        &[
            &["render", "far.obj", "-o", "far.png", "--eye", &eye, "--target", &target],
            &common[..],
        ]
        .concat(),
    );
    let far_report = String::from_utf8_lossy(&far.stdout);
    assert!(far_report.contains("shown recentred at"), "{far_report}");
    let read = |name: &str| image::open(dir.path().join(name)).unwrap().to_luma32f().into_raw();
    let (home, far) = (read("home.png"), read("far.png"));
    let mean = home.iter().zip(&far).map(|(a, b)| (a - b).abs()).sum::<f32>() / home.len() as f32;
    // Recentred: one pixel in 19,200 off by 1/255 (mean 4e-7); in f32 at these coordinates the
    // mean was 0.0038.
    assert!(
        mean < 1e-4 && largest_difference(&home, &far) <= 2.0 / 255.0,
        "mean {mean}"
    );
}

/// The same mesh in other units (a model in metres of something micrometres across, or in
/// millimetres of something kilometres across) gives the same AO: the loaders' areas and normals,
/// the framing and the ray caster's triangle test were absolute below 1e-6 and above 1e11.
#[test]
fn a_mesh_in_any_units_gives_the_same_ao() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(data("meshes/teddyBear/teddyBear.obj")).unwrap();
    let render = |scale: f64| -> Vec<f32> {
        let scaled: String = text
            .lines()
            .map(|line| match line.strip_prefix("v ") {
                Some(rest) => {
                    let xyz: Vec<f64> = rest
                        .split_whitespace()
                        .map(|v| v.parse::<f64>().unwrap() * scale)
                        .collect();
                    format!("v {:e} {:e} {:e}\n", xyz[0], xyz[1], xyz[2])
                }
                None => format!("{line}\n"),
            })
            .collect();
        let name = format!("bear-{scale:e}");
        std::fs::write(dir.path().join(format!("{name}.obj")), scaled).unwrap();
        let (obj, npy) = (format!("{name}.obj"), format!("{name}.npy"));
        ssrao_ok(
            dir.path(),
            &[
                "render",
                &obj,
                "--ground",
                "--backend",
                "cpu",
                "--width",
                "96",
                "--height",
                "72",
                "--pass",
                "ao",
                "-o",
                &npy,
            ],
        );
        read_npy(&dir.path().join(npy)).1
    };
    let unit = render(1.0);
    let covered = unit.iter().filter(|&&v| v < 0.999).count();
    assert!(covered > 200, "{covered} occluded pixels");
    for scale in [1e-9, 1e9] {
        let worst = largest_difference(&render(scale), &unit);
        assert!(worst < 2e-3, "scale {scale}: AO differs by {worst}");
    }
    // Beyond what 32-bit floats hold, a clear refusal rather than a wrong picture.
    for (corner, radius) in [("1e-14", "8.66e-15"), ("1e30", "8.66e29")] {
        let file = dir.path().join(format!("box-{corner}.obj"));
        let text = format!("v 0 0 0\nv {corner} 0 0\nv 0 {corner} 0\nv 0 0 {corner}\nf 1 2 3\nf 1 3 4\nf 1 4 2\n");
        std::fs::write(&file, text).unwrap();
        assert_clean_failure(
            &["render", file.to_str().unwrap(), "--backend", "cpu", "-o", "x.png"],
            &format!("the scene is {radius} of the file's units in radius; ssrao renders radii from 1e-12 to 1e13"),
        );
    }
}

/// Waters are left out unless asked for: 3o21's 578 water oxygens speckled its surface in red.
#[test]
fn waters_are_left_out_unless_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let file = data("molecules/3o21.pdb.gz");
    let spheres = |extra: &[&str]| {
        let mut args = vec![
            "render",
            &file,
            "--width",
            "16",
            "--height",
            "16",
            "--backend",
            "cpu",
            "-o",
            "w.png",
        ];
        args.extend(extra);
        String::from_utf8_lossy(&ssrao_ok(dir.path(), &args).stdout).into_owned()
    };
    assert!(spheres(&[]).contains("12215 spheres"));
    assert!(spheres(&["--water"]).contains("12793 spheres"));
    assert!(spheres(&["--water", "--no-water"]).contains("12215 spheres"));
}

/// A radius given in world units is marched in full unless a clamp is given, as `eval` and the
/// reference measure it, and the report says where it reaches past the preset's clamp.
#[test]
fn a_world_radius_is_honoured_unless_a_clamp_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let common = [
        "render",
        "--scene",
        "room",
        "--backend",
        "cpu",
        "--width",
        "160",
        "--height",
        "100",
        "--pass",
        "ao",
        "--radius-world",
        "2",
    ];
    let run = |extra: &[&str], out: &str| {
        let output = ssrao_ok(dir.path(), &[&common[..], &["-o", out], extra].concat());
        let (_, values) = read_npy(&dir.path().join(out));
        (String::from_utf8_lossy(&output.stdout).into_owned(), values)
    };
    let (report, honoured) = run(&[], "honoured.npy");
    assert!(
        report.contains("--radius-world 2 reaches") && report.contains("marched in full"),
        "{report}"
    );
    let (_, lifted) = run(&["--max-radius-px", "4096"], "lifted.npy");
    assert_eq!(honoured, lifted);
    let (report, cut) = run(&["--max-radius-px", "16"], "cut.npy");
    assert!(report.contains("cut to the 16-px clamp"), "{report}");
    // The cut radius misses the occluders beyond it: the room is lighter.
    let mean = |values: &[f32]| values.iter().sum::<f32>() / values.len() as f32;
    assert!(
        mean(&cut) > mean(&honoured) + 0.01,
        "{} vs {}",
        mean(&cut),
        mean(&honoured)
    );
}

/// `--camera` reads the `[camera]` table of a state the viewer saved (or that table alone) and
/// renders the view it describes: the same image as the eye, target and up it stands for.
#[test]
fn a_camera_file_gives_the_view_it_describes() {
    let dir = tempfile::tempdir().unwrap();
    let camera = "target = [0.5, 1.0, 0.0]\ndistance = 12.0\nyaw = 0.0\npitch = 0.0\nup = [0.0, 1.0, 0.0]\n\
                  fov_y_deg = 40.0\northographic = false\n";
    std::fs::write(
        dir.path().join("state.toml"),
        format!("ao-enabled = true\n\n[camera]\n{camera}"),
    )
    .unwrap();
    std::fs::write(dir.path().join("camera.toml"), camera).unwrap();
    let size = ["--width", "96", "--height", "64", "--backend", "cpu"];
    let render = |name: &str, extra: &[&str]| {
        let args: Vec<&str> = ["render", "-o", name]
            .iter()
            .chain(&size)
            .chain(extra)
            .copied()
            .collect();
        ssrao_ok(dir.path(), &args);
        image::open(dir.path().join(name)).unwrap().to_luma8().into_raw()
    };
    // Yaw 0 and pitch 0 about +y put the eye on the target's -z side.
    let by_flags = render(
        "flags.png",
        &[
            "--eye",
            "0.5,1,-12",
            "--target",
            "0.5,1,0",
            "--up",
            "0,1,0",
            "--fov",
            "40",
        ],
    );
    for file in ["state.toml", "camera.toml"] {
        let by_file = render("file.png", &["--camera", file]);
        let close = by_file
            .iter()
            .zip(&by_flags)
            .filter(|(a, b)| a.abs_diff(**b) <= 2)
            .count();
        assert!(
            close as f64 >= 0.999 * by_flags.len() as f64,
            "{file}: {close} of {} pixels",
            by_flags.len()
        );
        // Not the default view, which looks from +z.
        let default = render("default.png", &[]);
        assert!(
            by_file
                .iter()
                .zip(&default)
                .filter(|(a, b)| a.abs_diff(**b) > 8)
                .count()
                > by_flags.len() / 20
        );
    }
    std::fs::write(
        dir.path().join("nan.toml"),
        camera.replace("distance = 12.0", "distance = nan"),
    )
    .unwrap();
    std::fs::write(dir.path().join("none.toml"), "ao-enabled = true\n").unwrap();
    assert_clean_failure(
        &[
            "render",
            "--camera",
            &format!("{}/nan.toml", dir.path().display()),
            "-o",
            "x.png",
        ],
        "not a finite number",
    );
    assert_clean_failure(
        &[
            "render",
            "--camera",
            &format!("{}/none.toml", dir.path().display()),
            "-o",
            "x.png",
        ],
        "no camera in it",
    );
    assert_clean_failure(
        &["render", "--camera", "camera.toml", "--eye", "1,2,3", "-o", "x.png"],
        "cannot be used with",
    );
}

/// `--color-by` colours the atoms and leaves the AO alone; `--color-by-chain` is `--color-by
/// chain`; a file without B-factors keeps its element colours and warns.
#[test]
fn molecules_are_coloured_by_what_is_asked() {
    let dir = tempfile::tempdir().unwrap();
    let crambin = data("molecules/1ejg_crambin.pdb");
    let render = |name: &str, extra: &[&str]| {
        let args: Vec<&str> = [
            "render",
            &crambin,
            "--width",
            "64",
            "--height",
            "48",
            "--backend",
            "cpu",
            "-o",
            name,
        ]
        .iter()
        .chain(extra)
        .copied()
        .collect();
        ssrao_ok(dir.path(), &args);
        image::open(dir.path().join(name)).unwrap().to_rgb8().into_raw()
    };
    let element = render("element.png", &[]);
    let chain = render("chain.png", &["--color-by", "chain"]);
    assert_eq!(render("old.png", &["--color-by-chain"]), chain);
    for by in ["residue", "b-factor"] {
        let image = render("by.png", &["--color-by", by]);
        let changed = image.iter().zip(&element).filter(|(a, b)| a.abs_diff(**b) > 10).count();
        assert!(changed > element.len() / 10, "{by}: {changed}");
    }
    let xyz = data("molecules/caffeine.xyz");
    let out = ssrao_ok(
        dir.path(),
        &[
            "render",
            &xyz,
            "--width",
            "32",
            "--height",
            "24",
            "--color-by",
            "b-factor",
            "-o",
            "xyz.png",
        ],
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("no B-factors"));
}

/// The default view fits the geometry itself: for every kind of input the covered pixels span
/// 80-95% of the frame's limiting side (the isosurface, not the volume's box), and a ground
/// added under the object does not move the camera.
#[test]
fn the_default_view_fits_the_geometry_to_the_frame() {
    let dir = tempfile::tempdir().unwrap();
    let points: String = (0..400)
        .map(|i| {
            let t = i as f32 * 0.1;
            format!("{} {} {}\n", t.cos() * (1.0 + t * 0.1), t * 0.3, t.sin() * 2.0)
        })
        .collect();
    std::fs::write(dir.path().join("spiral.xyz"), points).unwrap();
    let inputs = [
        data("molecules/1ejg_crambin.pdb"),
        data("meshes/teddyBear/teddyBear.obj"),
        // Not the fence: its cut-out mask hides texels at the quads' edges, which framing (of
        // the geometry, not of its texture) keeps in the frame.
        data("volumes/skull_2.9.inr.gz"),
        "spiral.xyz".into(),
    ];
    for input in &inputs {
        for (width, height) in [(160u32, 120u32), (100, 150)] {
            let (w, h) = (width.to_string(), height.to_string());
            let out = ssrao_ok(
                dir.path(),
                &[
                    "render",
                    input,
                    "--width",
                    &w,
                    "--height",
                    &h,
                    "--backend",
                    "cpu",
                    "--pass",
                    "depth",
                    "--exr",
                    "-o",
                    "d.exr",
                ],
            );
            let (_, _, depth) = read_exr(&dir.path().join("d.exr"));
            let (mut lo, mut hi) = ([u32::MAX; 2], [0u32; 2]);
            for (i, _) in depth.iter().enumerate().filter(|(_, d)| **d > 0.0) {
                let (x, y) = (i as u32 % width, i as u32 / width);
                lo = [lo[0].min(x), lo[1].min(y)];
                hi = [hi[0].max(x), hi[1].max(y)];
            }
            let spans = [
                (hi[0] + 1 - lo[0]) as f32 / width as f32,
                (hi[1] + 1 - lo[1]) as f32 / height as f32,
            ];
            let fill = spans[0].max(spans[1]);
            assert!((0.80..=0.95).contains(&fill), "{input} at {w}x{h}: spans {spans:?}");
            // Centred: the margins on either side of the limiting side differ by a few pixels.
            let camera_line = |stdout: &[u8]| {
                String::from_utf8_lossy(stdout)
                    .lines()
                    .find(|line| line.trim_start().starts_with("camera eye"))
                    .expect("a camera line")
                    .to_string()
            };
            if input.ends_with(".obj") && width == 160 {
                let grounded = ssrao_ok(
                    dir.path(),
                    &[
                        "render",
                        input,
                        "--ground",
                        "--width",
                        &w,
                        "--height",
                        &h,
                        "--backend",
                        "cpu",
                        "-o",
                        "g.png",
                    ],
                );
                // The same eye looking the same way (the target may slide along the view).
                let (line, ground_line) = (camera_line(&out.stdout), camera_line(&grounded.stdout));
                let view = |line: &str| {
                    let eye = glam::DVec3::from_array(point_after(line, "eye "));
                    let target = glam::DVec3::from_array(point_after(line, "target "));
                    (eye, (target - eye).normalize())
                };
                let ((eye, forward), (ground_eye, ground_forward)) = (view(&line), view(&ground_line));
                assert!(
                    eye.distance(ground_eye) < 1e-3 * eye.length().max(1.0) && forward.dot(ground_forward) > 1.0 - 1e-6,
                    "{input}: the ground moved the camera: {line} | {ground_line}"
                );
            }
        }
    }
}
