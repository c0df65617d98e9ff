#!/usr/bin/env python3
"""voltrace and Mitsuba 3 side by side on the Mitsuba scenes of the import tests
(crates/mitsuba/tests/data/*.xml), at equal samples per pixel, for docs/PEERS.md
("Mitsuba scenes").

    cargo build --release -p voltrace
    python3 -m venv /tmp/mi-venv && /tmp/mi-venv/bin/pip install mitsuba numpy
    /tmp/mi-venv/bin/python bench/mitsuba_scenes.py --spp 256 --res 128 [--variant scalar_rgb]

Each scene is rendered by Mitsuba (`mi.render`, scene loading excluded, the time of
the render alone) and by `target/release/voltrace render SCENE.xml -D spp=N -D res=R`
(the render time its summary line prints, loading excluded), both on every core of
the machine. Prints a Markdown table: seconds, samples per second, the ratio, and the
image means (voltrace / Mitsuba), which at equal spp should agree within noise.
`--images docs/images` writes the side-by-side pictures of docs/MITSUBA.md; `--only A,B`
renders those scenes alone.
"""
import argparse, os, re, subprocess, tempfile, time
import numpy as np
import mitsuba as mi

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "crates", "mitsuba", "tests", "data")
SCENES = ["homogeneous_box", "heterogeneous_vol", "rgb_albedo_vol", "surfaces_area_envmap", "envmap_direct", "mesh_spot_disk", "ply_smooth", "thin_glass_fog", "glass_box_fog", "sphere_in_fog", "rough_surfaces", "textured", "mesh_media", "nested_media", "textured_bsdfs"]

p = argparse.ArgumentParser()
p.add_argument("--spp", type=int, default=256)
p.add_argument("--res", type=int, default=128)
p.add_argument("--variant", default="scalar_rgb")
p.add_argument("--voltrace", default=os.path.join(ROOT, "target", "release", "voltrace"))
p.add_argument("--images", help="also write DIR/mitsuba_SCENE.png: voltrace left, Mitsuba right")
p.add_argument("--only", help="these scenes alone, comma-separated")
a = p.parse_args()
if a.only:
    SCENES = [s for s in SCENES if s in a.only.split(",")]
mi.set_variant(a.variant)
rows = []
with tempfile.TemporaryDirectory() as tmp:
    for name in SCENES:
        path = os.path.join(DATA, name + ".xml")
        scene = mi.load_file(path, spp=a.spp, res=a.res)
        start = time.perf_counter()
        img = np.array(mi.render(scene, seed=0), dtype=np.float64)[..., :3]
        mi_s = time.perf_counter() - start
        out = os.path.join(tmp, name + ".png")
        r = subprocess.run([a.voltrace, "render", path, "-D", f"spp={a.spp}", "-D", f"res={a.res}",
                            "--no-png", "-o", out], capture_output=True, text=True, check=True)
        m = re.search(r"at \d+ spp in ([0-9.]+) s", r.stderr)
        vt_s = float(m.group(1))
        vt = np.array(mi.Bitmap(out.replace(".png", ".exr")), dtype=np.float64)[..., :3]
        if a.images:
            side = np.concatenate([vt, img], axis=1)
            mi.util.write_bitmap(os.path.join(a.images, f"mitsuba_{name}.png"), side.astype(np.float32))
        samples = vt.shape[0] * vt.shape[1] * a.spp
        rows.append((name, vt_s, mi_s, samples, vt.mean() / img.mean()))
        print(f"{name}: voltrace {vt_s:.2f} s, Mitsuba {mi_s:.2f} s", flush=True)
print()
print(f"width {a.res} (mesh_spot_disk: height 40), {a.spp} spp, {os.cpu_count()} threads, Mitsuba {mi.__version__} {a.variant}")
print()
print("| scene | voltrace path (s) | Mitsuba (s) | Mitsuba / voltrace | voltrace Msamples/s | mean voltrace / Mitsuba |")
print("| --- | --- | --- | --- | --- | --- |")
for name, vt_s, mi_s, samples, ratio in rows:
    print(f"| {name} | {vt_s:.2f} | {mi_s:.2f} | {mi_s / vt_s:.2f} | {samples / vt_s / 1e6:.2f} | {ratio:.4f} |")
