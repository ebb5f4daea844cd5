//! `ssrao view` under a virtual X display (Xvfb) on the software Vulkan driver: the test hook
//! renders a few frames, saves what the window shows, and that must match the headless render of
//! the same camera.

use std::path::Path;
use std::process::{Child, Command, Output};

fn ci() -> bool {
    std::env::var("CI").as_deref() == Ok("true")
}

/// A private X display for the test (killed on drop).
struct Display {
    name: String,
    server: Option<Child>,
}

impl Drop for Display {
    fn drop(&mut self) {
        if let Some(server) = &mut self.server {
            let _ = server.kill();
            let _ = server.wait();
        }
    }
}

/// Starts Xvfb on a display number it picks itself (`-displayfd`): a fixed number can collide
/// with a stale lock or socket left by an earlier run, and the test would then talk to nothing.
fn display() -> Option<Display> {
    let server = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn();
    match server {
        Ok(mut server) => {
            use std::io::BufRead;
            let mut line = String::new();
            let stdout = server.stdout.take().expect("piped stdout");
            let read = std::io::BufReader::new(stdout).read_line(&mut line);
            let number = line.trim();
            assert!(
                read.is_ok() && !number.is_empty() && number.chars().all(|c| c.is_ascii_digit()),
                "Xvfb did not report a display number: {line:?}"
            );
            Some(Display {
                name: format!(":{number}"),
                server: Some(server),
            })
        }
        Err(e) => {
            assert!(!ci(), "CI=true but Xvfb cannot start: {e}");
            eprintln!("skipping: Xvfb not available ({e})");
            None
        }
    }
}

fn ssrao(dir: &Path, display: Option<&str>, args: &[&str]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_ssrao"));
    command
        .current_dir(dir)
        .arg("-v")
        .args(args)
        .env_remove("WAYLAND_DISPLAY");
    match display {
        Some(d) => command.env("DISPLAY", d),
        None => command.env_remove("DISPLAY"),
    };
    command.output().unwrap()
}

/// `ssrao view --scene default --width 320 --height 240 --frames 3` with `extra` arguments, on
/// `display`; `false` when it could not run for want of an adapter outside CI (the caller skips).
fn run_default_view(dir: &Path, display: &Display, extra: &[&str]) -> bool {
    // Full-resolution AO, as the headless render computes it, whatever the adapter.
    let mut args = vec![
        "view",
        "--scene",
        "default",
        "--width",
        "320",
        "--height",
        "240",
        "--frames",
        "3",
        "--resolution",
        "full",
    ];
    args.extend_from_slice(extra);
    run_view(dir, display, &args)
}

/// `ssrao` with `args` on `display`; `false` when it could not run for want of an adapter
/// outside CI (the caller skips).
fn run_view(dir: &Path, display: &Display, args: &[&str]) -> bool {
    let view = ssrao(dir, Some(&display.name), args);
    let stderr = String::from_utf8_lossy(&view.stderr);
    if !view.status.success() && stderr.contains("no GPU adapter") && !ci() {
        eprintln!("skipping: {stderr}");
        return false;
    }
    assert!(view.status.success(), "{stderr}");
    true
}

/// `ssrao render --backend gpu` at `width` x `height` with `extra` arguments: the headless
/// image a viewer screenshot is compared with.
fn headless_render(dir: &Path, width: u32, height: u32, extra: &[&str]) -> image::DynamicImage {
    let (w, h) = (width.to_string(), height.to_string());
    let mut args = vec![
        "render",
        "--backend",
        "gpu",
        "--width",
        &w,
        "--height",
        &h,
        "-o",
        "headless.png",
    ];
    args.extend_from_slice(extra);
    let render = ssrao(dir, None, &args);
    assert!(render.status.success(), "{}", String::from_utf8_lossy(&render.stderr));
    image::open(dir.join("headless.png")).unwrap()
}

#[test]
fn viewer_screenshot_matches_the_headless_render() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    if !run_default_view(
        dir.path(),
        &display,
        &["--screenshot", "shot.png", "--window-screenshot", "window.png"],
    ) {
        return;
    }
    let shot = image::open(dir.path().join("shot.png")).unwrap().to_rgb8();
    let (width, height) = shot.dimensions();
    let reference = headless_render(dir.path(), width, height, &[]).to_rgb8();
    let diffs: Vec<i32> = shot
        .as_raw()
        .iter()
        .zip(reference.as_raw())
        .map(|(&a, &b)| (a as i32 - b as i32).abs())
        .collect();
    let within = diffs.iter().filter(|&&d| d <= 2).count() as f64 / diffs.len() as f64;
    let mean = diffs.iter().sum::<i32>() as f64 / diffs.len() as f64;
    assert!(
        within >= 0.99 && mean < 0.5,
        "{:.2}% within 2/255, mean {mean:.3}",
        within * 100.0
    );
    let darker = shot.as_raw().iter().filter(|&&v| v < 200).count();
    assert!(darker > 1000, "the screenshot shows the scene");
    // The whole window (panel included) was captured too, at the same size.
    let window = image::open(dir.path().join("window.png")).unwrap();
    assert_eq!((window.width(), window.height()), (width, height));
}

