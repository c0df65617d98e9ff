"""Writes fixtures.vdb with OpenVDB itself (Debian python3-openvdb, OpenVDB 10) and
prints the numbers tests/integration/fixtures.rs expects. Run with a Python that has pyopenvdb:

    /usr/bin/python3 crates/vdb/tests/data/make_fixtures.py crates/vdb/tests/data/fixtures.vdb

Grids: "sphere", a narrow-band level set (inactive values +-background, so leaves and
nodes use every mask-compression case) under an affine transform; "half", a float
fog volume stored as 16-bit halves, with active tiles of 8^3 and 128^3 voxels.
"sphere_instance", an instance of "sphere" (its tree stored once) with a uniform
scale of 2. OpenVDB compresses them with Blosc (its default). (Debian's pyopenvdb has no
DoubleGrid: double trees are tested with files this crate writes, checked by
vdb_print.)
"""
import math
import struct
import sys

import pyopenvdb as vdb

out = sys.argv[1]

sphere = vdb.createLevelSetSphere(radius=5.0, center=(1.0, 2.0, 3.0), voxelSize=0.5, halfWidth=3.0)
sphere.name = "sphere"
c, s = math.cos(0.4), math.sin(0.4)
# Row-major, acting on row vectors: rows are the images of i, j, k, then the translation.
sphere.transform = vdb.createLinearTransform(
    [[0.5 * c, 0.5 * s, 0, 0], [-0.5 * s, 0.5 * c, 0, 0], [0, 0, 0.5, 0], [1.0, 2.0, 3.0, 1]]
)

half = vdb.FloatGrid(0.0)
half.name = "half"
half.saveFloatAsHalf = True
acc = half.getAccessor()
for i in range(-6, 7):
    for j in range(-6, 7):
        for k in range(0, 5):
            r = math.sqrt(i * i + j * j + (k - 2) ** 2)
            if r < 6:
                acc.setValueOn((i, j, k), 1.0 - r / 6.0 + 1e-3)
half.transform = vdb.createLinearTransform(voxelSize=0.25)

half.fill((64, 64, 64), (71, 71, 71), 0.5, True)  # one active 8^3 tile
half.fill((128, 0, 0), (255, 127, 127), 0.75, True)  # one active 128^3 tile

# An instance: shares the sphere's tree (written once), with its own transform.
instance = sphere.copy()
instance.name = "sphere_instance"
instance.transform = vdb.createLinearTransform(voxelSize=2.0)

vdb.write(out, grids=[sphere, half, instance])

def bits(v):
    return "0x%08x" % struct.unpack("<I", struct.pack("<f", v))[0]

for g in vdb.readAllGridMetadata(out):
    grid = vdb.read(out, g.name)
    acc = grid.getConstAccessor()
    total = sum(x.value * (x.max[0] - x.min[0] + 1) ** 3 for x in grid.citerOnValues())
    print(g.name, grid.activeVoxelCount(), grid.evalActiveVoxelBoundingBox(), repr(grid.background),
          "leaves", grid.leafCount(), "sum", repr(total))
    print("  world of (1,2,3):", grid.transform.indexToWorld((1, 2, 3)))
    for ijk in [(0, 0, 0), (2, 4, 16), (2, 4, 6), (0, 0, 2), (4, 1, 3), (10, 0, 2), (-5, 3, 1),
                (66, 66, 66), (200, 100, 100), (300, 0, 0), (1, 2, 3), (-3, 2, 9)]:
        v, on = acc.probeValue(ijk)
        print("  ", ijk, bits(float(v)), on, repr(v))
