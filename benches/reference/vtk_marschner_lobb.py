#!/usr/bin/env python3
"""Time VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper) on the
Marschner-Lobb signal sampled on a 128^3 grid: the reference of the renderer's
Marschner-Lobb goal (issue 5), measured on the same machine in the same minutes as
`latticeray`'s own frames, because this VM's speed swings by 30-60 %.

Not part of the build or of CI: it needs VTK and numpy from PyPI.
    python3 -m venv /tmp/vtkref && /tmp/vtkref/bin/pip install vtk numpy
    /tmp/vtkref/bin/python benches/reference/vtk_marschner_lobb.py --dtypes uint8 --auto 0
Same camera as `cargo bench --bench render` (eye (300,-200,260), target 63.5^3, 30 deg),
an opacity ramp 0.49..0.51 around iso 0.5, shading on, one headlight, one ray per pixel.

Off-screen: if $DISPLAY is unset, a vtkEGLRenderWindow (Mesa EGL, llvmpipe,
surfaceless) is created directly; with $DISPLAY (e.g. under xvfb-run) the
default X window class is used with off-screen rendering on.
Ray casting itself is done on the CPU by the mapper; OpenGL is only used to
blit the resulting image as a texture.
"""
import argparse
import os
import statistics
import sys
import time

import numpy as np

import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (registers OpenGL factory overrides)
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.vtkCommonCore import vtkMultiThreader, vtkVersion, vtkLogger
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction
from vtkmodules.vtkIOImage import vtkPNGWriter
from vtkmodules.vtkRenderingCore import (
    vtkCamera, vtkColorTransferFunction, vtkLight, vtkRenderer, vtkRenderWindow,
    vtkVolume, vtkVolumeProperty, vtkWindowToImageFilter)
from vtkmodules.vtkRenderingVolume import vtkFixedPointVolumeRayCastMapper

N = 128
F_M = 6.0
ALPHA = 0.25
ISO = 0.5          # iso value in [0,1] signal units
RAMP = 0.01        # opacity 0 below ISO-RAMP, 1 above ISO+RAMP


def marschner_lobb(n=N):
    """rho(x,y,z) on n^3 grid points spanning [-1,1]^3, float64, array [z,y,x]."""
    t = np.linspace(-1.0, 1.0, n)
    z, y, x = np.meshgrid(t, t, t, indexing="ij")
    r = np.sqrt(x * x + y * y)
    rho_r = np.cos(2.0 * np.pi * F_M * np.cos(np.pi * r / 2.0))
    return (1.0 - np.sin(np.pi * z / 2.0) + ALPHA * (1.0 + rho_r)) / (2.0 * (1.0 + ALPHA))


def make_image(rho, dtype):
    """vtkImageData with spacing 1, origin 0 (occupies [0,n-1]^3).
    Returns (image, scale) where data value = scale * rho."""
    if dtype == "float32":
        arr, scale = rho.astype(np.float32), 1.0
    elif dtype == "uint8":
        arr, scale = np.clip(np.rint(rho * 255.0), 0, 255).astype(np.uint8), 255.0
    elif dtype == "uint16":
        arr, scale = np.clip(np.rint(rho * 65535.0), 0, 65535).astype(np.uint16), 65535.0
    else:
        raise ValueError(dtype)
    n = rho.shape[0]
    img = vtkImageData()
    img.SetDimensions(n, n, n)
    img.SetSpacing(1.0, 1.0, 1.0)
    img.SetOrigin(0.0, 0.0, 0.0)
    # array is [z,y,x] in C order -> x varies fastest, as VTK expects
    vtk_arr = numpy_to_vtk(np.ascontiguousarray(arr).ravel(), deep=True)
    vtk_arr.SetName("ML")
    img.GetPointData().SetScalars(vtk_arr)
    return img, scale


def make_window(size):
    if os.environ.get("DISPLAY"):
        rw = vtkRenderWindow()
    else:
        try:
            from vtkmodules.vtkRenderingOpenGL2 import vtkEGLRenderWindow
            rw = vtkEGLRenderWindow()
        except ImportError:
            rw = vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetSize(size, size)
    rw.SetMultiSamples(0)
    return rw


def build_scene(img, scale, size, auto_adjust, threads=None):
    mapper = vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputData(img)
    mapper.SetSampleDistance(1.0)          # default, stated explicitly
    mapper.SetImageSampleDistance(1.0)     # 1 ray per pixel
    mapper.SetAutoAdjustSampleDistances(1 if auto_adjust else 0)
    if threads:
        mapper.SetNumberOfThreads(threads)

    otf = vtkPiecewiseFunction()
    otf.AddPoint(0.0, 0.0)
    otf.AddPoint((ISO - RAMP) * scale, 0.0)
    otf.AddPoint((ISO + RAMP) * scale, 1.0)
    otf.AddPoint(1.0 * scale, 1.0)
    ctf = vtkColorTransferFunction()
    ctf.AddRGBPoint(0.0, 1.0, 1.0, 1.0)
    ctf.AddRGBPoint(1.0 * scale, 1.0, 1.0, 1.0)

    prop = vtkVolumeProperty()
    prop.SetScalarOpacity(otf)
    prop.SetColor(ctf)
    prop.SetInterpolationTypeToLinear()
    prop.ShadeOn()
    prop.SetAmbient(0.1)
    prop.SetDiffuse(0.9)
    prop.SetSpecular(0.2)

    vol = vtkVolume()
    vol.SetMapper(mapper)
    vol.SetProperty(prop)

    ren = vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    ren.AutomaticLightCreationOff()
    light = vtkLight()
    light.SetLightTypeToHeadlight()      # one light, at the camera
    ren.AddLight(light)
    ren.AddVolume(vol)

    cam = vtkCamera()
    cam.ParallelProjectionOff()
    cam.SetPosition(300.0, -200.0, 260.0)
    cam.SetFocalPoint(63.5, 63.5, 63.5)
    cam.SetViewAngle(30.0)
    cam.SetViewUp(0.0, 0.0, 1.0)
    ren.SetActiveCamera(cam)
    ren.ResetCameraClippingRange()

    rw = make_window(size)
    rw.AddRenderer(ren)
    return rw, ren, mapper


