//! Command-line values: out of range refused with their real cause, and honoured where given.

mod common;

use common::{assert_clean_failure, read_npy, ssrao_ok};

#[test]
fn reference_sample_counts_past_the_limit_are_refused() {
    // 4294836608 rays once rounded up to 65536 x 65536 strata, which wrapped to 0 in u32: NaN.
    assert_clean_failure(
        &["reference", "--width", "8", "--height", "8", "--samples", "4294836608"],
        "--samples",
    );
    assert_clean_failure(
        &["eval", "--width", "8", "--height", "8", "--samples", "0"],
        "--samples",
    );
    assert_clean_failure(
        &["reference", "--width", "8", "--height", "8", "--samples", "65537"],
        "65536",
    );
}

#[test]
fn a_reference_radius_larger_than_the_scene_still_sees_it() {
    // Rays once left the surface by 1e-4 of the radius: 100 units for 1e6, outside the room.
    let dir = tempfile::tempdir().unwrap();
    let accessibility = |radius: &str| {
        let name = format!("r{radius}.npy");
        ssrao_ok(
            dir.path(),
            &[
                "reference",
                "--scene",
                "room",
                "--width",
                "16",
                "--height",
                "12",
                "--samples",
                "16",
                "--radius-world",
                radius,
                "-o",
                &name,
            ],
        );
        let (_, values) = read_npy(&dir.path().join(&name));
        values.iter().sum::<f32>() / values.len() as f32
    };
    // The room is closed: within a radius that spans it every ray hits a wall.
    let spanning = accessibility("100");
    assert!(spanning < 0.01, "mean accessibility {spanning}");
    let huge = accessibility("1e6");
    assert!((huge - spanning).abs() < 0.01, "1e6: {huge}, 100: {spanning}");
}

#[test]
fn eye_and_target_far_outside_the_scene_are_refused_for_what_they_are() {
    for eye in ["1e300,0,0", "1e30,0,0", "0,0,1e7"] {
        assert_clean_failure(
            &[
                "render",
                "--backend",
                "cpu",
                "--width",
                "8",
                "--height",
                "8",
                "--eye",
                eye,
            ],
            "cannot resolve the scene",
        );
    }
    assert_clean_failure(
        &[
            "render",
            "--backend",
            "cpu",
            "--width",
            "8",
            "--height",
            "8",
            "--target",
            "-1e9,0,0",
        ],
        "--target",
    );
}

/// The camera's up vector that `ssrao render` reports (`... up x,y,z near ...`).
fn reported_up(stdout: &str) -> [f32; 3] {
    let line = stdout
        .lines()
        .find(|line| line.contains("camera eye"))
        .expect("camera line");
    let vector = line.split(" up ").nth(1).unwrap().split(' ').next().unwrap();
    let values: Vec<f32> = vector.split(',').map(|v| v.trim().parse().unwrap()).collect();
    [values[0], values[1], values[2]]
}

#[test]
fn up_is_honoured_with_the_scene_s_own_eye() {
    let dir = tempfile::tempdir().unwrap();
    let render = |extra: &[&str]| {
        let mut args = vec![
            "render",
            "--backend",
            "cpu",
            "--width",
            "16",
            "--height",
            "12",
            "--pass",
            "depth",
        ];
        args.extend_from_slice(extra);
        let out = ssrao_ok(dir.path(), &args);
        reported_up(&String::from_utf8_lossy(&out.stdout))
    };
    let own = render(&["-o", "a.png"]);
    assert!(own[1] > 0.9, "the built-in scene's own up is +y: {own:?}");
    let turned = render(&["--up", "1,0,0", "-o", "b.png"]);
    assert!(turned[0] > 0.9, "--up 1,0,0 gave {turned:?}");
    assert_ne!(
        std::fs::read(dir.path().join("a.png")).unwrap(),
        std::fs::read(dir.path().join("b.png")).unwrap()
    );
    // With a --target and the scene's own eye too.
    let targeted = render(&["--up", "1,0,0", "--target", "0,1,0", "-o", "c.png"]);
    assert!(targeted[0] > 0.9, "--up 1,0,0 --target 0,1,0 gave {targeted:?}");
}
