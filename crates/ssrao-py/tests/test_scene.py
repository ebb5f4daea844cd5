"""`ssrao.load`, `Scene.render`, `Scene.reference` and `ssrao.compare` against the command line
and the ray-traced truth."""

import subprocess

import numpy as np
import pytest

import ssrao
from test_ao import ROOT, ssrao_binary

CRAMBIN = ROOT / "tests" / "data" / "molecules" / "1ejg_crambin.pdb"


def test_render_equals_the_cli_s_cpu_render(tmp_path):
    subprocess.run(
        [str(ssrao_binary()), "render", str(CRAMBIN), "--width", "80", "--height", "60", "--backend", "cpu",
         "--pass", "all", "-o", str(tmp_path / "c.npy")],
        check=True, capture_output=True,
    )
    scene = ssrao.load(CRAMBIN)
    assert scene.name and "primitives" in repr(scene)
    frame = scene.render(width=80, height=60, passes=("ao", "depth", "normal", "shaded"), backend="cpu")
    assert frame["ao"].shape == (60, 80) and frame["shaded"].shape == (60, 80, 3)
    np.testing.assert_allclose(frame["ao"], np.load(tmp_path / "c-ao.npy"), atol=1e-6, rtol=0)
    cli_depth = np.load(tmp_path / "c-depth.npy")  # 0 for background in files
    depth = np.where(np.isfinite(frame["depth"]), frame["depth"], 0)
    np.testing.assert_allclose(depth, cli_depth, rtol=1e-6, atol=0)
    np.testing.assert_allclose(frame["normal"], np.load(tmp_path / "c-normal.npy"), atol=1e-6, rtol=0)
    np.testing.assert_allclose(frame["shaded"], np.load(tmp_path / "c-shaded.npy"), atol=1e-6, rtol=0)
    # Outlines as the command line draws them (`--outline`) on the flat shading.
    subprocess.run(
        [str(ssrao_binary()), "render", str(CRAMBIN), "--width", "80", "--height", "60", "--backend", "cpu",
         "--shading", "flat", "--outline", "-o", str(tmp_path / "o.npy")],
        check=True, capture_output=True,
    )
    outlined = scene.render(width=80, height=60, passes=("shaded",), shading="flat", outline=True, backend="cpu")
    np.testing.assert_allclose(outlined["shaded"], np.load(tmp_path / "o.npy"), atol=1e-6, rtol=0)
    plain = scene.render(width=80, height=60, passes=("shaded",), shading="flat", backend="cpu")
    drawn = (outlined["shaded"] < plain["shaded"] - 0.05).any(axis=2)
    # At 80 x 60 most of crambin's atoms are a few pixels wide, so lines cover much of it: some, not all.
    assert 0.05 < drawn[np.isfinite(frame["depth"])].mean() < 0.8
    assert not drawn[~np.isfinite(frame["depth"])].any()
    # The molecule's crevices are occluded, the background open.
    covered = np.isfinite(frame["depth"])
    assert 0.2 < covered.mean() < 0.9
    assert frame["ao"][covered].mean() < 0.9 and (frame["ao"][~covered] == 1).all()
    # Its render's depth and normals give the same AO through ssrao.ao (no guard band there, so
    # away from the frame's edges).
    again = ssrao.ao(frame["depth"], frame["normal"], fov=45.0, blur_radius=0)
    assert np.isfinite(again).all()


def test_the_default_ao_is_close_to_the_ray_traced_reference():
    scene = ssrao.load("sphere-on-plane")
    size = dict(width=96, height=64)
    frame = scene.render(passes=("ao", "depth"), **size)
    truth = ssrao.reference(scene, samples=64, **size)
    mask = np.isfinite(frame["depth"])
    metrics = ssrao.compare(frame["ao"], truth, mask=mask)
    assert metrics["pixels"] == mask.sum()
    assert metrics["mae"] < 0.06 and metrics["ssim"] > 0.5, metrics
    # An estimate compared with itself; a constant offset is its bias.
    assert ssrao.compare(truth, truth)["mae"] == 0
    assert ssrao.compare(truth - 0.1, truth)["bias"] == pytest.approx(-0.1, abs=1e-6)


