#!/usr/bin/env python3
"""Warm frames side by side: a job of many views in `latticeray render` against VTK's
re-renders, on the same Marschner-Lobb samples (a raw float32 file, as oneshot_vs_vtk.py
writes it), the same camera and image size, in interleaved rounds.

- latticeray: one job whose camera orbits by 0.5 degrees a frame about the volume's
  vertical axis (`"orbit": {"frames": F, "degrees": 0.5 F}`), BCC at density 1, one ray a
  pixel; the figure is the median `stats.frames[k].render_ms` of the frames after the
  first (the surface is built once, so every later frame is warm).
- VTK: vtkFixedPointVolumeRayCastMapper (the set-up of vtk_marschner_lobb.py) renders the
  first frame, then F - 1 frames each after `camera.Azimuth(0.5)`; the figure is the
  median time of those re-renders.

It prints both medians and their ratio (VTK / latticeray: above 1 means latticeray is
faster), per image size. Not part of the build or of CI: it needs VTK and numpy.
    python3 -m venv /tmp/vtkref && /tmp/vtkref/bin/pip install vtk numpy
    cargo build --release
    /tmp/vtkref/bin/python benches/reference/warm_vs_vtk.py --images 256 512 --runs 3
It also gives latticeray's cold frame (the first of the job, its surface just built) against
the warm median. With --modes it also gives latticeray's median warm frame with shadows,
with 2x2 and with adaptive antialiasing (same orbit), each against its 1-spp frame of the
same run.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
from oneshot_vs_vtk import vtk_scene_from_file, write_scene, write_volume  # noqa: E402

STEP_DEG = 0.5


# The modes --modes measures besides one ray a pixel: (name, top-level fields, image fields).
MODES = [
    ("shadows", {"shadows": True}, {}),
    ("2x2 AA", {}, {"antialias": 2}),
    ("adaptive AA", {}, {"antialias": "adaptive"}),
]


def latticeray_frames(binary, raw, n, size, frames, work, extra=None, image=None):
    path = os.path.join(work, f"warm{n}_{size}.json")
    write_scene(n, raw, path, size, orbit={"frames": frames, "degrees": STEP_DEG * frames},
                **(extra or {}))
    if image:
        with open(path) as f:
            scene = json.load(f)
        scene["image"].update(image)
        with open(path, "w") as f:
            json.dump(scene, f)
    out = os.path.join(work, f"warm{n}_{size}")
    p = subprocess.run([binary, "render", path, "--out", out], capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"latticeray failed:\n{p.stderr[-2000:]}")
    with open(os.path.join(out, "stats.json")) as f:
        stats = json.load(f)
    frames = [fr["render_ms"] for fr in stats["frames"]]
    return frames[0], frames[1:]


def vtk_frames(raw, n, size, frames):
    cmd = [sys.executable, os.path.abspath(__file__), "--vtk", raw, "--n", str(n),
           "--size", str(size), "--frames", str(frames)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"VTK failed:\n{p.stderr[-2000:]}")
    return [float(v) for v in p.stdout.split()]


def vtk_rerenders(raw, n, size, frames):
    """In its own process: the first frame, then each re-render after a 0.5-degree turn."""
    from vtkmodules.vtkCommonCore import vtkLogger

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)
    rw, ren, cam = vtk_scene_from_file(raw, n, size)
    wait = getattr(rw, "WaitForCompletion", None)
    rw.Render()
    times = []
    for _ in range(frames - 1):
        cam.Azimuth(STEP_DEG)
        ren.ResetCameraClippingRange()
        t0 = time.perf_counter()
        rw.Render()
        if wait:
            wait()
        times.append((time.perf_counter() - t0) * 1e3)
    rw.Finalize()
    print(" ".join(f"{t:.3f}" for t in times))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=128, help="volume side (n^3 samples)")
    ap.add_argument("--images", type=int, nargs="+", default=[256, 512])
    ap.add_argument("--frames", type=int, default=21)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--binary", default=os.path.join(ROOT, "target", "release", "latticeray"))
    ap.add_argument("--modes", action="store_true",
                    help="also latticeray's warm frames with shadows, 2x2 and adaptive AA")
    ap.add_argument("--vtk", default="", help=argparse.SUPPRESS)
    ap.add_argument("--size", type=int, default=256, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.vtk:
        vtk_rerenders(args.vtk, args.n, args.size, args.frames)
        return 0
    work = tempfile.mkdtemp(prefix="warm_vs_vtk_")
    raw = os.path.join(work, f"ml{args.n}.f32")
    write_volume(args.n, raw)
    med = statistics.median
    print(f"ML {args.n}^3 f32, BCC rho 1, {args.frames} frames 0.5 deg apart, "
          f"{args.runs} interleaved rounds; medians of the frames after the first")
    print(f"{'image':>6s} {'latticeray ms':>13s} {'VTK ms':>8s} {'VTK/latticeray':>14s}")
    for size in args.images:
        lr, vtk, cold = [], [], []
        for _ in range(args.runs):
            first, warm = latticeray_frames(args.binary, raw, args.n, size, args.frames, work)
            cold.append(first)
            lr += warm
            vtk += vtk_frames(raw, args.n, size, args.frames)
        print(f"{size:>5d}² {med(lr):13.1f} {med(vtk):8.1f} {med(vtk) / med(lr):14.2f}   "
              f"cold frame {med(cold):.1f} ms, {med(cold) / med(lr):.2f}x a warm one",
              flush=True)
        if not args.modes:
            continue
        for name, extra, image in MODES:
            mode = []
            for _ in range(args.runs):
                mode += latticeray_frames(args.binary, raw, args.n, size, args.frames, work,
                                          extra, image)[1]
            print(f"{'':>6s} {name}: {med(mode):.1f} ms, {med(mode) / med(lr):.2f}x the "
                  f"1-spp frame", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
