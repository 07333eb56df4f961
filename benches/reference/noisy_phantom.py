#!/usr/bin/env python3
"""The real-data style one-shot case: a noisy 256x256x128 u16 CT-like phantom.

Writes nested ellipsoids with edges blurred over 2 mm (skull, brain, ventricles, a lesion) in Hounsfield-like units
plus 1024, with Gaussian noise of 20 units, as a raw little-endian u16 file (x fastest,
spacing 0.9 x 0.9 x 1.8 mm), and a scene that renders the skull (iso 1500) on BCC at
density 1 to a 256^2 PNG. Then runs `latticeray render` N times under /usr/bin/time -v and
prints the median `stats.timings_ms` and the largest peak RSS.

Not part of the build or of CI: it needs numpy.
    python3 -m venv /tmp/vtkref && /tmp/vtkref/bin/pip install vtk numpy
    cargo build --release
    /tmp/vtkref/bin/python benches/reference/noisy_phantom.py --runs 5
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
from oneshot_vs_vtk import timed  # noqa: E402

DIMS = (256, 256, 128)
SPACING = (0.9, 0.9, 1.8)
# (centre, semi-axes in mm, added units): outer first.
ELLIPSOIDS = [
    ((0, 0, 0), (95, 110, 100), 2000),   # skull (bone, 1000)
    ((0, 0, 0), (88, 103, 93), -960),    # brain inside it (40)
    ((-12, 8, 10), (10, 25, 18), -30),   # ventricles
    ((12, 8, 10), (10, 25, 18), -30),
    ((30, -40, -20), (9, 9, 9), 60),     # a lesion
]


def write_volume(path, seed=17):
    import numpy as np
    rng = np.random.default_rng(seed)
    nx, ny, nz = DIMS
    x = (np.arange(nx) - (nx - 1) / 2) * SPACING[0]
    y = (np.arange(ny) - (ny - 1) / 2) * SPACING[1]
    yy, xx = np.meshgrid(y, x, indexing="ij")
    with open(path, "wb") as f:
        for k in range(nz):
            z = (k - (nz - 1) / 2) * SPACING[2]
            hu = np.full((ny, nx), -1000.0)
            for (cx, cy, cz), (ax, ay, az), add in ELLIPSOIDS:
                r = np.sqrt(((xx - cx) / ax) ** 2 + ((yy - cy) / ay) ** 2 + ((z - cz) / az) ** 2)
                # Edges blurred over about 2 mm, as a scanner's partial volume blurs them.
                mm_outside = (r - 1.0) * (ax + ay + az) / 3.0
                hu += add * np.clip(0.5 - mm_outside / 2.0, 0.0, 1.0)
            hu += rng.normal(0.0, 20.0, hu.shape)
            np.clip(hu + 1024.0, 0, 65535).astype("<u2").tofile(f)


def write_scene(raw, path):
    extent = [(n - 1) * s for n, s in zip(DIMS, SPACING)]
    centre = [e / 2 for e in extent]
    scene = {
        "volume": {"file": {"path": raw, "dims": list(DIMS), "dtype": "u16",
                            "endian": "little", "spacing": list(SPACING)}},
        "lattice": {"kind": "bcc", "density": 1},
        "iso": 1500,
        "camera": {"eye": [centre[0] + 420, centre[1] - 300, centre[2] + 250],
                   "target": centre, "up": [0, 0, 1], "fov_deg": 30},
        "image": {"width": 256, "height": 256},
        "outputs": ["color"],
    }
    with open(path, "w") as f:
        json.dump(scene, f)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "latticeray"))
    ap.add_argument("--keep", default="", help="directory for the volume and outputs")
    args = ap.parse_args()
    work = args.keep or tempfile.mkdtemp(prefix="noisy_phantom_")
    os.makedirs(work, exist_ok=True)
    raw = os.path.join(work, "phantom256x256x128.u16")
    if not os.path.exists(raw):
        write_volume(raw)
    scene = os.path.join(work, "phantom.json")
    write_scene(raw, scene)
    out = os.path.join(work, "out")
    runs, rss = [], []
    for _ in range(args.runs):
        _, mb, _ = timed([args.binary, "render", scene, "--out", out])
        with open(os.path.join(out, "stats.json")) as f:
            stats = json.load(f)
        runs.append(stats)
        rss.append(mb)
    med = statistics.median
    stages = ["load", "resample", "surface", "render", "total"]
    text = " ".join(f"{k} {med(r['timings_ms'][k] for r in runs):.0f}" for k in stages)
    last = runs[-1]
    print(f"noisy u16 phantom {DIMS[0]}x{DIMS[1]}x{DIMS[2]} ({os.path.getsize(raw) / 2**20:.0f} "
          f"MiB) -> BCC rho 1, 256^2, {args.runs} runs: median ms {text}; peak RSS "
          f"{max(rss):.0f} MB; {last['surface_cells']} band cells, {last['hits']} hits; "
          f"files in {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
