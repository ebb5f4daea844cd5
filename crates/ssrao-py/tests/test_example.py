"""The trimesh example end to end: a third party's ray-cast depth and normals into ssrao.ao."""

import subprocess
import sys
from pathlib import Path

import numpy as np
from PIL import Image

from test_ao import ROOT

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "trimesh_depth.py"
TEDDY = ROOT / "tests" / "data" / "meshes" / "teddyBear" / "teddyBear.obj"


def test_the_trimesh_example_writes_an_occluded_picture(tmp_path):
    output = tmp_path / "teddy-ao.png"
    subprocess.run(
        [sys.executable, str(EXAMPLE), str(TEDDY), "-o", str(output), "--width", "96", "--height", "72"],
        check=True, capture_output=True,
    )
    image = np.asarray(Image.open(output))
    assert image.shape == (72, 96) and image.dtype == np.uint8
    # The background is open (white); the bear's creases (arms, ears, neck) are dark.
    assert image[0, 0] == 255 and image[-1, -1] == 255
    occluded = image < 250
    assert 0.02 < occluded.mean() < 0.5
    assert image.min() < 150