def save_png(rw, path):
    w2i = vtkWindowToImageFilter()
    w2i.SetInput(rw)
    w2i.SetInputBufferTypeToRGB()
    w2i.ReadFrontBufferOff()
    w2i.Update()
    wr = vtkPNGWriter()
    wr.SetFileName(path)
    wr.SetInputConnection(w2i.GetOutputPort())
    wr.Write()


def time_config(img, scale, size, auto_adjust, warmup, frames, threads=None, png=None):
    rw, ren, mapper = build_scene(img, scale, size, auto_adjust, threads)
    wait = getattr(rw, "WaitForCompletion", None)
    for _ in range(warmup):
        rw.Render()
        if wait:
            wait()
    times, ttd = [], []
    for _ in range(frames):
        t0 = time.perf_counter()
        rw.Render()
        t1 = time.perf_counter()
        if wait:
            wait()           # drain GL outside the timed region (negligible on llvmpipe)
        times.append(t1 - t0)
        ttd.append(mapper.GetTimeToDraw())
    info = dict(isd=mapper.GetImageSampleDistance(), sd=mapper.GetSampleDistance(),
                nthreads=mapper.GetNumberOfThreads())
    if png:
        save_png(rw, png)
    rw.Finalize()
    return times, ttd, info


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512])
    ap.add_argument("--dtypes", nargs="+", default=["uint8", "float32"],
                    choices=["uint8", "uint16", "float32"])
    ap.add_argument("--auto", nargs="+", type=int, default=[1, 0], choices=[0, 1],
                    help="AutoAdjustSampleDistances values to test (1=VTK default)")
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--threads", type=int, default=None,
                    help="override mapper thread count (default: VTK's global default)")
    ap.add_argument("--png", default="",
                    help="where to save one 256x256 frame (default: none)")
    args = ap.parse_args()

    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_ERROR)

    print(f"VTK {vtkVersion.GetVTKVersion()}, Python {sys.version.split()[0]}, numpy {np.__version__}")
    print(f"vtkMultiThreader.GetGlobalDefaultNumberOfThreads() = "
          f"{vtkMultiThreader.GetGlobalDefaultNumberOfThreads()}  (os.cpu_count()={os.cpu_count()})")
    probe = make_window(8)
    print(f"render window class: {probe.GetClassName()}  DISPLAY={os.environ.get('DISPLAY', '')!r}")
    probe.Render()
    caps = probe.ReportCapabilities() or ""
    for line in caps.splitlines():
        if "renderer string" in line or "version string" in line and "OpenGL" in line:
            print("  " + line.strip())
    probe.Finalize()
    del probe

    t0 = time.perf_counter()
    rho = marschner_lobb(N)
    print(f"Marschner-Lobb {N}^3 (f_M={F_M}, alpha={ALPHA}) built in {time.perf_counter()-t0:.3f}s, "
          f"range [{rho.min():.4f}, {rho.max():.4f}]")
    print(f"iso ramp: opacity 0 at {ISO-RAMP}, 1 at {ISO+RAMP} (signal units); "
          f"shade ambient 0.1 diffuse 0.9 specular 0.2; 1 headlight; "
          f"{args.warmup} warm-up + {args.frames} timed frames")
    print()
    hdr = (f"{'dtype':8s} {'size':>7s} {'autoAdj':>7s} {'thr':>3s} {'ISD':>4s} {'SD':>4s} "
           f"{'min ms':>8s} {'median ms':>9s} {'max ms':>8s} {'TimeToDraw med ms':>17s}")
    print(hdr)
    print("-" * len(hdr))
    png_done = not args.png
    for dtype in args.dtypes:
        img, scale = make_image(rho, dtype)
        for auto in args.auto:
            for size in args.sizes:
                png = None
                if not png_done and size == 256:
                    png, png_done = args.png, True
                times, ttd, info = time_config(img, scale, size, auto, args.warmup,
                                               args.frames, args.threads, png)
                ms = [1e3 * t for t in times]
                print(f"{dtype:8s} {f'{size}x{size}':>7s} {auto:7d} {info['nthreads']:3d} "
                      f"{info['isd']:4.1f} {info['sd']:4.1f} {min(ms):8.1f} "
                      f"{statistics.median(ms):9.1f} {max(ms):8.1f} "
                      f"{1e3*statistics.median(ttd):17.1f}", flush=True)
                if png:
                    print(f"  (saved {png})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
