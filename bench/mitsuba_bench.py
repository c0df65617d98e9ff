#!/usr/bin/env python3
"""Render the benchmark scene (../shared/bench/BENCH_SCENE.md) with Mitsuba 3, for the
side-by-side timings in docs/PERFORMANCE.md.

    pip install mitsuba numpy
    python3 bench/mitsuba_bench.py --case ss --spp 256 --size 256 -o mi_ss.exr
    python3 bench/mitsuba_bench.py --case ms --spp 256 --size 256 -o mi_ms.exr
    python3 bench/mitsuba_bench.py --case msf --spp 256 --size 256 -o mi_msf.exr
    python3 bench/mitsuba_bench.py --case msf --sun=-0.3,1,0.4 -o mi_msf_back.exr

`ss`: single scattering (volpath max_depth 2), albedo 0.9; `ms`: all orders
(max_depth -1), albedo 0.99, isotropic phase; `msf`: as `ms` with a Henyey-Greenstein
phase, g = 0.85 (forward scattering). `--sun X,Y,Z` is the direction towards the sun
(normalized here; default the benchmark's 1,-0.5,1, front-lit; the side- and back-lit
MSF variants, scenes/bench/bench_msf_side.toml and bench_msf_back.toml, are 1,0,0.5 and
-0.3,1,0.4; write `--sun=-0.3,1,0.4`, with `=`, where X is negative).
`--variant llvm_ad_rgb` needs a libLLVM newer than 15 (Debian: apt-get install
libllvm19; DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so). Prints the
render time (scene loading excluded). The EXR is RGB; compare it with a voltrace render
of the same case and size:

    voltrace compare mi_ms.exr ms_path.exr

`--npy PATH` also writes the image as a float32 (height, width, 3) array, and
`--json` prints one line `MITSUBA_RESULT {...}` (variant, case, size, spp, sun, seconds,
CPU seconds, output files) for bench/peers.py, which runs this script for the
side-by-side table.

Sky and environment map (docs/PEERS.md, "Sky and environment map"):

    python3 bench/mitsuba_bench.py --case msf --sky 0.1 -o mi_msf_sky.exr
    python3 bench/mitsuba_bench.py --case msf --no-sun --envmap scenes/sky/sky_512.exr \
        --envmap-scale 0.14 -o mi_msf_envmap.exr

`--sky R` adds a uniform sky of radiance R from the upper hemisphere (z > 0), black
below (voltrace `type = "sky"`, `upper_hemisphere = true`): an `envmap` emitter built
from an in-memory lat-long bitmap of `--sky-res` (default 1024 x 512), its upper half R,
its lower half 0. `--envmap FILE` adds the lat-long map FILE (RGB EXR or .hdr) times
`--envmap-scale` (voltrace `type = "envmap"`). Both use Mitsuba's lat-long frame (local
+y up, u = atan2(x, -z) / 2 pi, v = theta / pi) rotated +90 degrees about x, so local +y
goes to the world's +z (voltrace's `up = [0, 0, 1]`): local z -> world -y, x -> x. Both
are also what rays leaving the scene see. `--sky` and `--envmap` exclude each other
(Mitsuba takes one environment emitter). `--no-sun` leaves out the sun. `--no-medium`
renders the emitters alone (the background: a check of the map's orientation), and
`--camera OX,OY,OZ,TX,TY,TZ` with `--fov` moves the camera for that check (up stays +z).
`--max-depth N` sets volpath's max_depth (2: single scattering, voltrace's
`--max-depth 1`).
Without these options the script renders what it rendered before.
"""
import argparse, json, time
import numpy as np
import drjit as dr
import mitsuba as mi

p = argparse.ArgumentParser()
p.add_argument("--case", choices=["ss", "ms", "msf"], default="ss")
p.add_argument("--sun", default="1,-0.5,1", help="direction towards the sun, X,Y,Z (--sun=-X,Y,Z when negative)")
p.add_argument("--spp", type=int, default=256)
p.add_argument("--size", type=int, default=256)
p.add_argument("--variant", default="scalar_rgb")
p.add_argument("--density", default="../shared/bench/bench_cloud_128x128x64.npy")
p.add_argument("--seed", type=int, default=0)
p.add_argument("-o", "--output", default="mitsuba.exr")
p.add_argument("--npy", help="also write the image here as a float32 (h, w, 3) .npy")
p.add_argument("--json", action="store_true", help="print a MITSUBA_RESULT JSON line")
p.add_argument("--sky", type=float, help="uniform upper-hemisphere sky of this radiance (black below)")
p.add_argument("--sky-res", default="1024x512", help="WxH of the --sky bitmap")
p.add_argument("--envmap", help="lat-long environment map (EXR/HDR), Mitsuba's frame, local +y -> world +z")
p.add_argument("--envmap-scale", type=float, default=1.0)
p.add_argument("--no-sun", action="store_true", help="leave out the sun")
p.add_argument("--no-medium", action="store_true", help="no cloud: the emitters alone (orientation check)")
p.add_argument("--camera", help="OX,OY,OZ,TX,TY,TZ: camera origin and target (default the benchmark's)")
p.add_argument("--fov", type=float, default=40.0, help="vertical field of view, degrees")
p.add_argument("--max-depth", type=int, help="volpath max_depth (default 2 for ss, -1 otherwise; "
               "Mitsuba counts one more than voltrace: 2 = single scattering)")
