#!/usr/bin/env python3
"""A lat-long test sky for voltrace and Mitsuba 3: a blue gradient (bright at the horizon,
deeper at the zenith, a grey ground) and a sun blob, written as a float32 RGB OpenEXR.

Mitsuba 3's frame: local +y up, u = atan2(x, -z) / 2 pi, v = theta / pi (voltrace's
`envmap` uses the same, with `up` rotating local +y to the world's zenith).

    python3 bench/sky/make_envmap.py OUT.exr [--width 2048] [--sun-elevation 35]
        [--sun-azimuth 60] [--sun-radiance 2e4] [--sun-radius 1.5]
"""
import argparse
import math

import numpy as np
import OpenEXR


def make(width, elevation, azimuth, sun_radiance, sun_radius_deg):
    height = width // 2
    v = (np.arange(height) + 0.5) / height
    u = (np.arange(width) + 0.5) / width
    theta = np.pi * v[:, None]
    phi = 2 * np.pi * u[None, :]
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta) * np.ones_like(phi),
                  -np.sin(theta) * np.cos(phi)], axis=-1)
    up = d[..., 1]
    t = np.clip(up, 0, 1)
    sky = np.stack([0.25 + 0.35 * (1 - t), 0.45 + 0.3 * (1 - t), 0.95 - 0.1 * (1 - t)], -1)
    ground = np.array([0.18, 0.17, 0.15])
    img = np.where(up[..., None] > 0, sky * (0.4 + 0.6 * (1 - t[..., None]) ** 0.5), ground)
    e, a = math.radians(elevation), math.radians(azimuth)
    sun = np.array([math.cos(e) * math.sin(a), math.sin(e), -math.cos(e) * math.cos(a)])
    cosg = np.clip(d @ sun, -1, 1)
    gamma = np.degrees(np.arccos(cosg))
    img = img + np.where(gamma < sun_radius_deg, sun_radiance, 0.0)[..., None] * np.array([1.0, 0.92, 0.8])
    return img.astype(np.float32), sun


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--width", type=int, default=2048)
    ap.add_argument("--sun-elevation", type=float, default=35.0)
    ap.add_argument("--sun-azimuth", type=float, default=60.0)
    ap.add_argument("--sun-radiance", type=float, default=2e4)
    ap.add_argument("--sun-radius", type=float, default=1.5)
    a = ap.parse_args()
    img, sun = make(a.width, a.sun_elevation, a.sun_azimuth, a.sun_radiance, a.sun_radius)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    channels = {"R": img[..., 0].copy(), "G": img[..., 1].copy(), "B": img[..., 2].copy()}
    with OpenEXR.File(header, channels) as f:
        f.write(a.out)
    print(f"{a.out}: {img.shape[1]} x {img.shape[0]}, sun toward {sun.round(4).tolist()} (map frame)")


if __name__ == "__main__":
    main()
