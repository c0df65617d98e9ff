#!/usr/bin/env python3
"""Noise of 8 x 8 block means from two renders that differ only in the seed (no reference
needed): the RMS of (A - B) / 2 over the blocks is noise / sqrt(2); printed relative to
the mean of A and B, and times sqrt(spp) (the error constant: block error ~ C / sqrt(spp)).
As bench/msf/seedpair.py, but normalized by the pair's own mean, for any scene.

    python3 bench/sky/seedpair.py A.exr B.exr SPP [--block 8]
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from block_compare import blocks, load  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("a")
ap.add_argument("b")
ap.add_argument("spp", type=int)
ap.add_argument("--block", type=int, default=8)
args = ap.parse_args()
a, _ = load(args.a)
b, _ = load(args.b)
ba, bb = blocks(a, args.block), blocks(b, args.block)
mean = 0.5 * (ba.mean() + bb.mean())
noise = np.sqrt(((ba - bb) ** 2).mean() / 2) / mean
print(f"{os.path.basename(args.a)} vs {os.path.basename(args.b)}: block-mean noise {noise:.4f} "
      f"(relative RMSE of one render), x sqrt(spp) = {noise * np.sqrt(args.spp):.3f}; mean A/B {ba.mean() / bb.mean():.4f}")