a = p.parse_args()
if a.sky is not None and a.envmap:
    p.error("--sky and --envmap exclude each other")

mi.set_variant(a.variant)
T = mi.ScalarTransform4f
density = np.load(a.density).astype(np.float32)  # (nz, ny, nx), index [z][y][x]
to_light = np.array([float(c) for c in a.sun.split(",")])
assert to_light.shape == (3,), "--sun wants X,Y,Z"
to_light /= np.linalg.norm(to_light)
phase = {"type": "hg", "g": 0.85} if a.case == "msf" else {"type": "isotropic"}
cam = [0.5, -1.6, 0.25, 0.5, 0.5, 0.25]
if a.camera:
    cam = [float(c) for c in a.camera.split(",")]
    assert len(cam) == 6, "--camera wants OX,OY,OZ,TX,TY,TZ"
# Mitsuba's lat-long frame has local +y up: +90 degrees about x takes it to world +z
# (local z -> world -y), voltrace's `up = [0, 0, 1]`.
env_to_world = T().rotate([1, 0, 0], 90)
env = None
if a.sky is not None:
    w, h = (int(c) for c in a.sky_res.split("x"))
    sky = np.zeros((h, w, 3), dtype=np.float32)
    sky[: h // 2] = a.sky  # rows of v = theta / pi < 1/2: the upper hemisphere
    env = {"type": "envmap", "bitmap": mi.Bitmap(sky), "to_world": env_to_world}
elif a.envmap:
    env = {"type": "envmap", "filename": a.envmap, "scale": a.envmap_scale, "to_world": env_to_world}
scene_dict = {
    "type": "scene",
    "integrator": {"type": "volpath", "max_depth": a.max_depth if a.max_depth is not None else (2 if a.case == "ss" else -1)},
    "sensor": {
        "type": "perspective",
        "fov": a.fov,
        "fov_axis": "y",
        "to_world": T().look_at(origin=cam[:3], target=cam[3:], up=[0, 0, 1]),
        "film": {"type": "hdrfilm", "width": a.size, "height": a.size, "rfilter": {"type": "box"}},
        "sampler": {"type": "independent", "sample_count": a.spp},
    },
    "sun": {"type": "directional", "direction": (-to_light).tolist(), "irradiance": 3.0},
    "cloud": {
        "type": "cube",
        "to_world": T().translate([0.5, 0.5, 0.25]).scale([0.5, 0.5, 0.25]),
        "bsdf": {"type": "null"},
        "interior": {
            "type": "heterogeneous",
            "albedo": 0.9 if a.case == "ss" else 0.99,
            "scale": 64.0,
            "phase": phase,
            "sigma_t": {
                "type": "gridvolume",
                "grid": mi.VolumeGrid(density[..., None]),
                "to_world": T().scale([1.0, 1.0, 0.5]),
            },
        },
    },
}
if a.no_sun:
    del scene_dict["sun"]
if a.no_medium:
    del scene_dict["cloud"]
if env is not None:
    scene_dict["env"] = env
scene = mi.load_dict(scene_dict)
start, cpu_start = time.perf_counter(), time.process_time()
image = mi.render(scene, seed=a.seed)
# JIT variants evaluate lazily: force the whole render before stopping the clock.
dr.eval(image)
dr.sync_thread()
seconds = time.perf_counter() - start
cpu = time.process_time() - cpu_start  # all threads of the process
mi.util.write_bitmap(a.output, image)
if a.npy:
    np.save(a.npy, np.asarray(image, dtype=np.float32)[..., :3])
print(f"mitsuba {a.variant} {a.case} {a.size}x{a.size} {a.spp} spp: {seconds:.2f} s -> {a.output}")
if a.json:
    print("MITSUBA_RESULT " + json.dumps({
        "variant": a.variant, "case": a.case, "size": a.size, "spp": a.spp,
        "sun": None if a.no_sun else to_light.tolist(), "sky": a.sky, "envmap": a.envmap,
        "envmap_scale": a.envmap_scale if a.envmap else None, "seconds": seconds, "cpu": cpu, "exr": a.output, "npy": a.npy,
        "version": mi.__version__,
    }), flush=True)
