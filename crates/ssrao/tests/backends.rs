//! End-to-end tests of the `ssrao` binary: Where the passes run: the GPU against the CPU golden
//! images, and `--backend auto` with a software adapter and with none.

mod common;

use common::*;
use std::process::Command;

/// The GPU backend (rasterised / impostor G-buffer, WGSL kernel, blur) reproduces the CPU
/// reference's golden images through the same command line.
#[test]
fn gpu_backend_matches_the_cpu_golden_images() {
    check_golden_on("seed", "default-ao-240x160.png", "gpu");
    check_golden_on("default", "default-preset-ao-240x160.png", "gpu");
}

/// The figure style's outlines and flat shading on the GPU (the WGSL composite) match the CPU's
/// golden image of crambin.
#[test]
fn gpu_backend_matches_the_cpu_golden_of_the_qutemol_style() {
    check_qutemol_golden("gpu");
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
                "-v",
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
    // The refusal says what to do next.
    assert!(
        error.contains("mesa-vulkan-drivers") && error.contains("--backend cpu"),
        "{error}"
    );
    assert!(!dir.path().join("out.png").exists(), "no output after a failure");
}