/// The shown panel docks at the left: the 3D view is the rest of the window, and the window
/// shows the rendered frame there, column for column.
#[test]
fn docked_panel_leaves_the_view_to_its_right() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "view",
        "--scene",
        "default",
        "--width",
        "720",
        "--height",
        "240",
        "--render-scale",
        "1",
        "--resolution",
        "full",
        "--panel",
        "shown",
        "--frames",
        "3",
        "--screenshot",
        "shot.png",
        "--window-screenshot",
        "window.png",
    ];
    if !run_view(dir.path(), &display, &args) {
        return;
    }
    let shot = image::open(dir.path().join("shot.png")).unwrap().to_rgb8();
    let window = image::open(dir.path().join("window.png")).unwrap().to_rgb8();
    assert_eq!(window.dimensions(), (720, 240));
    let (width, height) = shot.dimensions();
    assert_eq!(height, 240);
    assert!(
        width > 200 && width < 600,
        "the panel takes {} of 720 columns",
        720 - width
    );
    let view_left = 720 - width;
    // A few columns from the panel's edge on (its resize handle may draw over the first).
    let (mut within, mut total) = (0usize, 0usize);
    for y in 0..height {
        for x in 4..width {
            let (a, b) = (shot.get_pixel(x, y), window.get_pixel(view_left + x, y));
            total += 1;
            within += usize::from((0..3).all(|c| (a[c] as i32 - b[c] as i32).abs() <= 2));
        }
    }
    assert!(within as f64 >= 0.99 * total as f64, "{within} of {total} pixels match");
    let darker = shot.as_raw().iter().filter(|&&v| v < 200).count();
    assert!(darker > 1000, "the screenshot shows the scene");
}

/// `--render-scale 0.5`: the frame is rendered at half the view's size (as `ssrao render` renders
/// that size) and scaled up bilinearly to fill the window.
#[test]
fn a_half_scale_frame_fills_the_view() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    if !run_default_view(
        dir.path(),
        &display,
        &["--render-scale", "0.5", "--window-screenshot", "window.png"],
    ) {
        return;
    }
    let window = image::open(dir.path().join("window.png")).unwrap().to_rgb8();
    assert_eq!(window.dimensions(), (320, 240));
    let reference = headless_render(dir.path(), 160, 120, &[]).to_rgb8();
    // Window pixel x lies at frame position x / 2 - 1/4: 1/4 of the texel before, 3/4 of its
    // own (even x), or 3/4 of its own and 1/4 of the next (odd x).
    let taps = |x: u32| {
        if x.is_multiple_of(2) {
            [(x / 2 - 1, 0.25), (x / 2, 0.75)]
        } else {
            [(x / 2, 0.75), (x / 2 + 1, 0.25)]
        }
    };
    let (mut within, mut total) = (0usize, 0usize);
    // Inside a one-pixel border (beyond it the window blends in the guard band's pixels).
    for y in 2..238 {
        // The panel's button covers the top-left corner.
        for x in (if y < 40 { 120 } else { 2 })..318 {
            let expected = |c: usize| -> f64 {
                let mut value = 0.0;
                for (ty, wy) in taps(y) {
                    for (tx, wx) in taps(x) {
                        value += wx * wy * reference.get_pixel(tx, ty)[c] as f64;
                    }
                }
                value
            };
            let got = window.get_pixel(x, y);
            total += 1;
            within += usize::from((0..3).all(|c| (got[c] as f64 - expected(c)).abs() <= 2.5));
        }
    }
    assert!(within as f64 >= 0.99 * total as f64, "{within} of {total} pixels match");
}

