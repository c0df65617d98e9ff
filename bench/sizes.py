#!/usr/bin/env python3
"""Production sizes (issue 25): file, load, memory and render costs of 1/f noise clouds
from 128^3 to 512^3 voxels, beside OpenVDB's own tools on the same files.

For each N the cloud is `voltrace noise --dims N,N,N -o nN.vdb` (the default shaping:
an ellipsoid envelope, threshold 0.9, so about 10% of the box is active at every N),
a unit box in the world. From N = 2048 (`--tiled-from`) the cloud is made tile by tile
(`--synthesis tiled`, one FFT over 2048^3 would hold 137 GB) with beta 4.5, whose
smoother noise fills its leaves (80% at 512^3 against 37% at the default 3.4) so the
density fits in memory, and threshold 0.8, so that 10% of the box is active;
`VOLTRACE_MAX_VOXELS` is raised for that generation only. Each cloud is rendered at 512 x 512 from the same camera,
sun at (1, -0.5, 1), kappa 64, albedo 0.99, HG g = 0.85, with the renderers' defaults:

- load: `voltrace render` of a 1 x 1 image (path, 1 spp): the whole process;
- single_scatter at 1 spp (one ray a pixel, as vdb_render), single_scatter and p1 at
  their default spp (4), path at 16 spp: the whole process;
- OpenVDB: `vdb_print -stats` (reads every leaf: active voxels, footprint, time) and
  `vdb_render` of the same view at half-voxel steps (voltrace's default step) and at
  its default steps (1 voxel, shadow 3).

Then the growth exponent of each cost with voxels (least squares of log cost on log
voxels over the sizes) and, on the 256^3 cloud, with pixels (256^2 to 1024^2).

    python3 bench/sizes.py [--sizes 128,256,512] [--out target/sizes] [--no-vdb-render]

Wall seconds and peak resident memory come from GNU time (`/usr/bin/time`). Files are
kept in --out and reused. Standard library only.
"""

import argparse
import math
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCENE = """[render]
integrator = "{integrator}"
width = {size}
height = {size}
{spp}
[camera]
type = "perspective"
position = [0.5, -1.6, 0.5]
look_at = [0.5, 0.5, 0.5]
up = [0.0, 0.0, 1.0]
fov = 40.0

[[light]]
type = "directional"
direction = [1.0, -0.5, 1.0]
irradiance = 3.0

[[medium]]
kappa = 64.0
albedo = 0.99
phase = {{ type = "hg", g = 0.85 }}
density = {{ type = "vdb", file = "{vdb}" }}
"""

TO_LIGHT = [v / 1.5 for v in (1.0, -0.5, 1.0)]
TIME = re.compile(r"^TIME ([\d.]+) ([\d.]+) ([\d.]+) (\d+)$", re.M)
RENDER = re.compile(r" in ([\d.]+) s \(light pass ([\d.]+) s, eye pass ([\d.]+) s")
SOLVE = re.compile(r"p1 solve ([\d.]+) s on (\d+) x (\d+) x (\d+)")
VDB_RENDER = re.compile(r"ray-tracing.*?completed in ([0-9.e+-]+) sec", re.S)


def timed(cmd, timeout=7200, env=None):
    """(wall s, CPU s, peak MB, output) of a command run under GNU time."""
    p = subprocess.run(["/usr/bin/time", "-f", "TIME %e %U %S %M"] + cmd, cwd=ROOT,
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       timeout=timeout, env=env)
    m = TIME.search(p.stdout)
    if p.returncode != 0 or not m:
        sys.exit(f"failed ({p.returncode}): {' '.join(cmd)}\n{p.stdout[-2000:]}")
    wall, user, sys_, kb = m.groups()
    return float(wall), float(user) + float(sys_), int(kb) / 1024.0, p.stdout