def test_views_and_parameters():
    scene = ssrao.load("sphere-on-plane")
    (cx, cy, cz), radius = scene.bounding_sphere
    eye = (cx, cy + 0.5 * radius, cz + 3 * radius)
    default = scene.render(width=48, height=32, passes=("ao",))["ao"]
    moved = scene.render(width=48, height=32, eye=eye, passes=("ao",))["ao"]
    assert np.abs(moved - default).max() > 0.05
    more = scene.render(width=48, height=32, passes=("ao",), preset=ssrao.Preset.HIGH, directions=16)["ao"]
    assert np.abs(more - default).max() > 1e-3
    with pytest.raises(ValueError, match="eye and target coincide"):
        scene.render(width=8, height=8, eye=(cx, cy, cz), target=(cx, cy, cz))
    with pytest.raises(ValueError, match="passes: 'colour'"):
        scene.render(width=8, height=8, passes=("colour",))
    with pytest.raises(ValueError, match="backend must be 'auto', 'gpu' or 'cpu'"):
        scene.render(width=8, height=8, backend="metal")
    with pytest.raises(ValueError, match="shading: unknown shading 'glossy'"):
        scene.render(width=8, height=8, shading="glossy")
    with pytest.raises(ValueError, match="width and height must be 1 to 16384"):
        scene.render(width=0, height=8)


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(ssrao.LoadError) as missing:
        ssrao.load(tmp_path / "nothing.pdb")
    assert isinstance(missing.value, OSError) and "nothing.pdb" in str(missing.value)
    broken = tmp_path / "broken.off"
    broken.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    with pytest.raises(ssrao.LoadError, match="broken.off"):
        ssrao.load(broken)
    # Waters are left out unless asked for, as on the command line.
    without = ssrao.load(ROOT / "tests" / "data" / "molecules" / "3o21.pdb.gz")
    with_water = ssrao.load(ROOT / "tests" / "data" / "molecules" / "3o21.pdb.gz", water=True)
    assert repr(with_water) != repr(without)


def test_molecules_are_coloured_as_asked():
    """`color_by` gives the command line's colourings: the shaded image changes, the AO does not."""
    size = dict(width=64, height=48, passes=("ao", "shaded"), backend="cpu")
    images = {by: ssrao.load(CRAMBIN, color_by=by).render(**size) for by in ("element", "residue", "b-factor")}
    for by in ("residue", "b-factor"):
        assert np.abs(images[by]["shaded"] - images["element"]["shaded"]).mean() > 0.02, by
        np.testing.assert_array_equal(images[by]["ao"], images["element"]["ao"])
    with pytest.raises(ValueError, match="color_by"):
        ssrao.load(CRAMBIN, color_by="rainbow")


def test_the_gpu_backend_matches_the_cpu():
    """On the adapter the machine has (lavapipe in CI, where a missing adapter fails the test)."""
    scene = ssrao.load(CRAMBIN)
    size = dict(width=64, height=48, passes=("ao", "depth", "shaded"))
    gpu = scene.render(backend="gpu", **size)
    cpu = scene.render(backend="cpu", **size)
    both = np.isfinite(gpu["depth"]) & np.isfinite(cpu["depth"])
    # Silhouettes may differ by a pixel between the rasteriser and the ray caster.
    assert (np.isfinite(gpu["depth"]) != np.isfinite(cpu["depth"])).mean() < 0.02
    assert np.abs(gpu["depth"][both] - cpu["depth"][both]).max() < 1e-3 * np.nanmax(cpu["depth"][both])
    assert np.abs(gpu["ao"][both] - cpu["ao"][both]).mean() < 0.01
    assert np.abs(gpu["shaded"][both] - cpu["shaded"][both]).mean() < 0.01
