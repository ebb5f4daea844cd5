//! Outputs never destroy anything but earlier outputs: an output path that names an input, a
//! symbolic link, a FIFO, a device or a directory is refused before any work, and what was there
//! stays as it was.

mod common;

use common::{ssrao, write_npy};
use std::path::Path;

/// Runs `args` in `dir`; it must fail with one error line that mentions `needle`, without a panic.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let out = ssrao(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} should fail");
    assert!(
        stderr.contains(needle),
        "{args:?}: stderr '{stderr}' should mention '{needle}'"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.lines().filter(|l| l.starts_with("error")).count(), 1, "{stderr}");
}

/// The names in `dir` that are not in `expected` (temporary files left behind, say).
fn extra_files(dir: &Path, expected: &[&str]) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| !expected.contains(&name.as_str()))
        .collect()
}

fn small_depth(dir: &Path, name: &str) -> Vec<u8> {
    let (w, h) = (24u64, 16u64);
    let depth: Vec<f32> = (0..w * h).map(|i| 2.0 + (i % w) as f32 * 0.01).collect();
    write_npy(&dir.join(name), "<f4", &[h, w], npyz::Order::C, depth);
    std::fs::read(dir.join(name)).unwrap()
}

#[test]
fn an_output_that_names_the_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let before = small_depth(dir.path(), "d.npy");
    refused(
        dir.path(),
        &["ao", "--depth", "d.npy", "--fov", "45", "-o", "d.npy"],
        "is the input d.npy",
    );
    // Another spelling of the same file, and a hard link to it.
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    refused(
        dir.path(),
        &["ao", "--depth", "d.npy", "--fov", "45", "-o", "./sub/../d.npy"],
        "is the input",
    );
    std::fs::hard_link(dir.path().join("d.npy"), dir.path().join("linked.npy")).unwrap();
    refused(
        dir.path(),
        &["ao", "--depth", "d.npy", "--fov", "45", "-o", "linked.npy"],
        "is the input",
    );
    assert_eq!(std::fs::read(dir.path().join("d.npy")).unwrap(), before);
    assert_eq!(
        extra_files(dir.path(), &["d.npy", "linked.npy", "sub"]),
        Vec::<String>::new()
    );
    // The normal image is an input too.
    small_depth(dir.path(), "n.npy");
    refused(
        dir.path(),
        &[
            "ao", "--depth", "d.npy", "--normal", "n.npy", "--fov", "45", "-o", "n.npy",
        ],
        "is the input n.npy",
    );
}

#[test]
fn a_pass_of_render_all_that_names_the_input_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("x-ao.png");
    std::fs::write(&input, b"not really a picture").unwrap();
    refused(
        dir.path(),
        &["render", "x-ao.png", "--pass", "all", "--backend", "cpu", "-o", "x.png"],
        "is the input x-ao.png",
    );
    assert_eq!(std::fs::read(&input).unwrap(), b"not really a picture");
    assert_eq!(extra_files(dir.path(), &["x-ao.png"]), Vec::<String>::new());
}

#[test]
fn eval_outputs_that_name_its_input_or_each_other_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.json"), b"{}").unwrap();
    refused(
        dir.path(),
        &[
            "eval",
            "--width",
            "16",
            "--height",
            "12",
            "--json",
            "e-side.png",
            "-o",
            "e",
        ],
        "twice",
    );
    refused(
        dir.path(),
        &["eval", "m.json", "--width", "16", "--height", "12", "--json", "m.json"],
        "is the input m.json",
    );
    assert_eq!(std::fs::read(dir.path().join("m.json")).unwrap(), b"{}");
}

#[cfg(unix)]
#[test]
fn a_symbolic_link_a_fifo_or_a_directory_is_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path();
    std::fs::write(path.join("target.png"), b"kept").unwrap();
    std::os::unix::fs::symlink("target.png", path.join("link.png")).unwrap();
    let render = |output: &str| {
        vec![
            "render",
            "--backend",
            "cpu",
            "--width",
            "16",
            "--height",
            "12",
            "--pass",
            "ao",
            "-o",
            output,
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>()
    };
    let args = render("link.png");
    refused(
        path,
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        "a symbolic link",
    );
    assert!(std::fs::symlink_metadata(path.join("link.png"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(path.join("target.png")).unwrap(), b"kept");

    let status = std::process::Command::new("mkfifo")
        .arg(path.join("pipe.png"))
        .status()
        .unwrap();
    assert!(status.success());
    let args = render("pipe.png");
    refused(path, &args.iter().map(String::as_str).collect::<Vec<_>>(), "a FIFO");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(path.join("pipe.png"))
        .unwrap()
        .file_type()
        .is_fifo());

    std::fs::create_dir(path.join("folder")).unwrap();
    let args = render("folder");
    refused(
        path,
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        "a directory",
    );
    assert!(path.join("folder").is_dir());

    if Path::new("/dev/null").exists() {
        let args = render("/dev/null");
        refused(path, &args.iter().map(String::as_str).collect::<Vec<_>>(), "a device");
    }
    assert_eq!(
        extra_files(path, &["target.png", "link.png", "pipe.png", "folder"]),
        Vec::<String>::new()
    );
}

#[test]
fn an_earlier_output_is_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "render",
        "--backend",
        "cpu",
        "--width",
        "16",
        "--height",
        "12",
        "--pass",
        "all",
        "-o",
        "r.png",
    ];
    common::ssrao_ok(dir.path(), &args);
    std::fs::write(dir.path().join("r-ao.png"), b"stale").unwrap();
    common::ssrao_ok(dir.path(), &args);
    assert_ne!(std::fs::read(dir.path().join("r-ao.png")).unwrap(), b"stale");
    let mut names = extra_files(dir.path(), &[]);
    names.sort();
    assert_eq!(names, ["r-ao.png", "r-depth.png", "r-normal.png", "r-shaded.png"]);
}
