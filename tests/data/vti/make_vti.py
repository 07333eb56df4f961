#!/usr/bin/env python3
"""Writes the .vti fixtures of tests/integration/ingest_vti.rs with VTK's own writer.

Each file holds the same 6x5x4 image, sample (i, j, k) = i + 10 j + 100 k + 5, placed
with origin (10, -20, 5), spacing (0.5, 0.75, 2) and a 90-degree turn about z, in every
encoding vtkXMLImageDataWriter has. Needs VTK from PyPI:
    python3 -m venv /tmp/vtkref && /tmp/vtkref/bin/pip install vtk
    /tmp/vtkref/bin/python tests/data/vti/make_vti.py
"""
import os

import vtk

HERE = os.path.dirname(os.path.abspath(__file__))


def image(scalar_type):
    img = vtk.vtkImageData()
    img.SetExtent(0, 5, 0, 4, 0, 3)
    img.SetOrigin(10, -20, 5)
    img.SetSpacing(0.5, 0.75, 2)
    img.SetDirectionMatrix(0, -1, 0, 1, 0, 0, 0, 0, 1)
    img.AllocateScalars(scalar_type, 1)
    scalars = img.GetPointData().GetScalars()
    scalars.SetName("density")
    for k in range(4):
        for j in range(5):
            for i in range(6):
                scalars.SetTuple1(i + 6 * (j + 5 * k), i + 10 * j + 100 * k + 5)
    return img


def write(name, scalar_type, mode, compressed=True, header64=False, encode=True):
    w = vtk.vtkXMLImageDataWriter()
    w.SetFileName(os.path.join(HERE, name))
    w.SetInputData(image(scalar_type))
    {"ascii": w.SetDataModeToAscii, "binary": w.SetDataModeToBinary,
     "appended": w.SetDataModeToAppended}[mode]()
    if not compressed:
        w.SetCompressorTypeToNone()
    else:
        w.SetCompressorTypeToZLib()
    if header64:
        w.SetHeaderTypeToUInt64()
    w.SetEncodeAppendedData(encode)
    assert w.Write() == 1, name


write("ascii_i16.vti", vtk.VTK_SHORT, "ascii")
write("binary_zlib_f32.vti", vtk.VTK_FLOAT, "binary")
write("binary_plain_u16_h64.vti", vtk.VTK_UNSIGNED_SHORT, "binary", compressed=False, header64=True)
write("appended_raw_f64.vti", vtk.VTK_DOUBLE, "appended", compressed=False, encode=False)
write("appended_raw_zlib_i32_h64.vti", vtk.VTK_INT, "appended", header64=True, encode=False)
write("appended_base64_i16.vti", vtk.VTK_SHORT, "appended", compressed=False)
