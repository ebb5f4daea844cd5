"""What `ssrao.ao` costs beyond the same AO inside the command line, at 1280x720.

    python benches/overhead.py [--repeats 11] [--json out.json]

Renders the built-in room's depth and normals once (`ssrao render --pass all`, 1280x720, .npy),
then times, median of the repeats:
- `ssrao ao --depth ... --normal ...`: its own timings from the files read to the AO blurred
  (`load` + `ao` + `blur`; the load includes reading the files and building the G-buffer), and
  its kernel and blur alone (a lower bound: the G-buffer is not built);
- `ssrao.ao(depth, normal, fov=45)` on the same arrays, float32 C-contiguous, wall clock of the
  call.
The ratio is the binding's overhead (conversions, copies, the GIL); the issue's bar is 1.05.
Set SSRAO_BIN to the command-line tool (default: the cargo target folder's debug build); compare
builds of one profile.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import ssrao

ROOT = Path(__file__).resolve().parents[3]


def binary() -> str:
    given = os.environ.get("SSRAO_BIN")
    if given:
        return given
    return str(Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "debug" / "ssrao")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--json")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        frame = Path(folder) / "room.npy"
        subprocess.run([binary(), "render", "--scene", "room", "--width", "1280", "--height", "720",
                        "--backend", "cpu", "--pass", "all", "-o", str(frame)], check=True, capture_output=True)
        depth_file, normal_file = Path(folder) / "room-depth.npy", Path(folder) / "room-normal.npy"
        cli, cli_kernel = [], []
        for _ in range(args.repeats):
            out = subprocess.run([binary(), "ao", "--depth", str(depth_file), "--normal", str(normal_file),
                                  "--fov", "45", "-o", str(Path(folder) / "ao.npy")],
                                 check=True, capture_output=True, text=True).stdout
            found = re.search(r"load ([\d.]+) ms, ao ([\d.]+) ms .*blur ([\d.]+) ms", out)
            load, kernel, blur = (float(v) for v in found.groups())
            cli.append(load + kernel + blur)
            cli_kernel.append(kernel + blur)
        cli_ao = np.load(Path(folder) / "ao.npy")
        depth, normal = np.load(depth_file), np.load(normal_file)
    assert depth.dtype == np.float32 and depth.flags.c_contiguous
    python = []
    ssrao.ao(depth, normal, fov=45.0)  # the thread pool started
    for _ in range(args.repeats):
        start = time.perf_counter()
        ao = ssrao.ao(depth, normal, fov=45.0)
        python.append((time.perf_counter() - start) * 1000)
    assert np.abs(ao - cli_ao).max() <= 1e-6
    record = {
        "size": "1280x720",
        "scene": "room",
        "repeats": args.repeats,
        "cli_ms_median": statistics.median(cli),
        "python_ms_median": statistics.median(python),
        "cli_kernel_ms_median": statistics.median(cli_kernel),
        "cli_ms": cli,
        "python_ms": python,
    }
    record["ratio"] = record["python_ms_median"] / record["cli_ms_median"]
    print(f"ssrao ao (load + ao + blur): median {record['cli_ms_median']:.1f} ms "
          f"(min {min(cli):.1f}, max {max(cli):.1f})")
    print(f"ssrao ao (ao + blur only):   median {record['cli_kernel_ms_median']:.1f} ms")
    print(f"ssrao.ao:                    median {record['python_ms_median']:.1f} ms "
          f"(min {min(python):.1f}, max {max(python):.1f})")
    print(f"ratio {record['ratio']:.3f}")
    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=1))


if __name__ == "__main__":
    main()
