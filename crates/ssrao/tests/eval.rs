//! End-to-end tests of the `ssrao` binary: `ssrao reference` and `ssrao eval`: the truth, the
//! metrics against it, the sweep, JSON output.

mod common;

use common::*;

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
