#!/usr/bin/env python3
"""One-shot jobs side by side: `latticeray render` against VTK's first frame.

A one-shot job is a volume arriving and one image leaving. This script writes the
Marschner-Lobb signal on an n^3 grid as a raw little-endian float32 file, then runs, N
times interleaved (so both see the same minutes of this shared machine):

- `latticeray render SCENE --out DIR` on that file (BCC at density 1, 256^2, one headlight),
  reading `stats.timings_ms.total` from its stats.json;
- a fresh Python process that reads the same file and renders VTK's first frame with
  vtkFixedPointVolumeRayCastMapper (the camera, opacity ramp and shading of
  vtk_marschner_lobb.py), timed from loading the samples to the first rendered image: its
  conversion, gradient set-up and ray casting included, its OpenGL context created before
  the clock starts.

Both run under /usr/bin/time -v for their peak RSS. It prints the medians, their ratio
(VTK / latticeray: > 1 means latticeray is faster) and the peak RSS of each, plus each
process's wall time from start to exit.

Not part of the build or of CI: it needs VTK and numpy from PyPI.
    python3 -m venv /tmp/vtkref && /tmp/vtkref/bin/pip install vtk numpy
    cargo build --release
    /tmp/vtkref/bin/python benches/reference/oneshot_vs_vtk.py --sizes 128 256 --runs 5
Several --binary values (say, a build of main and one of a branch) run in turn in every
round, each against the same VTK runs.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def camera(n):
    """The camera of vtk_marschner_lobb.py for 128^3, scaled with the volume."""
    c = (n - 1) / 2.0
    k = (n - 1) / 127.0
    eye = [c + k * (300.0 - 63.5), c + k * (-200.0 - 63.5), c + k * (260.0 - 63.5)]
    return eye, [c, c, c]


def write_volume(n, path):
    """The signal of vtk_marschner_lobb.py (x fastest), written one z-slice at a time so
    that 512^3 needs no more memory than a slice."""
    import numpy as np
    sys.path.insert(0, HERE)
    from vtk_marschner_lobb import ALPHA, F_M
    t = np.linspace(-1.0, 1.0, n)
    y, x = np.meshgrid(t, t, indexing="ij")
    r = np.sqrt(x * x + y * y)
    rho_r = np.cos(2.0 * np.pi * F_M * np.cos(np.pi * r / 2.0))
    with open(path, "wb") as f:
        for z in t:
            rho = (1.0 - np.sin(np.pi * z / 2.0) + ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ALPHA))
            rho.astype("<f4").tofile(f)


def write_scene(n, raw, path, size, **extra):
    """The one-shot scene of the raw file; `extra` adds top-level fields (e.g. an orbit)."""
    eye, target = camera(n)
    scene = {
        "volume": {"file": {"path": raw, "dims": [n, n, n], "dtype": "f32",
                            "endian": "little"}},
        "lattice": {"kind": "bcc", "density": 1},
        "iso": 0.5,
        "camera": {"eye": eye, "target": target, "up": [0, 0, 1], "fov_deg": 30},
        "image": {"width": size, "height": size},
        "outputs": ["color"],
        **extra,
    }
    with open(path, "w") as f:
        json.dump(scene, f)


def peak_rss_mb(stderr):
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", stderr)
    return int(m.group(1)) / 1024.0 if m else float("nan")


def timed(cmd):
    """Runs cmd under /usr/bin/time -v: (stdout, peak RSS MB, wall s)."""
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
    return p.stdout, peak_rss_mb(p.stderr), wall


def run_latticeray(binary, scene, out):
    _, rss, wall = timed([binary, "render", scene, "--out", out])
    with open(os.path.join(out, "stats.json")) as f:
        stats = json.load(f)
    return stats["timings_ms"], rss, wall


def run_vtk(raw, n, size):
    cmd = [sys.executable, os.path.abspath(__file__), "--vtk-first-frame", raw,
           "--n", str(n), "--size", str(size)]
    out, rss, wall = timed(cmd)
    return float(out.strip().splitlines()[-1]), rss, wall


def vtk_scene_from_file(raw, n, size):
    """VTK's scene of the samples in `raw` (the set-up of vtk_marschner_lobb.py) and this
    script's camera: (window, renderer, camera)."""
    import numpy as np
    sys.path.insert(0, HERE)
    import vtk_marschner_lobb as ref
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkRenderingCore import vtkCamera

    arr = np.fromfile(raw, dtype="<f4")
    img = vtkImageData()
    img.SetDimensions(n, n, n)
    img.SetSpacing(1.0, 1.0, 1.0)
    img.SetOrigin(0.0, 0.0, 0.0)
    vtk_arr = numpy_to_vtk(arr, deep=True)
    img.GetPointData().SetScalars(vtk_arr)
    rw, ren, _ = ref.build_scene(img, 1.0, size, auto_adjust=False)
    eye, target = camera(n)
    cam = vtkCamera()
    cam.SetPosition(*eye)
    cam.SetFocalPoint(*target)
    cam.SetViewAngle(30.0)
    cam.SetViewUp(0.0, 0.0, 1.0)
    ren.SetActiveCamera(cam)
    ren.ResetCameraClippingRange()
    return rw, ren, cam


