#!/usr/bin/env python3
"""Writes NIfTI test files with nibabel and, beside each, the same volume as NRRD in LPS.

    make_nifti_cases.py OUTDIR            the small synthetic cases (see CASES)
    make_nifti_cases.py OUTDIR CTHEAD.nhdr the CThead as cthead.nii.gz (+ cthead_lps.nrrd)

Each case NAME gives OUTDIR/NAME.<ext> (the NIfTI file) and, for cases fwvr must read,
OUTDIR/NAME_lps.nrrd: float32 voxels as nibabel reads them (scl_slope/scl_inter applied) and
the NIfTI transform that should win (by ITK's rule, named per case, not computed from fwvr's
rule) converted from RAS to LPS by flipping world x and y. nibabel is an implementation of
NIfTI independent of the NIfTI C library fwvr reads with, so the pair checks the reader.
OUTDIR/cases.txt lists "NAME FILE WINNER" per line (WINNER: qform, sform or error).
"""
import gzip
import math
import struct
import sys
from pathlib import Path

import nibabel as nib
import numpy as np

DIMS = (20, 24, 16)  # x, y, z (nibabel arrays are indexed [x, y, z])
ZOOMS = (0.8, 1.1, 1.7)  # anisotropic spacing


def rotation(axis, degrees):
    a = np.asarray(axis, float)
    a /= np.linalg.norm(a)
    t = math.radians(degrees)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * (k @ k)


def affine(rot, zooms, offset):
    a = np.eye(4)
    a[:3, :3] = rot @ np.diag(zooms)
    a[:3, 3] = offset
    return a


def field():
    """A smooth volume without symmetry (a flipped axis changes every image)."""
    i, j, k = np.meshgrid(*[np.arange(n, dtype=float) for n in DIMS], indexing="ij")
    blob = np.exp(-((i - 7) ** 2 / 18 + (j - 13) ** 2 / 40 + (k - 5) ** 2 / 12))
    return 900 * blob + 4 * i + 2 * j + k


def write_nrrd_lps(path, data_xyz, ras_affine):
    """data_xyz: float array [x, y, z]; ras_affine: the winning voxel-to-RAS affine."""
    lps = np.diag([-1.0, -1.0, 1.0, 1.0]) @ ras_affine
    cols = " ".join("(%r,%r,%r)" % tuple(float(v) for v in lps[:3, c]) for c in range(3))
    header = (
        "NRRD0004\ntype: float\ndimension: 3\nspace: left-posterior-superior\n"
        "sizes: %d %d %d\nspace directions: %s\nspace origin: (%r,%r,%r)\n"
        "endian: little\nencoding: raw\n\n"
        % (data_xyz.shape + (cols,) + tuple(float(v) for v in lps[:3, 3]))
    )
    body = np.asarray(data_xyz, "<f4").ravel(order="F").tobytes()  # x fastest
    Path(path).write_bytes(header.encode() + body)


def save(img, path, qform=None, qcode=0, sform=None, scode=0):
    img.set_qform(qform, code=qcode) if qform is not None else img.set_qform(None, code=0)
    img.set_sform(sform, code=scode) if sform is not None else img.set_sform(None, code=0)
    nib.save(img, str(path))


def patch_scaling(path, slope, inter):
    """scl_slope/scl_inter of an uncompressed NIfTI-1 file (offsets 112, 116), set after
    nibabel wrote it, since nibabel picks its own scaling when it writes an array."""
    raw = bytearray(Path(path).read_bytes())
    raw[112:120] = struct.pack("<ff", slope, inter)
    Path(path).write_bytes(bytes(raw))


def winner_affine(path, winner):
    """The winning transform as stored in the file (float32 fields), read back by nibabel."""
    hdr = nib.load(str(path)).header
    return hdr.get_qform() if winner == "qform" else hdr.get_sform()


