#!/usr/bin/python3
"""Writes small DICOM CT series made from the repository's CT heads, for tests/test_dicom.cpp.

Usage: make_dicom_series.py CTHEAD.raw.gz OUTDIR

The source is the Stanford CThead (256x256x113 uint16, x fastest; its NRRD header gives
space directions (1,0,0) (0,1,0) (0,0,-2), origin (-127.5,-127.5,112), LPS). Every 4th voxel
in x and y of slices 24..87 (64 slices) is kept: a 64x64x64 volume with spacing (4, 4, 2)
and the same directions, so voxel (i, j, k) of the subsample is CThead voxel (4i, 4j, 24+k),
at world o + (4i, 4j, -2(24+k)) with o = (-127.5, -127.5, 112).

Series written (one directory each, files named in *stored* order so that sorting by name
would be wrong where it matters):
  plain/      IOP (1,0,0,0,1,0): normal +z, so slices sort against the stored order (slice
              order reversed vs IPP); intercept 0: voxels equal the NRRD's.
  hu/         as plain with RescaleIntercept -1024 (stored = value + 1024).
  negx/       IOP row direction (-1,0,0): columns stored right to left; normal -z.
  subsample.npy  the 64^3 subsample in NRRD index order (z, y, x), float32, for reference.
Bad series (each must be refused):
  gap/        slice 20 moved 0.5 mm (non-uniform spacing);  missing/  slice 30 removed;
  sizes/      one slice 32x32;  orient/  one slice with another IOP;  tilt/  IPP stepping
  sideways (gantry tilt);  mr/  modality MR;  multi/  plain plus a 2-frame object.
  two/        two series (plain's slices under two SeriesInstanceUIDs).
"""
import gzip
import os
import sys

import numpy as np
import pydicom
from pydicom.dataset import FileDataset, FileMetaDataset
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

CT_IMAGE = "1.2.840.10008.5.1.4.1.1.2"


def subsample(path):
    raw = gzip.open(path).read()
    v = np.frombuffer(raw, "<u2").reshape(113, 256, 256)
    return np.ascontiguousarray(v[24:88, ::4, ::4]).astype(np.uint16)  # (z, y, x) 64^3


def write_slice(path, pixels, ipp, iop, series_uid, study_uid, k, intercept=0.0, modality="CT", frames=1):
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = CT_IMAGE
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = FileDataset(path, {}, file_meta=meta, preamble=b"\0" * 128)
    ds.SOPClassUID = CT_IMAGE
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.Modality = modality
    ds.StudyInstanceUID = study_uid
    ds.SeriesInstanceUID = series_uid
    ds.SeriesDescription = "fwvr test " + os.path.basename(os.path.dirname(path))
    ds.PatientName = "Test^CThead"
    ds.InstanceNumber = k + 1
    ds.ImagePositionPatient = [float(x) for x in ipp]
    ds.ImageOrientationPatient = [float(x) for x in iop]
    ds.PixelSpacing = [4.0, 4.0]
    ds.SliceThickness = 2.0
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    if frames > 1:
        ds.NumberOfFrames = frames
        pixels = np.stack([pixels] * frames)
    ds.Rows, ds.Columns = pixels.shape[-2:]
    ds.BitsAllocated = 16
    ds.BitsStored = 16
    ds.HighBit = 15
    ds.PixelRepresentation = 0
    ds.RescaleIntercept = intercept
    ds.RescaleSlope = 1.0
    ds.is_little_endian = True
    ds.is_implicit_VR = False
    ds.PixelData = np.ascontiguousarray(pixels, dtype="<u2").tobytes()
    ds.save_as(path, write_like_original=False)


def series(out, name, vol, negx=False, intercept=0.0, edit=None, uids=None):
    d = os.path.join(out, name)
    os.makedirs(d, exist_ok=True)
    study = generate_uid()
    uid = generate_uid()
    o = np.array([-127.5, -127.5, 112.0])
    for k in range(vol.shape[0]):
        img = vol[k]
        ipp = o + np.array([0.0, 0.0, -2.0 * (24 + k)])
        iop = [1, 0, 0, 0, 1, 0]
        if negx:  # pixel (0, 0) is the subsample's column 63
            img = img[:, ::-1]
            ipp = ipp + np.array([4.0 * 63, 0, 0])
            iop = [-1, 0, 0, 0, 1, 0]
        stored = (img.astype(np.int32) - int(intercept)).astype(np.uint16)
        kw = dict(intercept=intercept)
        s_uid = uid if uids is None else uids[k % len(uids)]
        if edit:
            r = edit(k, stored, ipp, iop, kw)
            if r is None:
                continue
            stored, ipp, iop = r
        write_slice(os.path.join(d, "slice%03d.dcm" % k), stored, ipp, iop, s_uid, study, k, **kw)


def main():
    src, out = sys.argv[1], sys.argv[2]
    vol = subsample(src)
    os.makedirs(out, exist_ok=True)
    np.save(os.path.join(out, "subsample.npy"), vol.astype(np.float32))
    series(out, "plain", vol)
    series(out, "hu", vol, intercept=-1024.0)
    series(out, "negx", vol, negx=True)
    small = vol[:8]  # the bad series need only a few slices

    def moved(k, s, ipp, iop, kw):
        return s, ipp + (np.array([0, 0, 0.5]) if k == 4 else 0), iop

    def dropped(k, s, ipp, iop, kw):
        return None if k == 4 else (s, ipp, iop)

    def resized(k, s, ipp, iop, kw):
        return (s[:32, :32] if k == 4 else s), ipp, iop

    def turned(k, s, ipp, iop, kw):
        return s, ipp, ([0, 1, 0, 1, 0, 0] if k == 4 else iop)

    def tilted(k, s, ipp, iop, kw):
        return s, ipp + np.array([0, 0.5 * k, 0]), iop

    def mr(k, s, ipp, iop, kw):
        kw["modality"] = "MR"
        return s, ipp, iop

    def multi(k, s, ipp, iop, kw):
        if k == 4:
            kw["frames"] = 2
        return s, ipp, iop

    for name, edit in [("gap", moved), ("missing", dropped), ("sizes", resized), ("orient", turned),
                       ("tilt", tilted), ("mr", mr), ("multi", multi)]:
        series(out, name, small, edit=edit)
    series(out, "two", small, uids=[generate_uid(), generate_uid()])


if __name__ == "__main__":
    main()
