#!/usr/bin/python3
"""The CThead as one float32 MetaImage (.mha), the input of bench/process_bench.py and bench/known_views_bench.py:
plastimatch reads MetaImage, and one uncompressed float32 file makes the volume load a plain read for every tool.

usage: cthead_mha.py DATA_DIR OUT.mha

Reads DATA_DIR/ct_head_cthead_stanford_256x256x113_uint16le.nhdr (a detached NRRD header, raw or gzip payload;
docs/data.md) and writes its voxels as stored, spacing from the header's space directions, the identity direction
and the Offset that puts the volume's centre at the world origin, as bench/study_peers.cpp writes it.
"""
import array
import gzip
import math
import os
import sys

HEAD = "ct_head_cthead_stanford_256x256x113_uint16le.nhdr"
# NRRD types -> array module codes
TYPES = {"uint16": "H", "ushort": "H", "int16": "h", "short": "h", "uint8": "B", "int8": "b", "float": "f"}


def read_nhdr(path):
    fields = {}
    with open(path) as f:
        for line in f:
            if ":" in line and not line.startswith("#"):
                k, v = line.split(":", 1)
                fields[k.strip()] = v.strip()
    dims = [int(x) for x in fields["sizes"].split()]
    dirs = [[float(c) for c in d.strip("()").split(",")] for d in fields["space directions"].split()]
    spacing = [math.sqrt(sum(c * c for c in d)) for d in dirs]
    data = os.path.join(os.path.dirname(path), fields["data file"])
    opener = gzip.open if fields.get("encoding") == "gzip" else open
    voxels = array.array(TYPES[fields["type"]])
    with opener(data, "rb") as f:
        voxels.frombytes(f.read())
    if (fields.get("endian", "little") == "little") != (sys.byteorder == "little"):
        voxels.byteswap()
    if len(voxels) != dims[0] * dims[1] * dims[2]:
        sys.exit(f"cthead_mha: {data}: {len(voxels)} voxels, the header says {dims}")
    return array.array("f", voxels), dims, spacing  # x fastest, as stored


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__.split("\n\n")[1])
    path = os.path.join(sys.argv[1], HEAD)
    if not os.path.isfile(path):
        sys.exit(f"cthead_mha: {path} not found (docs/data.md says where to get it)")
    vol, dims, spacing = read_nhdr(path)
    offset = [-(n - 1) / 2 * s for n, s in zip(dims, spacing)]
    header = ("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
              "CompressedData = False\nTransformMatrix = 1 0 0 0 1 0 0 0 1\n"
              f"Offset = {' '.join(f'{o:.17g}' for o in offset)}\nCenterOfRotation = 0 0 0\n"
              f"AnatomicalOrientation = RAI\nElementSpacing = {' '.join(f'{s:.17g}' for s in spacing)}\n"
              f"DimSize = {' '.join(map(str, dims))}\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n")
    tmp = sys.argv[2] + ".tmp"
    with open(tmp, "wb") as f:
        if sys.byteorder != "little":
            vol.byteswap()
        f.write(header.encode() + vol.tobytes())
    os.replace(tmp, sys.argv[2])


if __name__ == "__main__":
    main()
