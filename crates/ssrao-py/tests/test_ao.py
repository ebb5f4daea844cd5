"""`ssrao.ao` against the command line, on every kind of array it takes, and its refusals."""

import os
import subprocess
import threading
import warnings
import time
from pathlib import Path

import numpy as np
import pytest

import ssrao

ROOT = Path(__file__).resolve().parents[3]


def ssrao_binary() -> Path:
    """The command-line tool the test command built (SSRAO_BIN, or the cargo target folder's)."""
    given = os.environ.get("SSRAO_BIN")
    if given:
        return Path(given)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "debug" / "ssrao"


def run(*args: str) -> None:
    subprocess.run([str(ssrao_binary()), *args], check=True, capture_output=True)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """Depth and normals of a built-in scene as `ssrao render --pass all` writes them, and the
    CLI's `ssrao ao` of them."""
    folder = tmp_path_factory.mktemp("cli")
    run("render", "--scene", "room", "--width", "96", "--height", "64", "--backend", "cpu",
        "--pass", "all", "-o", str(folder / "x.npy"))
    depth = np.load(folder / "x-depth.npy")
    normal = np.load(folder / "x-normal.npy")
    run("ao", "--depth", str(folder / "x-depth.npy"), "--normal", str(folder / "x-normal.npy"),
        "--fov", "45", "-o", str(folder / "cli.npy"))
    run("ao", "--depth", str(folder / "x-depth.npy"), "--fov", "45", "--preset", "high",
        "--directions", "12", "-o", str(folder / "cli-high.npy"))
    run("ao", "--depth", str(folder / "x-depth.npy"), "--normal", str(folder / "x-normal.npy"),
        "--fov", "45", "--resolution", "half", "-o", str(folder / "cli-half.npy"))
    run("ao", "--depth", str(folder / "x-depth.npy"), "--normal", str(folder / "x-normal.npy"),
        "--fov", "45", "--radius-world", "1.5", "-o", str(folder / "cli-world.npy"))
    return {
        "cli_world": np.load(folder / "cli-world.npy"),
        "cli_half": np.load(folder / "cli-half.npy"),
        "depth": depth,
        "normal": normal,
        "cli": np.load(folder / "cli.npy"),
        "cli_high": np.load(folder / "cli-high.npy"),
    }


