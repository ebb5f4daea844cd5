//! End-to-end tests of the `ssrao` binary: `ssrao bench`: the tiny matrix and its JSON schema.

mod common;

use common::*;

#[test]
fn bench_tiny_matrix_writes_its_json_schema() {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(
        dir.path(),
        &["bench", "--tiny", "--resolutions", "full,half", "--json", "bench.json"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("bench.json")).unwrap()).unwrap();
    assert_eq!(json["schema"], "ssrao-bench/3");
    let records = json["records"].as_array().unwrap();
    let cpu: Vec<_> = records.iter().filter(|r| r["backend"] == "cpu").collect();
    let gpu: Vec<_> = records.iter().filter(|r| r["backend"] == "gpu").collect();
    assert_eq!(cpu.len(), 8, "2 scenes x 2 presets x 2 resolutions x 1 size");
    let ci = std::env::var("CI").as_deref() == Ok("true");
    if ci || !gpu.is_empty() {
        // Timestamps on lavapipe and real GPUs: one record per pass.
        assert_eq!(gpu.len(), 32, "2 scenes x 2 presets x 2 resolutions x 4 passes");
    }
    for r in records {
        for key in ["scene", "preset", "resolution", "backend", "pass"] {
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
            .find(|c| c["scene"] == g["scene"] && c["preset"] == g["preset"] && c["resolution"] == g["resolution"])
            .unwrap();
        assert_eq!(g["taps_per_pixel"], twin["taps_per_pixel"]);
    }
    // Half resolution marches a quarter of the pixels, each half as far.
    for half in cpu.iter().filter(|r| r["resolution"] == "half") {
        let full = cpu
            .iter()
            .find(|c| c["scene"] == half["scene"] && c["preset"] == half["preset"] && c["resolution"] == "full")
            .unwrap();
        let ratio = half["taps_per_pixel"].as_f64().unwrap() / full["taps_per_pixel"].as_f64().unwrap();
        assert!(ratio < 0.3, "{half} against {full}");
    }
    let out = ssrao(dir.path(), &["bench", "--sizes", "12x", "--repeats", "1"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("WIDTHxHEIGHT"));
    let out = ssrao(dir.path(), &["bench", "--tiny", "--resolutions", "quarter"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("not full or half"));
}
