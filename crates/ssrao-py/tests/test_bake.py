"""`ssrao bake`'s files read by a third party: trimesh loads the PLY and the GLB with a colour
per vertex and the AO values as the PLY's `ao` property and the glTF's `_AO` attribute."""

import subprocess

import numpy as np
import trimesh

from test_ao import ROOT, ssrao_binary

TEDDY = ROOT / "tests" / "data" / "meshes" / "teddyBear" / "teddyBear.obj"


def bake(out, *flags):
    subprocess.run(
        [str(ssrao_binary()), "bake", str(TEDDY), "-o", str(out), "--views", "24", "--view-size", "96", *flags],
        check=True,
        capture_output=True,
    )


def test_trimesh_reads_the_baked_ply_and_glb_alike(tmp_path):
    bake(tmp_path / "teddy.ply")
    bake(tmp_path / "teddy.glb")
    ply = trimesh.load(tmp_path / "teddy.ply", process=False)
    glb = trimesh.load(tmp_path / "teddy.glb", force="mesh", process=False)
    ao = np.asarray(ply.metadata["_ply_raw"]["vertex"]["data"]["ao"])
    assert len(ply.vertices) == len(glb.vertices) == len(ao) > 10_000
    assert len(ply.faces) == len(glb.faces) > 20_000
    np.testing.assert_array_equal(ply.vertices, glb.vertices)
    np.testing.assert_array_equal(np.asarray(glb.vertex_attributes["_AO"]).ravel(), ao)
    # The colours are the AO as grey, the same in both files.
    colors = ply.visual.vertex_colors
    np.testing.assert_array_equal(colors[:, 0], np.round(ao * 255).astype(np.uint8))
    np.testing.assert_array_equal(colors[:, 0], colors[:, 2])
    np.testing.assert_array_equal(colors, glb.visual.vertex_colors)
    # Open and occluded vertices both.
    assert (ao > 0.9).mean() > 0.25 and ((ao > 0) & (ao < 0.6)).mean() > 0.02