def synthetic(out):
    f = field()
    a_oblique = affine(rotation((1, 2, 3), 25), ZOOMS, (-7.5, 12.25, -30.0))
    b_oblique = affine(rotation((-2, 1, 0.5), 40), ZOOMS, (10.0, -4.0, 21.5))
    ras = affine(np.eye(3), ZOOMS, (-3.0, 5.0, 8.0))
    cases = []

    def case(name, fname, data, winner, make):
        path = out / fname
        make(path, data)
        cases.append((name, fname, winner))
        if winner in ("qform", "sform"):
            read = nib.load(str(path))
            vals = np.asarray(read.get_fdata(dtype=np.float64))
            vals = vals.reshape(vals.shape[:3])
            write_nrrd_lps(out / (name + "_lps.nrrd"), vals, winner_affine(path, winner))

    def nifti1(dtype, qform=None, qcode=0, sform=None, scode=0, cls=nib.Nifti1Image):
        def make(path, data):
            img = cls(data.astype(dtype), np.eye(4))
            img.header.set_data_dtype(dtype)
            img.header.set_zooms(ZOOMS + img.header.get_zooms()[3:])
            save(img, path, qform, qcode, sform, scode)

        return make

    # qform only, oblique, anisotropic, int16 with scl_slope 2 / scl_inter -100 (plain .nii).
    def qform_scaled(path, data):
        nifti1(np.int16, a_oblique, 1)(path, data)
        patch_scaling(path, 2.0, -100.0)

    case("qform_scaled", "qform_scaled.nii", np.round(f / 2), "qform", qform_scaled)
    # sform only (aligned), oblique, float32, gzipped.
    case("sform_gz", "sform_gz.nii.gz", f, "sform", nifti1(np.float32, None, 0, b_oblique, 2))
    # Both, different: sform_code 1 (scanner) wins.
    case("both_scanner", "both_scanner.nii.gz", np.round(f), "sform",
         nifti1(np.uint16, a_oblique, 1, b_oblique, 1))
    # Both, different: sform_code 2 (aligned) with a known qform: the qform wins.
    case("both_aligned", "both_aligned.nii", np.round(f), "qform", nifti1(np.int32, a_oblique, 1, b_oblique, 2))
    # RAS-aligned data (identity rotation): LPS direction diag(-1, -1, 1).
    case("ras", "ras.nii", np.round(f / 4), "sform", nifti1(np.uint8, ras, 1, ras, 1))
    # NIfTI-2, float64.
    case("nifti2", "nifti2.nii", f, "sform", nifti1(np.float64, a_oblique, 1, a_oblique, 1, nib.Nifti2Image))
    # A .hdr/.img pair.
    case("pair", "pair.hdr", np.round(f), "qform", nifti1(np.int16, b_oblique, 1, None, 0, nib.Nifti1Pair))
    # 4-D with one volume: accepted.
    case("singleton4d", "singleton4d.nii", f[..., np.newaxis], "sform",
         nifti1(np.float32, a_oblique, 1, a_oblique, 1))
    # Refused: a series of three volumes; a sheared sform without a qform.
    case("series4d", "series4d.nii", np.stack([f, f, f], axis=3), "error", nifti1(np.float32, a_oblique, 1))
    sheared = a_oblique.copy()
    sheared[0, 1] += 0.5
    case("sheared", "sheared.nii", f, "error", nifti1(np.float32, None, 0, sheared, 2))
    (out / "cases.txt").write_text("".join("%s %s %s\n" % c for c in cases))


def cthead(out, nhdr):
    """The CThead (uint16, LPS directions diag(1, 1, -2), origin (-127.5, -127.5, 112)) as
    NIfTI: RAS affine = diag(-1, -1, 1) · the LPS one, int16 voxels, gzipped."""
    text = Path(nhdr).read_text()
    raw_name = [l.split(":", 1)[1].strip() for l in text.splitlines() if l.startswith("data file")][0]
    with gzip.open(Path(nhdr).parent / raw_name, "rb") as fh:
        data = np.frombuffer(fh.read(), "<u2").reshape(113, 256, 256).transpose(2, 1, 0)  # [x, y, z]
    lps = np.array([[1, 0, 0, -127.5], [0, 1, 0, -127.5], [0, 0, -2, 112], [0, 0, 0, 1]], float)
    ras = np.diag([-1.0, -1.0, 1.0, 1.0]) @ lps
    img = nib.Nifti1Image(data.astype(np.int16), ras)
    img.header.set_data_dtype(np.int16)
    save(img, out / "cthead.nii.gz", ras, 1, ras, 1)
    write_nrrd_lps(out / "cthead_lps.nrrd", data.astype(np.float32), ras)


if __name__ == "__main__":
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    if len(sys.argv) > 2:
        cthead(out, sys.argv[2])
    else:
        synthetic(out)
