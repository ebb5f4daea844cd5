//! End-to-end tests of the `ssrao` binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ssrao(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ssrao"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run ssrao")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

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

fn assert_clean_failure(args: &[&str], needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(dir.path(), args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(
        stderr.to_lowercase().contains(&needle.to_lowercase()),
        "{args:?}: stderr '{stderr}' should mention '{needle}'"
    );
    assert_eq!(
        stderr.lines().filter(|l| l.starts_with("error")).count(),
        1,
        "exactly one error line: '{stderr}'"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        files_in(dir.path()).is_empty(),
        "{args:?} left files behind: {:?}",
        files_in(dir.path())
    );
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

/// Renders the AO pass of the default scene with `preset` and compares it with the committed
/// golden image `name`. Set SSRAO_BLESS=1 to regenerate after an intended change (and look at it).
fn check_golden(preset: &str, name: &str) {
    check_golden_on(preset, name, "cpu");
}

fn check_golden_on(preset: &str, name: &str, backend: &str) {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(name);
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "render",
        "--backend",
        backend,
        "--width",
        "240",
        "--height",
        "160",
        "--pass",
        "ao",
        "--preset",
        preset,
        "--eye",
        "2.5,-1.5,6",
        "--target",
        "0,1.3,0",
        "-o",
        "ao.png",
    ];
    let out = ssrao(dir.path(), &args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if backend == "gpu" && stderr.contains("no GPU adapter") && std::env::var("CI").as_deref() != Ok("true") {
        eprintln!("skipping: {stderr}");
        return;
    }
    assert!(out.status.success(), "{stderr}");
    let rendered = dir.path().join("ao.png");
    if std::env::var_os("SSRAO_BLESS").is_some() && backend == "cpu" {
        std::fs::copy(&rendered, &golden).unwrap();
    }
    let a = image::open(&rendered).unwrap().to_luma8();
    let b = image::open(&golden).expect("golden image present").to_luma8();
    assert_eq!(a.dimensions(), b.dimensions());
    let diffs: Vec<i32> = a
        .pixels()
        .zip(b.pixels())
        .map(|(p, q)| (p[0] as i32 - q[0] as i32).abs())
        .collect();
    let within = diffs.iter().filter(|&&d| d <= 2).count() as f64 / diffs.len() as f64;
    let worst = *diffs.iter().max().unwrap();
    // Float rounding may differ across CPUs and compilers; a real change moves many pixels.
    assert!(
        within >= 0.995 && worst <= 24,
        "{name}: {:.2}% of pixels within 2/255, worst {worst}",
        within * 100.0
    );
    let dark = a.pixels().filter(|p| p[0] < 200).count();
    assert!(dark > 200, "{name}: the golden scene must show occlusion");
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

fn data(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data")
        .join(rel)
        .to_string_lossy()
        .into_owned()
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
fn reference_and_eval_write_images_and_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(
        dir.path(),
        &[
            "reference",
            "--scene",
            "room",
            "--width",
            "40",
            "--height",
            "30",
            "--samples",
            "16",
            "-o",
            "ref.png",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let reference = image::open(dir.path().join("ref.png")).unwrap().to_luma8();
    assert!(
        reference.pixels().any(|p| p[0] < 160),
        "the room's corners are occluded in the reference"
    );
    let args = [
        "eval",
        "--scene",
        "room",
        "--width",
        "40",
        "--height",
        "30",
        "--samples",
        "16",
        "-o",
        "ev",
        "--json",
        "m.json",
    ];
    let out = ssrao(dir.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("m.json")).unwrap()).unwrap();
    for key in ["mae", "rmse", "bias", "ssim", "pixels", "radius_world"] {
        assert!(json[key].is_number(), "{key} missing in {json}");
    }
    let (mae, rmse, ssim) = (
        json["mae"].as_f64().unwrap(),
        json["rmse"].as_f64().unwrap(),
        json["ssim"].as_f64().unwrap(),
    );
    assert!(
        mae > 0.0 && mae < 0.2 && rmse >= mae && ssim > 0.3 && ssim <= 1.0,
        "{json}"
    );
    assert_eq!(json["pixels"].as_u64(), Some(1200));
    let side = image::open(dir.path().join("ev-side.png")).unwrap();
    assert_eq!((side.width(), side.height()), (120, 30));
    assert!(dir.path().join("ev-heatmap.png").exists());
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

#[test]
fn bench_tiny_matrix_writes_its_json_schema() {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(dir.path(), &["bench", "--tiny", "--json", "bench.json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap()).unwrap();
    assert_eq!(json["schema"], "ssrao-bench/2");
    let records = json["records"].as_array().unwrap();
    let cpu: Vec<_> = records.iter().filter(|r| r["backend"] == "cpu").collect();
    let gpu: Vec<_> = records.iter().filter(|r| r["backend"] == "gpu").collect();
    assert_eq!(cpu.len(), 4, "2 scenes x 2 presets x 1 size");
    let ci = std::env::var("CI").as_deref() == Ok("true");
    if ci || !gpu.is_empty() {
        // Timestamps on lavapipe and real GPUs: one record per pass.
        assert_eq!(gpu.len(), 16, "2 scenes x 2 presets x 4 passes");
    }
    for r in records {
        for key in ["scene", "preset", "backend", "pass"] {
            assert!(r[key].is_string(), "{key} in {r}");
        }
        for key in ["width", "height", "median_ms", "min_ms", "max_ms", "peak_memory_bytes"] {
            assert!(r[key].is_number(), "{key} in {r}");
        }
        let (min, median, max) = (
            r["min_ms"].as_f64().unwrap(),
            r["median_ms"].as_f64().unwrap(),
            r["max_ms"].as_f64().unwrap(),
        );
        assert!(min <= median && median <= max && min >= 0.0, "{r}");
        if r["pass"] == "ao" {
            assert!(r["taps_per_pixel"].as_f64().unwrap() > 1.0, "{r}");
            assert!(r["taps_per_second"].as_f64().unwrap() > 0.0, "{r}");
        } else {
            assert!(r["taps_per_pixel"].is_null(), "{r}");
            assert!(
                ["gbuffer", "blur", "composite"].contains(&r["pass"].as_str().unwrap()),
                "{r}"
            );
        }
    }
    for g in gpu.iter().filter(|r| r["pass"] == "ao") {
        let twin = cpu
            .iter()
            .find(|c| c["scene"] == g["scene"] && c["preset"] == g["preset"])
            .unwrap();
        assert_eq!(g["taps_per_pixel"], twin["taps_per_pixel"]);
    }
    let out = ssrao(dir.path(), &["bench", "--sizes", "12x", "--repeats", "1"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("WIDTHxHEIGHT"));
}

#[test]
fn sweep_matches_eval_and_marks_a_pareto_front() {
    let dir = tempfile::tempdir().unwrap();
    let common = [
        "eval",
        "--scene",
        "room",
        "--width",
        "48",
        "--height",
        "32",
        "--samples",
        "16",
    ];
    let sweep_args: Vec<&str> = common
        .iter()
        .copied()
        .chain(["--sweep", "--json", "s.json", "--plot", "s.svg", "-o", "sw"])
        .collect();
    let out = ssrao(dir.path(), &sweep_args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let sweep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json")).unwrap()).unwrap();
    assert_eq!(sweep["schema"], "ssrao-sweep/1");
    let records = sweep["records"].as_array().unwrap();
    assert_eq!(records.len(), 27);
    assert!(records.iter().any(|r| r["pareto"] == true));
    for r in records {
        for key in ["directions", "steps", "mae", "rmse", "bias", "ssim", "ms", "pixels"] {
            assert!(r[key].is_number(), "{key} in {r}");
        }
    }
    let svg = std::fs::read_to_string(dir.path().join("s.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Pareto front"));
    // The same case through plain eval gives the same numbers.
    let eval_args: Vec<&str> = common
        .iter()
        .copied()
        .chain([
            "--preset",
            "default",
            "--directions",
            "8",
            "--steps",
            "16",
            "--json",
            "e.json",
            "-o",
            "ev",
        ])
        .collect();
    let out = ssrao(dir.path(), &eval_args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("e.json")).unwrap()).unwrap();
    let same = records
        .iter()
        .find(|r| r["estimator"] == "bitmask" && r["directions"] == 8 && r["steps"] == 16)
        .unwrap();
    for key in ["mae", "rmse", "bias", "ssim"] {
        assert_eq!(
            same[key].as_f64(),
            eval[key].as_f64(),
            "{key}: sweep {} vs eval {}",
            same[key],
            eval[key]
        );
    }
}

/// The GPU backend (rasterised / impostor G-buffer, WGSL kernel, blur) reproduces the CPU
/// reference's golden images through the same command line.
#[test]
fn gpu_backend_matches_the_cpu_golden_images() {
    check_golden_on("seed", "default-ao-240x160.png", "gpu");
    check_golden_on("default", "default-preset-ao-240x160.png", "gpu");
}

/// `auto` takes a hardware GPU but not a software rasteriser (lavapipe in CI), on which the CPU
/// kernel is faster, except for what only the GPU backend does (`--per-vertex`).
#[test]
fn auto_skips_a_software_adapter_unless_the_gpu_is_needed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["render", "--width", "48", "--height", "32", "-o", "out.png"];
        args.extend_from_slice(extra);
        let out = ssrao(dir.path(), &args);
        let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
        (out.status.success(), text(&out.stdout), text(&out.stderr))
    };
    let (ok, gpu_stdout, gpu_stderr) = run(&["--backend", "gpu"]);
    if !ok && gpu_stderr.contains("no GPU adapter") && std::env::var("CI").as_deref() != Ok("true") {
        eprintln!("skipping: {gpu_stderr}");
        return;
    }
    assert!(ok, "{gpu_stderr}");
    let adapter = gpu_stdout
        .lines()
        .find_map(|line| line.trim().strip_prefix("backend gpu: "))
        .unwrap_or_else(|| panic!("adapter line in {gpu_stdout}"))
        .to_string();
    let (ok, auto_stdout, auto_stderr) = run(&["--backend", "auto"]);
    assert!(ok, "{auto_stderr}");
    if adapter.ends_with(", Cpu)") {
        assert!(auto_stdout.contains("backend cpu"), "{adapter}: {auto_stdout}");
        assert_eq!(auto_stderr.lines().count(), 1, "one notice line: {auto_stderr}");
        assert!(
            auto_stderr.contains("software") && auto_stderr.contains("using the CPU backend"),
            "{auto_stderr}"
        );
        let (ok, vertex_stdout, vertex_stderr) =
            run(&["--backend", "auto", "--scene", "sphere-on-plane", "--per-vertex"]);
        assert!(ok, "{vertex_stderr}");
        assert!(
            vertex_stdout.contains(&format!("backend gpu: {adapter}")),
            "{vertex_stdout}"
        );
    } else {
        assert!(
            auto_stdout.contains(&format!("backend gpu: {adapter}")),
            "{auto_stdout}"
        );
    }
}

#[test]
fn without_an_adapter_auto_falls_back_and_gpu_fails() {
    let dir = tempfile::tempdir().unwrap();
    let run = |backend: &str| {
        Command::new(env!("CARGO_BIN_EXE_ssrao"))
            .current_dir(dir.path())
            .env("SSRAO_NO_GPU", "1")
            .args([
                "render",
                "--width",
                "64",
                "--height",
                "48",
                "--backend",
                backend,
                "-o",
                "out.png",
            ])
            .output()
            .unwrap()
    };
    let auto = run("auto");
    assert!(auto.status.success());
    let notice = String::from_utf8_lossy(&auto.stderr);
    assert_eq!(notice.lines().count(), 1, "one notice line: {notice}");
    assert!(notice.contains("using the CPU backend"), "{notice}");
    assert!(String::from_utf8_lossy(&auto.stdout).contains("backend cpu"));
    std::fs::remove_file(dir.path().join("out.png")).unwrap();

    let gpu = run("gpu");
    assert!(!gpu.status.success());
    let error = String::from_utf8_lossy(&gpu.stderr);
    assert_eq!(error.lines().count(), 1, "one error line: {error}");
    assert!(error.contains("no GPU adapter"), "{error}");
    assert!(!dir.path().join("out.png").exists(), "no output after a failure");
}

/// `eval --backend gpu` runs the WGSL kernel and blur on the same ray-cast G-buffer: the error
/// figures against the reference must match the CPU's.
#[test]
fn eval_on_the_gpu_reports_the_cpu_figures() {
    let dir = tempfile::tempdir().unwrap();
    let run = |backend: &str| {
        let json = format!("{backend}.json");
        let out = ssrao(
            dir.path(),
            &[
                "eval",
                "--scene",
                "room",
                "--width",
                "96",
                "--height",
                "64",
                "--samples",
                "32",
                "--backend",
                backend,
                "--json",
                &json,
            ],
        );
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        if !out.status.success() {
            return Err(stderr);
        }
        let text = std::fs::read_to_string(dir.path().join(&json)).unwrap();
        Ok(serde_json::from_str::<serde_json::Value>(&text).unwrap())
    };
    let cpu = run("cpu").expect("cpu eval");
    let gpu = match run("gpu") {
        Ok(gpu) => gpu,
        Err(e) if e.contains("no GPU adapter") && std::env::var("CI").as_deref() != Ok("true") => return,
        Err(e) => panic!("{e}"),
    };
    for key in ["mae", "rmse", "bias", "ssim"] {
        let (c, g) = (cpu[key].as_f64().unwrap(), gpu[key].as_f64().unwrap());
        assert!((c - g).abs() < 1e-3, "{key}: cpu {c}, gpu {g}");
    }
}

/// The room's default view has the ceiling crease just above the frame: with the default guard
/// band the edge pixels see it, and the error against the ray-traced truth drops.
#[test]
fn the_guard_band_brings_eval_closer_to_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let mae = |guard: Option<&str>| {
        let mut args = vec![
            "eval",
            "--scene",
            "room",
            "--width",
            "96",
            "--height",
            "64",
            "--samples",
            "64",
            "-o",
            "ev",
            "--json",
            "m.json",
        ];
        if let Some(guard) = guard {
            args.extend(["--guard-band", guard]);
        }
        let out = ssrao(dir.path(), &args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("m.json")).unwrap()).unwrap();
        json["mae"].as_f64().unwrap()
    };
    let (without, with) = (mae(Some("0")), mae(None));
    assert!(
        with < 0.8 * without,
        "MAE {without} without the guard band, {with} with it"
    );
}

/// `ssrao` with `args`, which must succeed.
fn ssrao_ok(dir: &Path, args: &[&str]) -> Output {
    let out = ssrao(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The largest absolute difference of two images' values.
fn largest_difference(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Writes an OpenEXR file of 32-bit float channels.
fn write_exr(path: &Path, size: (usize, usize), channels: Vec<(&str, Vec<f32>)>) {
    let channels = channels
        .into_iter()
        .map(|(name, values)| exr::prelude::AnyChannel::new(name, exr::prelude::FlatSamples::F32(values)));
    let layer = exr::prelude::Layer::new(
        size,
        exr::prelude::LayerAttributes::default(),
        exr::prelude::Encoding::FAST_LOSSLESS,
        exr::prelude::AnyChannels::sort(channels.collect()),
    );
    exr::prelude::WritableImage::write(&exr::prelude::Image::from_layer(layer))
        .to_file(path)
        .unwrap();
}

/// The first channel of an OpenEXR file, with its size.
fn read_exr(path: &Path) -> (usize, usize, Vec<f32>) {
    let image = exr::prelude::read_first_flat_layer_from_file(path).unwrap();
    let layer = &image.layer_data;
    let samples = layer.channel_data.list[0].sample_data.values_as_f32().collect();
    (layer.size.width(), layer.size.height(), samples)
}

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
        .split("fov_y_deg: ")
        .nth(1)
        .and_then(|rest| rest.split(|c: char| c != '.' && !c.is_ascii_digit()).next())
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
fn json_on_standard_output_is_json_alone() {
    // With `--json -` the report moves to stderr, so a pipe into a JSON reader sees JSON only.
    let dir = tempfile::tempdir().unwrap();
    let eval = [
        "eval",
        "--scene",
        "room",
        "--width",
        "32",
        "--height",
        "24",
        "--samples",
        "8",
        "-o",
        "ev",
        "--json",
        "-",
    ];
    let bench = ["bench", "--tiny", "--backends", "cpu", "--json", "-"];
    for (args, key) in [(&eval[..], "mae"), (&bench[..], "records")] {
        let out = ssrao(dir.path(), args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let json: serde_json::Value =
            serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{args:?}: {e} in {stdout}"));
        assert!(!json[key].is_null(), "{key} missing in {json}");
        assert!(!out.stderr.is_empty(), "{args:?}: the report should be on stderr");
    }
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

/// The three numbers after `label` in `text` (`label DVec3(x, y, z)`, as `describe` prints).
fn point_after(text: &str, label: &str) -> [f64; 3] {
    let start = text.find(label).unwrap_or_else(|| panic!("no '{label}' in {text}")) + label.len();
    let inside = &text[start..];
    let inside = &inside[inside.find('(').unwrap() + 1..inside.find(')').unwrap()];
    let values: Vec<f64> = inside.split(',').map(|v| v.trim().parse().unwrap()).collect();
    [values[0], values[1], values[2]]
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

/// A float32 `.npy` file's shape and values (C order).
fn read_npy(path: &Path) -> (Vec<u64>, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let file = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = file.shape().to_vec();
    (shape, file.into_vec::<f32>().unwrap())
}

/// Writes `values` (listed in `order`) as an `.npy` array of `dtype` and `shape`.
fn write_npy<T: npyz::Serialize + npyz::AutoSerialize>(
    path: &Path,
    dtype: &str,
    shape: &[u64],
    order: npyz::Order,
    values: Vec<T>,
) {
    use npyz::WriterBuilder;
    let mut writer = npyz::WriteOptions::new()
        .dtype(npyz::DType::Plain(dtype.parse().unwrap()))
        .shape(shape)
        .order(order)
        .writer(std::io::BufWriter::new(std::fs::File::create(path).unwrap()))
        .begin_nd()
        .unwrap();
    writer.extend(values).unwrap();
    writer.finish().unwrap();
}

/// Writes a Portable Float Map: rows bottom to top, little-endian when `little`.
fn write_pfm(path: &Path, (w, h): (usize, usize), channels: usize, values: &[f32], little: bool) {
    let magic = if channels == 3 { "PF" } else { "Pf" };
    let mut bytes = format!("{magic}\n{w} {h}\n{}\n", if little { "-1.0" } else { "1.0" }).into_bytes();
    for y in (0..h).rev() {
        for v in &values[y * w * channels..(y + 1) * w * channels] {
            bytes.extend(if little { v.to_le_bytes() } else { v.to_be_bytes() });
        }
    }
    std::fs::write(path, bytes).unwrap();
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