/// `view --eye --target --up --fov` opens on the camera `render` takes from the same flags.
#[test]
fn the_viewer_opens_on_the_camera_render_is_given() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    let camera = [
        "--eye", "3,-1.5,7", "--target", "0,1.2,0", "--up", "0.1,1,0", "--fov", "38",
    ];
    if !run_default_view(
        dir.path(),
        &display,
        &[&["--screenshot", "shot.png"][..], &camera[..]].concat(),
    ) {
        return;
    }
    let shot = image::open(dir.path().join("shot.png")).unwrap().to_rgb8();
    let (width, height) = shot.dimensions();
    let reference = headless_render(dir.path(), width, height, &camera).to_rgb8();
    let framed = headless_render(dir.path(), width, height, &[]).to_rgb8();
    let within = |other: &image::RgbImage| {
        shot.as_raw()
            .iter()
            .zip(other.as_raw())
            .filter(|(&a, &b)| (a as i32 - b as i32).abs() <= 2)
            .count() as f64
            / shot.as_raw().len() as f64
    };
    assert!(within(&reference) >= 0.99, "{} of the pixels match", within(&reference));
    assert!(
        within(&framed) < 0.9,
        "the default framing matches as well: {}",
        within(&framed)
    );
    // A camera that cannot be made is the run's failure, named.
    let view = ssrao(
        dir.path(),
        Some(&display.name),
        &[
            "view", "--scene", "default", "--frames", "2", "--eye", "0,1.15,0", "--target", "0,1.15,0",
        ],
    );
    let stderr = String::from_utf8_lossy(&view.stderr);
    if !stderr.contains("no GPU adapter") || ci() {
        assert!(!view.status.success() && stderr.contains("--eye"), "{stderr}");
    }
}

/// On a software adapter (lavapipe in CI) the viewer says so and runs half-resolution AO; its
/// screenshot is then `render --resolution half`'s image.
#[test]
fn a_software_adapter_gets_half_resolution_ao() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "view",
        "--scene",
        "default",
        "--width",
        "320",
        "--height",
        "240",
        "--render-scale",
        "1",
        "--frames",
        "3",
        "--screenshot",
        "shot.png",
    ];
    let view = ssrao(dir.path(), Some(&display.name), &args);
    let stderr = String::from_utf8_lossy(&view.stderr);
    if !view.status.success() && stderr.contains("no GPU adapter") && !ci() {
        eprintln!("skipping: {stderr}");
        return;
    }
    assert!(view.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&view.stdout);
    let half = stdout.contains("is a software adapter: half-resolution AO");
    // CI has lavapipe alone.
    assert!(half || !ci(), "{stdout}");
    let shot = image::open(dir.path().join("shot.png")).unwrap().to_rgb8();
    let (width, height) = shot.dimensions();
    let resolution = if half { "half" } else { "full" };
    let reference = headless_render(dir.path(), width, height, &["--resolution", resolution]).to_rgb8();
    let within = shot
        .as_raw()
        .iter()
        .zip(reference.as_raw())
        .filter(|(&a, &b)| (a as i32 - b as i32).abs() <= 2)
        .count();
    assert!(
        within as f64 >= 0.99 * shot.as_raw().len() as f64,
        "{within} of {} match",
        shot.as_raw().len()
    );
}

#[test]
fn viewer_without_a_display_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let out = ssrao(dir.path(), None, &["view", "--frames", "1"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("needs a display"), "{stderr}");
    // Set but empty is no display either.
    let out = ssrao(dir.path(), Some(""), &["view", "--frames", "1"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("needs a display"), "{stderr}");
}

#[test]
fn viewer_reports_a_broken_file_and_exits() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("broken.pdb"), "ATOM  garbage\n").unwrap();
    let out = ssrao(
        dir.path(),
        Some(&display.name),
        &["view", "broken.pdb", "--frames", "2"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    if stderr.contains("no GPU adapter") && !ci() {
        return;
    }
    assert!(
        !out.status.success(),
        "a file that cannot be read fails the --frames run"
    );
    assert!(stderr.contains("broken.pdb"), "{stderr}");
}

/// Each buffer the viewer can show is what `ssrao render --pass` writes for the same camera.
#[test]
fn viewer_buffers_match_the_headless_passes() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    for (show, pass) in [("ao", "ao"), ("depth", "depth"), ("normal", "normal")] {
        let shot = format!("{show}-view.png");
        let view = ssrao(
            dir.path(),
            Some(&display.name),
            &[
                "view",
                "--scene",
                "room",
                "--width",
                "200",
                "--height",
                "150",
                "--frames",
                "2",
                "--resolution",
                "full",
                "--show",
                show,
                "--screenshot",
                &shot,
            ],
        );
        let stderr = String::from_utf8_lossy(&view.stderr);
        if !view.status.success() && stderr.contains("no GPU adapter") && !ci() {
            return;
        }
        assert!(view.status.success(), "{stderr}");
        let a = image::open(dir.path().join(&shot)).unwrap().to_rgb8();
        let (w, h) = (a.width().to_string(), a.height().to_string());
        let headless = format!("{show}-render.png");
        let render = ssrao(
            dir.path(),
            None,
            &[
                "render",
                "--scene",
                "room",
                "--backend",
                "gpu",
                "--width",
                &w,
                "--height",
                &h,
                "--pass",
                pass,
                "-o",
                &headless,
            ],
        );
        assert!(render.status.success(), "{}", String::from_utf8_lossy(&render.stderr));
        let b = image::open(dir.path().join(&headless)).unwrap().to_rgb8();
        let far = a
            .as_raw()
            .iter()
            .zip(b.as_raw())
            .filter(|(x, y)| (**x as i32 - **y as i32).abs() > 2)
            .count();
        assert!(
            (far as f64) < 0.01 * a.as_raw().len() as f64,
            "{show}: {far} channels differ"
        );
    }
}

