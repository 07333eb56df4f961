#!/usr/bin/env python3
"""Writes the compressed DICOM series of tests/integration/ingest_dicom.rs with pydicom:
RLE Lossless (pydicom's own encoder, 16-bit, rescaled to HU) and JPEG Baseline (8-bit,
each slice encoded by Pillow and encapsulated), six 16x12 axial slices each, zipped, in
shuffled order. Sample (i, j, k) is 40 + 3 i + 5 j + 20 k before rescaling.
    python3 -m venv /tmp/dcmref && /tmp/dcmref/bin/pip install pydicom pillow numpy
    /tmp/dcmref/bin/python tests/data/dicom/make_dicom.py
"""
import io
import os
import zipfile

import numpy as np
from PIL import Image
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.encaps import encapsulate
from pydicom.uid import (CTImageStorage, ExplicitVRLittleEndian, JPEGBaseline8Bit,
                         RLELossless, generate_uid)

HERE = os.path.dirname(os.path.abspath(__file__))
NX, NY, NZ = 16, 12, 6


def values(k):
    j, i = np.mgrid[0:NY, 0:NX]
    return 40 + 3 * i + 5 * j + 20 * k


def slice_dataset(k, bits, series):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = CTImageStorage
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = CTImageStorage
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.SeriesInstanceUID = series
    ds.Modality = "CT"
    ds.InstanceNumber = k + 1
    ds.ImagePositionPatient = [-10.0, 20.0, 2.5 * k]
    ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    ds.PixelSpacing = [0.75, 0.5]
    ds.SliceThickness = 2.5
    ds.Rows, ds.Columns = NY, NX
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = bits
    ds.BitsStored = bits
    ds.HighBit = bits - 1
    ds.PixelRepresentation = 0
    ds.RescaleSlope = 2
    ds.RescaleIntercept = -1024
    return ds


def write(name, encode):
    series = generate_uid()
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for k in [3, 0, 5, 1, 4, 2]:
            buf = io.BytesIO()
            encode(k, series).save_as(buf, enforce_file_format=True)
            z.writestr(f"slice{k}.dcm", buf.getvalue())
    with open(os.path.join(HERE, name), "wb") as f:
        f.write(out.getvalue())


def rle(k, series):
    ds = slice_dataset(k, 16, series)
    arr = values(k).astype(np.uint16)
    ds.PixelData = arr.tobytes()
    ds.compress(RLELossless, arr, encoding_plugin="pydicom")
    return ds


def jpeg(k, series):
    ds = slice_dataset(k, 8, series)
    frame = io.BytesIO()
    Image.fromarray(values(k).astype(np.uint8), mode="L").save(frame, "JPEG", quality=95)
    ds.file_meta.TransferSyntaxUID = JPEGBaseline8Bit
    ds.PixelData = encapsulate([frame.getvalue()])
    ds["PixelData"].VR = "OB"
    ds.LossyImageCompression = "01"
    return ds


write("rle_lossless.zip", rle)
write("jpeg_baseline.zip", jpeg)
