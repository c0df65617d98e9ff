#!/usr/bin/env python3
"""Block-by-block agreement of two equal-size renders that both carry a `variance` layer
(the variance of each pixel's mean): at 32 x 32 a pixel is the mean of an 8 x 8 block of
the 256 x 256 image. Per pixel and channel, z = (test - ref) / sqrt(var_test + var_ref)
(pixels where both variances are 0, black background, are left out). Prints, per channel:
the mean z (a bias shows as a mean away from 0; its standard error is 1/sqrt(n)), the RMS
of z (about 1 when the images agree and the variances are right), the fractions within
2 and 3 sigma, the fractions expected for that (below), and the image-mean ratio
test / ref with its standard error (from the variance layers). The three channels of
a coloured scene are correlated: they are not three independent tests.

Expected fractions: a variance made from N independent renders (bench/msf/combine.py)
is itself noisy (N - 1 degrees of freedom), so z is wider than a unit normal (Student's
t for 7 degrees of freedom has 91.4 % within 2 and 98.0 % within 3). `--dof-test` and
`--dof-ref` give each variance's degrees of freedom (0: exact, the default, right for
voltrace's per-sample variance at many spp); the expected fractions are then drawn by
Monte Carlo over the blocks' actual variances.

Background: where the camera sees the sky or map through thin cloud, a block's noise is
tiny and the renderers' different texel lookups (voltrace nearest, Mitsuba bilinear,
which leaks light a fraction of a texel below the horizon) give z far above noise that
has nothing to do with the scattered light. `--bg TEST_BG REF_BG` (the same camera, no
medium, equal size; noise-free enough) subtracts (1 - alpha_ref) (TEST_BG - REF_BG) from
TEST, alpha_ref the reference's alpha (voltrace: 1 - transmittance). `--min-alpha A`
keeps only blocks whose reference alpha is at least A.

`--pooled-test-variance`: a variance from few renders of a skewed (forward-scattering)
estimator is correlated with their mean (a render with a rare bright path raises both),
which pulls the mean z below 0 with no bias in the image. This replaces the test's
variance by k x the reference's, k = sum var_test / sum var_ref over the kept blocks,
which takes that correlation out (then use --dof-test 0).

    python3 bench/sky/zcompare.py TEST.exr REF.exr [--dof-test 7] [--dof-ref 0]
        [--bg TEST_BG.exr REF_BG.exr] [--min-alpha 0.1]
"""
import argparse
import os
import sys

import numpy as np
import OpenEXR

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from block_compare import load  # noqa: E402


def expected(vt, vr, dof_t, dof_r, reps=4000, seed=1):
    """Fractions of |z| < 2 and < 3 when the images agree, z made with estimated variances."""
    rng = np.random.default_rng(seed)
    n = vt.size
    z = rng.standard_normal((reps, n))
    et = vt * (rng.chisquare(dof_t, (reps, n)) / dof_t if dof_t > 0 else 1.0)
    er = vr * (rng.chisquare(dof_r, (reps, n)) / dof_r if dof_r > 0 else 1.0)
    z = z * np.sqrt((vt + vr) / (et + er))
    a = np.abs(z)
    return (a < 2).mean(), (a < 3).mean()


def load_alpha(path):
    for part in OpenEXR.File(path).parts:
        for name, ch in part.channels.items():
            if name == "RGBA":
                return np.asarray(ch.pixels, dtype=np.float64)[..., 3]
            if name == "A":
                return np.asarray(ch.pixels, dtype=np.float64)
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("test")
    ap.add_argument("reference")
    ap.add_argument("--dof-test", type=int, default=0)
    ap.add_argument("--dof-ref", type=int, default=0)
    ap.add_argument("--bg", nargs=2, metavar=("TEST_BG", "REF_BG"))
    ap.add_argument("--min-alpha", type=float, default=0.0)
    ap.add_argument("--pooled-test-variance", action="store_true")
    a = ap.parse_args()
    t, tv = load(a.test)
    r, rv = load(a.reference)
    alpha = load_alpha(a.reference)
    keep = np.ones(r.shape[:2], bool)
    if a.bg or a.min_alpha > 0:
        if alpha is None:
            raise SystemExit(f"{a.reference}: no alpha")
        keep = alpha >= a.min_alpha
    if a.bg:
        bt, _ = load(a.bg[0])
        br, _ = load(a.bg[1])
        d = (1 - alpha)[..., None] * (bt - br)
        print(f"background correction: RMS {np.sqrt((d ** 2).mean()) / r.mean():.4f} of the image mean, "
              f"mean {d.mean() / r.mean():+.5f}")
        t = t - d
    if tv is None or rv is None:
        raise SystemExit("both images need a variance layer")
    if t.shape != r.shape:
        raise SystemExit(f"sizes {t.shape[:2]} and {r.shape[:2]} differ")
    names = "RGB"
    grey = np.allclose(t[..., 0], t[..., 1]) and np.allclose(t[..., 0], t[..., 2]) \
        and np.allclose(r[..., 0], r[..., 2])
    chans = [0] if grey else [0, 1, 2]
    for c in chans:
        x, y, vx, vy = t[..., c].ravel(), r[..., c].ravel(), tv[..., c].ravel(), rv[..., c].ravel()
        m = ((vx + vy) > 0) & keep.ravel()
        if a.pooled_test_variance:
            k = vx[m].sum() / vy[m].sum()
            print(f"{names[c] if not grey else 'grey'}: test variance = {k:.3f} x reference variance")
            vx = k * vy
        z = (x[m] - y[m]) / np.sqrt(vx[m] + vy[m])
        n = z.size
        ratio = x.sum() / y.sum()
        se = ratio * np.sqrt(vx.sum() / x.sum() ** 2 + vy.sum() / y.sum() ** 2)
        e2, e3 = expected(vx[m], vy[m], a.dof_test, a.dof_ref)
        # combined standard error of a block, relative to the image mean
        cse = np.sqrt((vx + vy).mean()) / y.mean()
        label = "grey" if grey else names[c]
        print(f"{label}: {n} blocks; mean z {z.mean():+.3f} (+- {1 / np.sqrt(n):.3f}), RMS z {np.sqrt((z ** 2).mean()):.3f}; "
              f"|z|<2 {(np.abs(z) < 2).mean():.3f} (expected {e2:.3f}), |z|<3 {(np.abs(z) < 3).mean():.3f} "
              f"(expected {e3:.3f}); max |z| {np.abs(z).max():.2f}; mean test/ref {ratio:.4f} +- {se:.4f}; "
              f"combined standard error per block / image mean {cse:.4f}")


if __name__ == "__main__":
    main()