def test_a_world_radius_lifts_the_clamp_as_on_the_command_line(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    assert ssrao.AoParams(radius_world=1.5).max_radius_px == 4096
    assert ssrao.AoParams(radius_world=1.5, max_radius_px=20).max_radius_px == 20
    world = ssrao.ao(depth, normal, fov=45.0, radius_world=1.5)
    np.testing.assert_allclose(world, rendered["cli_world"], atol=1e-6, rtol=0)
    clamped = ssrao.ao(depth, normal, fov=45.0, radius_world=1.5, max_radius_px=8)
    assert clamped.mean() > world.mean() + 0.005


def test_half_resolution_equals_the_cli_s_and_stays_close_to_full(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    half = ssrao.ao(depth, normal, fov=45.0, resolution="half")
    np.testing.assert_allclose(half, rendered["cli_half"], atol=1e-6, rtol=0)
    covered = np.isfinite(depth) & (depth > 0)
    difference = np.abs(half - rendered["cli"])[covered]
    assert 0.0 < difference.mean() < 0.03
    with pytest.raises(ValueError, match="resolution"):
        ssrao.ao(depth, normal, fov=45.0, resolution="quarter")


def test_the_python_result_equals_the_cli_s(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    assert depth.shape == (64, 96) and normal.shape == (64, 96, 3)
    # The scene has occlusion to compare: corners and boxes.
    assert rendered["cli"].min() < 0.6
    ao = ssrao.ao(depth, normal, fov=45.0)
    assert ao.dtype == np.float32 and ao.shape == depth.shape
    np.testing.assert_allclose(ao, rendered["cli"], atol=1e-6, rtol=0)
    # A preset with a knob, normals from depth.
    high = ssrao.ao(depth, fov=45.0, preset="high", directions=12)
    np.testing.assert_allclose(high, rendered["cli_high"], atol=1e-6, rtol=0)
    assert np.abs(high - ao).max() > 1e-3


def test_every_dtype_and_layout_gives_the_same_ao(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    reference = ssrao.ao(depth, normal, fov=45.0)
    same = [
        (np.asfortranarray(depth), normal),
        (depth.astype(np.float64), normal.astype(np.float64)),
        (depth, np.ascontiguousarray(np.moveaxis(normal, -1, 0))),  # channels first
        (depth[::-1][::-1], np.asfortranarray(normal)),
        (depth.tolist(), normal.tolist()),
    ]
    for d, n in same:
        np.testing.assert_allclose(ssrao.ao(d, n, fov=45.0), reference, atol=1e-6, rtol=0)
    # float16 rounds the depth: close, not equal.
    half = ssrao.ao(depth.astype(np.float16), normal, fov=45.0)
    assert np.abs(half - reference).mean() < 0.02
    # Integer depth is taken as stored (millimetres), with a scale.
    millimetres = np.where(np.isfinite(depth), np.round(depth * 1000), 0).astype(np.uint16)
    scaled = ssrao.ao(millimetres, normal, fov=45.0, depth_scale=0.001)
    assert np.abs(scaled - reference).mean() < 0.01


def test_a_batch_is_each_frame_alone(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    far = depth * 1.5
    batch = ssrao.ao(np.stack([depth, far]), np.stack([normal, normal]), fov=45.0)
    assert batch.shape == (2, 64, 96)
    np.testing.assert_array_equal(batch[0], ssrao.ao(depth, normal, fov=45.0))
    np.testing.assert_array_equal(batch[1], ssrao.ao(far, normal, fov=45.0))
    # Channels-first normals in a batch.
    first = np.stack([np.moveaxis(normal, -1, 0)] * 2)
    np.testing.assert_array_equal(ssrao.ao(np.stack([depth, far]), first, fov=45.0), batch)


def test_depth_encodings_match_linear_depth(rendered):
    depth = rendered["depth"]
    linear = ssrao.ao(depth, fov=45.0)
    near, far = 0.5, 100.0
    covered = np.isfinite(depth) & (depth > 0)
    z = np.where(covered, depth, far)
    ndc = np.where(covered, far * (z - near) / (z * (far - near)), 1.0)
    from_ndc = ssrao.ao(ndc, fov=45.0, depth_kind="ndc", near=near, far=far)
    assert np.abs(from_ndc - linear).max() < 0.02
    reversed_ndc = np.where(covered, near * (far - z) / (z * (far - near)), 0.0)
    from_reversed = ssrao.ao(reversed_ndc, fov=45.0, depth_kind="reversed-ndc", near=near, far=far)
    assert np.abs(from_reversed - linear).max() < 0.02


def test_bad_input_raises_a_clear_value_error(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    cases = [
        (lambda: ssrao.ao(depth), "give the projection"),
        (lambda: ssrao.ao(depth, fov=45.0, focal_px=300.0), "give one of fov, focal_px and ortho_half_height"),
        (lambda: ssrao.ao(depth[0], fov=45.0), "shape (height, width) or (frames, height, width)"),
        (lambda: ssrao.ao(np.zeros((0, 4)), fov=45.0), "empty"),
        (lambda: ssrao.ao(depth, normal[:-1], fov=45.0), "does not match the depth's"),
        (lambda: ssrao.ao(depth, normal[..., :2], fov=45.0), "does not match the depth's"),
        (lambda: ssrao.ao(np.full((8, 8), np.nan), fov=45.0), "no pixel has a depth in range"),
        (lambda: ssrao.ao(depth, fov=float("nan")), "fov must be in (0, 180)"),
        (lambda: ssrao.ao(depth, fov=45.0, depth_kind="ndc"), "needs near and far"),
        (lambda: ssrao.ao(depth, fov=45.0, depth_kind="meters"), "depth_kind must be one of"),
        (lambda: ssrao.ao(depth > 1, fov=45.0), "expected an array of real numbers"),
        (lambda: ssrao.ao(depth, fov=45.0, directions=0), "directions must be between 1 and 256"),
        (lambda: ssrao.ao(depth, fov=45.0, no_such_knob=1), "has no parameter 'no_such_knob'"),
        (lambda: ssrao.ao(depth, fov=45.0, preset="best"), "no preset 'best'"),
        (lambda: ssrao.ao(depth, normal, fov=45.0, normal_space="world"), "needs camera_to_world"),
        (lambda: ssrao.ao(depth, normal, fov=45.0, normal_space="world", camera_to_world=np.zeros((4, 4))),
         "singular"),
        (lambda: ssrao.ao(depth, fov=45.0, depth_denoise=40), "depth_denoise is a radius in pixels, at most 32"),
        (lambda: ssrao.ao(depth, fov=45.0, blur_depth_sigma=-1.0), "blur_depth_sigma must be"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError) as error:
            call()
        assert message in str(error.value), (message, str(error.value))


def test_nan_depth_is_background_as_on_the_command_line(rendered):
    depth = rendered["depth"].copy()
    holes = depth.copy()
    holes[:10] = np.nan
    ao = ssrao.ao(holes, fov=45.0)
    assert np.isfinite(ao).all()
    # The rows that are background read as open.
    assert (ao[:10] == 1.0).all()


def test_world_space_normals_with_the_camera_matrix(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    angle = 0.7
    rotation = np.array([[np.cos(angle), 0, np.sin(angle)], [0, 1, 0], [-np.sin(angle), 0, np.cos(angle)]])
    camera_to_world = np.eye(4)
    camera_to_world[:3, :3] = rotation
    world = normal @ rotation.T
    from_world = ssrao.ao(depth, world, fov=45.0, normal_space="world", camera_to_world=camera_to_world)
    np.testing.assert_allclose(from_world, ssrao.ao(depth, normal, fov=45.0), atol=1e-5, rtol=0)
    # The same camera written in OpenCV's axes (right, down, forward) and Mitsuba's (left, up,
    # forward): each matrix's columns are the camera's axes in its convention.
    for convention, signs in [("opencv", [1, -1, -1]), ("mitsuba", [-1, 1, -1])]:
        other = np.eye(4)
        other[:3, :3] = rotation @ np.diag(signs)
        given = ssrao.ao(depth, world, fov=45.0, normal_space="world", camera_to_world=other,
                         camera_convention=convention)
        np.testing.assert_allclose(given, from_world, atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="camera_convention"):
        ssrao.ao(depth, world, fov=45.0, normal_space="world", camera_to_world=camera_to_world,
                 camera_convention="directx")


def test_a_thousand_calls_leak_no_memory(rendered):
    depth, normal = rendered["depth"], rendered["normal"]

    def resident_kb() -> int:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        raise RuntimeError("no VmRSS")

    for _ in range(100):  # warm up the allocator and the thread pool
        ssrao.ao(depth, normal, fov=45.0)
    before = resident_kb()
    for _ in range(1000):
        ssrao.ao(depth, normal, fov=45.0)
    after = resident_kb()
    assert after <= before * 1.05, (before, after)


def test_another_python_thread_runs_while_ao_computes():
    depth = np.full((720, 1280), 5.0, np.float32)
    depth[200:500, 300:900] = 4.8
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    start = time.perf_counter()
    counter.start()
    ssrao.ao(np.stack([depth] * 4), fov=45.0, preset="high")
    end = time.perf_counter()
    done.set()
    counter.join()
    during = [t for t in ticks if start < t < end]
    # With the GIL held the counter would not tick at all during the call.
    assert len(during) >= 5, (len(during), end - start)


def test_normals_facing_away_warn_as_on_the_command_line(rendered):
    depth, normal = rendered["depth"], rendered["normal"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the scene's own normals: no warning
        ssrao.ao(depth, normal, fov=45.0)
    # The same normals with z negated, as a left-handed renderer stores them.
    flipped = normal * np.array([1.0, 1.0, -1.0], dtype=np.float32)
    with pytest.warns(UserWarning, match=r"normals face away from the camera: check normal_space"):
        ssrao.ao(depth, flipped, fov=45.0)
    with pytest.warns(UserWarning, match=r"^frame 0: .*\(and 1 more frames\)"):
        ssrao.ao(np.stack([depth, depth]), np.stack([flipped, flipped]), fov=45.0)
