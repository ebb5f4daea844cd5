//! What the end-to-end tests of the `ssrao` binary share: running it, the committed and shared
//! data, golden images, and reading and writing the buffer formats. Each test crate uses some.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// `ssrao -v` with `args` in `dir`: the full report, which the tests read.
pub fn ssrao(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ssrao"))
        .arg("-v")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run ssrao")
}

pub fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    v
}

pub fn assert_clean_failure(args: &[&str], needle: &str) {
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

pub fn data(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

/// `ssrao` with `args`, which must succeed.
pub fn ssrao_ok(dir: &Path, args: &[&str]) -> Output {
    let out = ssrao(dir, args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The largest absolute difference of two images' values.
pub fn largest_difference(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Writes an OpenEXR file of 32-bit float channels.
pub fn write_exr(path: &Path, size: (usize, usize), channels: Vec<(&str, Vec<f32>)>) {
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
pub fn read_exr(path: &Path) -> (usize, usize, Vec<f32>) {
    let image = exr::prelude::read_first_flat_layer_from_file(path).unwrap();
    let layer = &image.layer_data;
    let samples = layer.channel_data.list[0].sample_data.values_as_f32().collect();
    (layer.size.width(), layer.size.height(), samples)
}

/// A float32 `.npy` file's shape and values (C order).
pub fn read_npy(path: &Path) -> (Vec<u64>, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let file = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = file.shape().to_vec();
    (shape, file.into_vec::<f32>().unwrap())
}

/// Writes `values` (listed in `order`) as an `.npy` array of `dtype` and `shape`.
pub fn write_npy<T: npyz::Serialize + npyz::AutoSerialize>(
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
pub fn write_pfm(path: &Path, (w, h): (usize, usize), channels: usize, values: &[f32], little: bool) {
    let magic = if channels == 3 { "PF" } else { "Pf" };
    let mut bytes = format!("{magic}\n{w} {h}\n{}\n", if little { "-1.0" } else { "1.0" }).into_bytes();
    for y in (0..h).rev() {
        for v in &values[y * w * channels..(y + 1) * w * channels] {
            bytes.extend(if little { v.to_le_bytes() } else { v.to_be_bytes() });
        }
    }
    std::fs::write(path, bytes).unwrap();
}

/// The three numbers after `label` in `text` (`label x,y,z`, as `describe` prints).
pub fn point_after(text: &str, label: &str) -> [f64; 3] {
    let start = text.find(label).unwrap_or_else(|| panic!("no '{label}' in {text}")) + label.len();
    let inside = text[start..].split_whitespace().next().unwrap();
    let values: Vec<f64> = inside.split(',').map(|v| v.trim().parse().unwrap()).collect();
    [values[0], values[1], values[2]]
}

/// Renders the AO pass of the default scene with `preset` and compares it with the committed
/// golden image `name`. Set SSRAO_BLESS=1 to regenerate after an intended change (and look at it).
pub fn check_golden(preset: &str, name: &str) {
    check_golden_on(preset, name, "cpu");
}

pub fn check_golden_on(preset: &str, name: &str, backend: &str) {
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

/// Crambin in `--style qutemol` at 320x240 on `backend`, compared with the committed golden
/// `crambin-qutemol-320x240.png` (rendered on the CPU; SSRAO_BLESS=1 rewrites it there). The
/// GPU's impostors may put an edge pixel's line a pixel off, so the check is on 98% of the
/// channels and the mean. False where the GPU backend has no adapter outside CI.
pub fn check_qutemol_golden(backend: &str) -> bool {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/crambin-qutemol-320x240.png");
    let dir = tempfile::tempdir().unwrap();
    let crambin = data("molecules/1ejg_crambin.pdb");
    let args = [
        "render",
        &crambin,
        "--backend",
        backend,
        "--width",
        "320",
        "--height",
        "240",
        "--style",
        "qutemol",
        "-o",
        "q.png",
    ];
    let out = ssrao(dir.path(), &args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if backend == "gpu" && stderr.contains("no GPU adapter") && std::env::var("CI").as_deref() != Ok("true") {
        eprintln!("skipping: {stderr}");
        return false;
    }
    assert!(out.status.success(), "{stderr}");
    let rendered = dir.path().join("q.png");
    if std::env::var_os("SSRAO_BLESS").is_some() && backend == "cpu" {
        std::fs::copy(&rendered, &golden).unwrap();
    }
    let a = image::open(&rendered).unwrap().to_rgb8();
    let b = image::open(&golden).expect("golden image present").to_rgb8();
    assert_eq!(a.dimensions(), b.dimensions());
    let diffs: Vec<i32> = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&p, &q)| (p as i32 - q as i32).abs())
        .collect();
    let within = diffs.iter().filter(|&&d| d <= 8).count() as f64 / diffs.len() as f64;
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    assert!(
        within >= 0.98 && mean < 2.0,
        "{backend}: {:.2}% of channels within 8/255, mean {mean:.2}",
        within * 100.0
    );
    true
}
