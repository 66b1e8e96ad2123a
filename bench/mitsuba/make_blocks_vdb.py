#!/usr/bin/env python3
"""Write out/blocks.vdb: a coarse 6x6x6 grid of random 0/1 densities (seeded),
voxel size 0.25, with an index offset, so that a half-voxel misregistration of
the grid is visible (the cloud is too smooth to show it)."""
import os
import sys
import numpy as np
import pyopenvdb as vdb
out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "out", "blocks.vdb")
rng = np.random.default_rng(7)
a = (rng.random((6, 6, 6)) < 0.5).astype(np.float32)
g = vdb.FloatGrid()
g.name = "density"
g.copyFromArray(a, ijk=(-3, 2, -1))
g.transform = vdb.createLinearTransform(voxelSize=0.25)
vdb.write(out, grids=[g])