def fit(xs, ys):
    """The slope of log y on log x (least squares)."""
    lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="128,256,512")
    ap.add_argument("--out", default="target/sizes")
    ap.add_argument("--voltrace", default="target/release/voltrace")
    ap.add_argument("--no-vdb-render", action="store_true")
    ap.add_argument("--tiled-from", type=int, default=2048,
                    help="make clouds of this size and larger tile by tile (beta 4.5, threshold 0.8)")
    ap.add_argument("--no-pixels", action="store_true", help="skip the pixel exponents")
    ap.add_argument("--pixels-size", type=int, default=256,
                    help="the cloud rendered at 256^2 ... 1024^2 for the pixel exponents")
    a = ap.parse_args()
    out = os.path.join(ROOT, a.out)
    os.makedirs(out, exist_ok=True)
    exe = os.path.join(ROOT, a.voltrace)
    sizes = [int(s) for s in a.sizes.split(",")]
    vdb_print = shutil.which("vdb_print")
    vdb_render = None if a.no_vdb_render else shutil.which("vdb_render")
    say = lambda s="": print(s, flush=True)
    say(f"voltrace sizes: {time.strftime('%Y-%m-%d %H:%M')} on {os.cpu_count()} cores, "
        f"load average {os.getloadavg()[0]:.2f}")

    def scene(n, integrator, size=512, spp=None):
        path = os.path.join(out, f"n{n}_{integrator}_{size}.toml")
        with open(path, "w") as f:
            f.write(SCENE.format(integrator=integrator, size=size, vdb=f"n{n}.vdb",
                                 spp=f"spp = {spp}" if spp else ""))
        return path

    rows = []
    for n in sizes:
        vdb = os.path.join(out, f"n{n}.vdb")
        if not os.path.exists(vdb):
            cmd = [exe, "noise", "--dims", f"{n},{n},{n}", "-o", vdb]
            env = None
            if n >= a.tiled_from:
                cmd += ["--synthesis", "tiled", "--beta", "4.5", "--threshold", "0.8"]
                env = dict(os.environ, VOLTRACE_MAX_VOXELS=str(n ** 3))
            wall, _, mb, _ = timed(cmd, env=env)
            say(f"  made n{n}.vdb in {wall:.1f} s, {mb:.0f} MB peak")
        row = {"n": n, "file_mb": os.path.getsize(vdb) / 1e6}
        if vdb_print:
            wall, cpu, mb, text = timed([vdb_print, "-stats", vdb])
            active = re.search(r"Number of active voxels:\s+([\d,]+)", text)
            actual = re.search(r"Actual:\s+([\d.]+) ([KMG])B", text)
            row["vdb_print"] = (wall, mb)
            row["active"] = int(active.group(1).replace(",", "")) if active else 0
            unit = {"K": 1e-3, "M": 1.0, "G": 1e3}
            row["openvdb_mb"] = float(actual.group(1)) * unit[actual.group(2)] if actual else 0.0
        load = scene(n, "path", size=1, spp=1)
        row["load"] = min((timed([exe, "render", load, "-o", os.path.join(out, "load.exr"),
                                  "--force", "-q"])[0::2] for _ in range(3)))
        for key, integrator, spp in [("ss1", "single_scatter", 1), ("single_scatter", "single_scatter", None),
                                     ("p1", "p1", None), ("path", "path", 16)]:
            wall, cpu, mb, text = timed([exe, "render", scene(n, integrator, spp=spp), "-o",
                                         os.path.join(out, f"n{n}_{key}.exr"), "--force"])
            r = RENDER.search(text)
            s = SOLVE.search(text)
            row[key] = {"wall": wall, "cpu": cpu, "mb": mb,
                               "render": float(r.group(1)) if r else wall,
                               "light": float(r.group(2)) if r else 0.0,
                               "eye": float(r.group(3)) if r else 0.0,
                               "solve": f"{float(s.group(1)):.2f} s on {s.group(2)}^3" if s else ""}
            say(f"  n{n} {key}: {wall:.2f} s wall, {cpu:.1f} CPU s, {mb:.0f} MB peak"
                + (f" (render {r.group(1)} s: light pass {r.group(2)} s, eye pass {r.group(3)} s)" if r else "")
                + (f", p1 solve {row[key]['solve']}" if s else ""))
        if vdb_render:
            for label, step, shadow in [("half", 0.5, 0.5), ("default", 1.0, 3.0)]:
                mu = 64.0 / n
                e = 3.0 / (4.0 * math.pi)
                cmd = [vdb_render, vdb, os.path.join(out, f"n{n}_vdb_{label}.exr"),
                       "-res", "512x512", "-translate", "0.5,-1.6,0.5", "-lookat", "0.5,0.5,0.5",
                       "-up", "0,0,1", "-fov", "40",
                       "-light", ",".join(f"{v:.9g}" for v in TO_LIGHT + [e, e, e]),
                       "-scatter", f"{0.99 * mu:.9g}", "-absorb", f"{0.01 * mu:.9g}", "-gain", "0",
                       "-step", str(step), "-shadowstep", str(shadow), "-compression", "none", "-v"]
                wall, cpu, mb, text = timed(cmd)
                m = VDB_RENDER.search(text)
                row[f"vdb_{label}"] = {"wall": wall, "mb": mb,
                                        "render": float(m.group(1)) if m else wall}
                say(f"  n{n} vdb_render {label} steps: {wall:.1f} s wall, {mb:.0f} MB peak")
        rows.append(row)

    say("\n| N^3 | active voxels | file | vdb_print -stats | voltrace load (peak) | "
        "OpenVDB footprint | single_scatter 1 spp | single_scatter 4 spp | p1 4 spp | path 16 spp | "
        "vdb_render 0.5 / default steps | SS 1 spp vs vdb_render at 0.5 |")
    say("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        vp = r.get("vdb_print", (0, 0))
        vh, vd = r.get("vdb_half"), r.get("vdb_default")
        ss = r["ss1"]
        say(f"| {r['n']}^3 | {r.get('active', 0) / 1e6:.1f} M | {r['file_mb']:.0f} MB | "
            f"{vp[0]:.2f} s ({vp[1]:.0f} MB) | {r['load'][0]:.2f} s ({r['load'][1]:.0f} MB) | "
            f"{r.get('openvdb_mb', 0):.0f} MB | "
            + " | ".join(f"{r[k]['wall']:.1f} s ({r[k]['mb']:.0f} MB)" for k in ("ss1", "single_scatter", "p1", "path"))
            + (f" | {vh['wall']:.1f} / {vd['wall']:.1f} s | **{vh['wall'] / ss['wall']:.1f}x**" if vh else " | - | -")
            + " |")
    if len(rows) >= 2:
        vox = [r["n"] ** 3 for r in rows]
        say("\nGrowth with voxels (exponent of N^3; 1 is linear in voxels, 1/3 in N):")
        costs = {"file": [r["file_mb"] for r in rows], "load": [r["load"][0] for r in rows],
                 "load memory": [r["load"][1] for r in rows]}
        for k in ("ss1", "single_scatter", "p1", "path"):
            costs[k] = [r[k]["wall"] for r in rows]
            costs[k + " memory"] = [r[k]["mb"] for r in rows]
        if all("vdb_half" in r for r in rows):
            costs["vdb_render 0.5"] = [r["vdb_half"]["wall"] for r in rows]
        for k, ys in costs.items():
            say(f"  {k:22s} {fit(vox, ys):5.2f}")

    # Pixels: the same cloud at 256^2, 512^2, 1024^2
    n = a.pixels_size
    if not a.no_pixels and os.path.exists(os.path.join(out, f"n{n}.vdb")):
        say(f"\nGrowth with pixels, n{n} (exponent of the pixel count; render time from the summary):")
        px = [256, 512, 1024]
        for integrator, spp in [("single_scatter", None), ("p1", None), ("path", 16)]:
            times = []
            for size in px:
                _, _, _, text = timed([exe, "render", scene(n, integrator, size=size, spp=spp), "-o",
                                       os.path.join(out, "px.exr"), "--force"])
                r = RENDER.search(text)
                times.append(float(r.group(3)))
            say(f"  {integrator:15s} eye pass " + ", ".join(f"{t:.2f}" for t in times)
                + f" s: exponent {fit([p * p for p in px], times):.2f}")


if __name__ == "__main__":
    main()