def vtk_first_frame(raw, n, size):
    """VTK's one-shot: window ready, then clock from reading the file to the first image."""
    sys.path.insert(0, HERE)
    import vtk_marschner_lobb as ref
    from vtkmodules.vtkCommonCore import vtkLogger

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    probe = ref.make_window(8)
    probe.Render()
    probe.Finalize()

    t0 = time.perf_counter()
    rw, _, _ = vtk_scene_from_file(raw, n, size)
    rw.Render()
    wait = getattr(rw, "WaitForCompletion", None)
    if wait:
        wait()
    ms = (time.perf_counter() - t0) * 1e3
    rw.Finalize()
    print(f"{ms:.3f}")


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[128],
                    help="volume sides n (n^3 samples)")
    ap.add_argument("--image", type=int, default=256, help="image side in pixels")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--no-vtk", action="store_true",
                    help="latticeray only (time and peak RSS), e.g. for 512^3")
    ap.add_argument("--binary", nargs="+",
                    default=[os.path.join(ROOT, "target", "release", "latticeray")],
                    help="latticeray binaries, each run in turn with VTK (e.g. main's and yours)")
    ap.add_argument("--keep", default="", help="directory for the volumes and outputs")
    ap.add_argument("--vtk-first-frame", default="", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, default=128, help=argparse.SUPPRESS)
    ap.add_argument("--size", type=int, default=256, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.vtk_first_frame:
        vtk_first_frame(args.vtk_first_frame, args.n, args.size)
        return 0

    work = args.keep or tempfile.mkdtemp(prefix="oneshot_vs_vtk_")
    os.makedirs(work, exist_ok=True)
    print(f"latticeray {' '.join(args.binary)}; {args.runs} interleaved runs each; "
          f"files in {work}")
    hdr = (f"{'volume':>7s} {'binary':>6s} {'lr total ms':>11s} {'vtk ms':>8s} {'vtk/lr':>6s} "
           f"{'lr wall s':>9s} {'vtk wall s':>10s} {'lr RSS MB':>9s} {'vtk RSS MB':>10s} "
           f"{'input MB':>8s}  lr stages (median ms)")
    print(hdr)
    print("-" * len(hdr))
    med = statistics.median
    for n in args.sizes:
        raw = os.path.join(work, f"ml{n}.f32")
        if not os.path.exists(raw):
            write_volume(n, raw)
        scene = os.path.join(work, f"ml{n}.json")
        write_scene(n, raw, scene, args.image)
        lr = {b: dict(total=[], wall=[], rss=[], stages=[]) for b in args.binary}
        vtk, vtk_wall, vtk_rss = [], [], []
        for _ in range(args.runs):
            for i, b in enumerate(args.binary):
                t, rss, wall = run_latticeray(b, scene, os.path.join(work, f"out{n}_{i}"))
                lr[b]["total"].append(t["total"])
                lr[b]["rss"].append(rss)
                lr[b]["wall"].append(wall)
                lr[b]["stages"].append(t)
            ms, rss, wall = (float("nan"),) * 3 if args.no_vtk else run_vtk(raw, n, args.image)
            vtk.append(ms)
            vtk_rss.append(rss)
            vtk_wall.append(wall)
        for i, b in enumerate(args.binary):
            r = lr[b]
            stage_text = " ".join(
                f"{k} {med(s[k] for s in r['stages']):.0f}"
                for k in ["load", "resample", "surface", "render"])
            print(f"{f'{n}^3':>7s} {i:6d} {med(r['total']):11.1f} {med(vtk):8.1f} "
                  f"{med(vtk) / med(r['total']):6.2f} {med(r['wall']):9.2f} "
                  f"{med(vtk_wall):10.2f} {max(r['rss']):9.0f} {max(vtk_rss):10.0f} "
                  f"{os.path.getsize(raw) / 2**20:8.0f}  {stage_text}", flush=True)
            print(f"               latticeray {i} totals {sorted(round(x) for x in r['total'])}")
        if not args.no_vtk:
            print(f"               VTK {sorted(round(x) for x in vtk)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