/// The AO view shows the background mid-grey (AO is white in the open, and the object's edge
/// would vanish against a white background); its screenshot keeps the AO values, 1 off the
/// object, as `render --pass ao` writes them.
#[test]
fn the_ao_view_shows_the_background_grey() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "--show",
        "ao",
        "--render-scale",
        "1",
        "--screenshot",
        "shot.png",
        "--window-screenshot",
        "window.png",
    ];
    if !run_default_view(dir.path(), &display, &args) {
        return;
    }
    let shot = image::open(dir.path().join("shot.png")).unwrap().to_luma8();
    let window = image::open(dir.path().join("window.png")).unwrap().to_rgb8();
    // At 320 x 240 the panel starts hidden: the window is the 3D view.
    assert_eq!(window.dimensions(), shot.dimensions());
    let (w, h) = shot.dimensions();
    // The default scene leaves the frame's corners empty.
    for (x, y) in [(0, 0), (w - 1, 0), (0, h - 1), (w - 1, h - 1)] {
        assert_eq!(shot.get_pixel(x, y)[0], 255, "({x}, {y}) of the screenshot");
        let shown = window.get_pixel(x, y).0;
        assert!(
            shown.iter().all(|&v| (v as i32 - 128).abs() <= 1),
            "({x}, {y}) of the window: {shown:?}"
        );
    }
    // On the object the window shows the AO itself.
    let covered = shot.pixels().filter(|p| p[0] < 250).count();
    let same = shot
        .pixels()
        .zip(window.pixels())
        .filter(|(a, b)| a[0] < 250 && (a[0] as i32 - b[0] as i32).abs() <= 2)
        .count();
    assert!(covered > 1000 && same * 100 >= covered * 99, "{same} of {covered}");
}

/// A screenshot at twice the window's size keeps the window's look: box-filtered back to the
/// window's size, its AO matches `render --supersample 2` of the same camera (with a clamp that
/// binds, so that the scaling of pixel lengths is what is tested).
#[test]
fn scaled_screenshot_keeps_the_windows_look() {
    let Some(display) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    if !run_default_view(
        dir.path(),
        &display,
        &[
            "--show",
            "ao",
            "--screenshot",
            "shot.png",
            "--screenshot-scale",
            "2",
            "--max-radius-px",
            "6",
        ],
    ) {
        return;
    }
    let shot = image::open(dir.path().join("shot.png")).unwrap().to_luma8();
    let (width, height) = (shot.width() / 2, shot.height() / 2);
    assert!(width >= 200 && height >= 150, "{width}x{height}");
    let extra = ["--pass", "ao", "--supersample", "2", "--max-radius-px", "6"];
    let reference = headless_render(dir.path(), width, height, &extra).to_luma8();
    let (mut beyond_rounding, mut sum, mut occluded) = (0usize, 0.0f64, 0usize);
    for y in 0..height {
        for x in 0..width {
            let block: f64 = (0..4)
                .map(|k| shot.get_pixel(2 * x + k % 2, 2 * y + k / 2)[0] as f64)
                .sum::<f64>()
                / 4.0;
            let expected = reference.get_pixel(x, y)[0] as f64;
            beyond_rounding += ((block - expected).abs() > 2.0) as usize;
            sum += (block - expected).abs();
            occluded += (expected < 200.0) as usize;
        }
    }
    let mean = sum / (width * height) as f64;
    assert!(occluded > 100, "the AO shows occlusion ({occluded} dark pixels)");
    // 8-bit rounding before (screenshot) and after (render) the average: within 1 level, but
    // for a sample exactly on a silhouette, which the orbit's eye (from its angles, rounded)
    // may put on the other side: at most one pixel in 5,000.
    assert!(
        mean < 0.3 && beyond_rounding * 5000 <= (width * height) as usize,
        "mean {mean:.3}, {beyond_rounding} pixels beyond rounding"
    );
}
