#!/usr/bin/env python3
"""voltrace against its peers on the benchmark scene (../shared/bench/BENCH_SCENE.md),
in one run on this machine, with the machine's floor beside every voltrace time.

    python3 bench/peers.py                 # or bench/peers.sh (builds first)
    python3 bench/peers.py --spp 64 --ref-spp 256 --out target/peers

Standard library only (numpy is needed by Mitsuba's own script, in its interpreter).
What it runs, in this order (docs/PEERS.md explains every setting):

1. `voltrace roofline`: trilinear lookups/s (one thread, all), memory bandwidth.
2. Single scattering, 512 x 512: voltrace's two-pass renderer (`voltrace bench`,
   before and after the peers), converged references (step 0.1 voxel) of the benchmark
   density and of the same density as OpenVDB sees it, and OpenVDB's `vdb_render` on
   the density converted to .vdb (crates/vdb/examples/npy_to_vdb.rs), at half-voxel
   primary and shadow steps and at its default steps.
3. `path`, 256 x 256, equal samples per pixel: voltrace (single scattering,
   max_depth 1, albedo 0.9; all orders, albedo 0.99) and Mitsuba 3 `volpath`
   (max_depth 2 and -1) in each variant that loads (scalar_rgb, llvm_ad_rgb).
4. `p1` on the all-orders case, against a voltrace path reference; Mitsuba's time to
   reach p1's error, from its measured noise.

Checks (printed PASS / FAIL; the exit status is 1 if one fails): image means of
path and Mitsuba within 4 standard errors (voltrace's variance layer; Mitsuba's
pixel noise from its difference to the reference), vdb_render within the stated
first-order error of its scheme and in the same units. Peers that are missing are
skipped with the reason.
"""
import argparse
import json
import math
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import exr  # noqa: E402

ROOT = os.path.dirname(HERE)
DENSITY = os.path.normpath(os.path.join(ROOT, "..", "shared", "bench", "bench_cloud_128x128x64.npy"))
# Sun: direction toward the light normalize(1, -0.5, 1), irradiance 3; isotropic phase.
TO_LIGHT = [v / 1.5 for v in (1.0, -0.5, 1.0)]
IRRADIANCE = 3.0
KAPPA = 64.0
VOXEL = 1.0 / 128.0
Z_FAIL = 4.0

checks = []  # (name, ok, detail)
log_lines = []


def say(msg=""):
    print(msg, flush=True)
    log_lines.append(msg)


def load():
    return f"load average {os.getloadavg()[0]:.2f}"


def check(name, ok, detail):
    checks.append((name, ok, detail))
    say(f"  [{'PASS' if ok else 'FAIL'}] {name}: {detail}")


LAST_CPU = [0.0]


def run(cmd, env=None, timeout=None):
    """(returncode, stdout+stderr, wall seconds); the child's CPU seconds (user + sys,
    all its threads) are left in LAST_CPU[0]."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True, timeout=timeout)
    wall = time.perf_counter() - start
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    LAST_CPU[0] = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return p.returncode, p.stdout, wall


def must(cmd, **kw):
    rc, out, wall = run(cmd, **kw)
    if rc != 0:
        sys.exit(f"command failed ({rc}): {' '.join(cmd)}\n{out}")
    return out, wall


# ---------------------------------------------------------------- image statistics

class Img:
    """An image's pixels (RGB pooled as `voltrace compare` does) and, if present,
    the variance of every pixel's mean."""

    def __init__(self, path):
        self.path = path
        if path.endswith(".npy"):
            shape, v = exr.read_npy(path)
            self.w, self.h = shape[1], shape[0]
            c = shape[2]
            self.rgb = [v[i * c + k] for i in range(self.w * self.h) for k in range(3)]
            self.var = None
        else:
            self.w, self.h, ch = exr.read_exr(path)
            r, g, b = ch["R"], ch["G"], ch["B"]
            self.rgb = [x for t in zip(r, g, b) for x in t]
            if "variance.R" in ch:
                vr, vg, vb = ch["variance.R"], ch["variance.G"], ch["variance.B"]
                self.var = [x for t in zip(vr, vg, vb) for x in t]
            else:
                self.var = None
        self.n = len(self.rgb)
        self.mean = sum(self.rgb) / self.n

    def se_mean(self):
        """Standard error of the image mean from the variance layer. The scene is grey
        and the three channels share their random numbers, so they are taken as fully
        correlated: var(mean) = sum over pixels of the channel-mean variance / pixels^2."""
        if self.var is None:
            return None
        pixels = self.n // 3
        return math.sqrt(sum(self.var) / 3.0) / pixels

    def noise(self):
        """Relative per-pixel noise: sqrt(mean variance) / mean."""
        if self.var is None:
            return None
        return math.sqrt(sum(self.var) / self.n) / self.mean


def rel_rmse(t, r):
    se = sum((a - b) * (a - b) for a, b in zip(t.rgb, r.rgb))
    return math.sqrt(se / t.n) / r.mean


def sum_sq_diff_pixels(t, r):
    """Sum over pixels of the channel-mean squared difference."""
    return sum((a - b) * (a - b) for a, b in zip(t.rgb, r.rgb)) / 3.0


def mitsuba_noise(m, ref):
    """Mitsuba's image has no variance layer: its pixel noise is what its difference
    to the reference holds beyond the reference's own variance (unbiased renderers).
    Returns (standard error of its mean, relative per-pixel noise)."""
    pixels = m.n // 3
    ss = sum_sq_diff_pixels(m, ref)
    ref_var = sum(ref.var) / 3.0 if ref.var is not None else 0.0
    v = max(ss - ref_var, 0.0)
    return math.sqrt(v) / pixels, math.sqrt(v / pixels) / ref.mean


def z_score(a_mean, a_se, b_mean, b_se):
    s = math.sqrt((a_se or 0.0) ** 2 + (b_se or 0.0) ** 2)
    return (a_mean - b_mean) / s if s > 0 else float("inf")


# ---------------------------------------------------------------- scene files

def scene_variant(src, dst, render_keys=None, replace=None, drop=None):
    """Copies a scene file with `[render]` keys added, lines replaced (key = value
    lines by key) or dropped, and the density path made absolute."""
    text = open(os.path.join(ROOT, src)).read()
    out = []
    for line in text.splitlines():
        key = line.split("=")[0].strip() if "=" in line else None
        if drop and key in drop:
            continue
        if replace and key in replace:
            line = f"{key} = {replace[key]}"
        if 'file = "../../../shared/bench/' in line:
            line = line.replace('"../../../shared/bench/', '"' + os.path.dirname(DENSITY) + "/")
        out.append(line)
        if line.strip() == "[render]" and render_keys:
            out += [f"{k} = {v}" for k, v in render_keys.items()]
    with open(dst, "w") as f:
        f.write("\n".join(out) + "\n")
    return dst


# ---------------------------------------------------------------- voltrace runs

RENDER_RE = re.compile(r" in ([0-9.]+) s \(light pass ([0-9.]+) s, eye pass ([0-9.]+) s\)")
SOLVE_RE = re.compile(r"p1 solve ([0-9.]+) s[^:]*: (\d+) iterations")
BENCH_ROW = re.compile(r"^\s+\d+\s+([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)\s+", re.M)
BENCH_FRAME = re.compile(r"per frame: (\d+) rays, (\d+) density lookups, (\d+) light-grid lookups")


class Voltrace:
    def __init__(self, exe, threads):
        self.exe = exe
        self.threads = threads

    def cmd(self, *args):
        c = [self.exe]
        if self.threads:
            c += ["--threads", str(self.threads)]
        return c + list(args)

    def render(self, scene, out, *extra):
        """Renders; returns {seconds, light, eye, solve, iterations, wall}."""
        text, wall = must(self.cmd("render", scene, "-o", out, "--no-png", *extra))
        m = RENDER_RE.search(text)
        if not m:
            sys.exit(f"cannot read the render time from:\n{text}")
        r = {"seconds": float(m.group(1)), "light": float(m.group(2)), "eye": float(m.group(3)),
             "wall": wall, "cpu": LAST_CPU[0]}
        s = SOLVE_RE.search(text)
        if s:
            r["solve"], r["iterations"] = float(s.group(1)), int(s.group(2))
        return r

    def bench(self, scene, size, spp, repeat, out=None, step=None):
        """`voltrace bench`: per-run totals, and the work per frame."""
        args = ["bench", "--scene", scene, "--size", str(size), "--spp", str(spp),
                "--repeat", str(repeat)]
        if out:
            args += ["-o", out]
        if step:
            args += ["--step", str(step)]
        text, _ = must(self.cmd(*args))
        rows = [(float(a), float(b), float(c)) for a, b, c in BENCH_ROW.findall(text)]
        f = BENCH_FRAME.search(text)
        if not rows or not f:
            sys.exit(f"cannot read `voltrace bench` output:\n{text}")
        return {"runs": rows, "totals": [r[2] for r in rows], "rays": int(f.group(1)),
                "density_lookups": int(f.group(2)), "light_lookups": int(f.group(3))}


def median(v):
    s = sorted(v)
    n = len(s)
    return s[n // 2] if n % 2 else 0.5 * (s[n // 2 - 1] + s[n // 2])


# ---------------------------------------------------------------- peers

def find_mitsuba(python):
    """(python, reason-if-unusable)."""
    cands = [python] if python else []
    cands += ["/tmp/mi/bin/python", sys.executable, "python3"]
    for py in cands:
        if not py or not (os.path.exists(py) or shutil.which(py)):
            continue
        rc, out, _ = run([py, "-c", "import mitsuba, numpy; print(mitsuba.__version__)"])
        if rc == 0:
            return py, out.strip()
    return None, "no Python with mitsuba and numpy (python3 -m venv /tmp/mi && /tmp/mi/bin/pip install mitsuba numpy)"


def llvm_env():
    """Environment for llvm_ad_rgb (Dr.Jit needs libLLVM newer than 15), or a reason."""
    env = dict(os.environ)
    if env.get("DRJIT_LIBLLVM_PATH") and os.path.exists(env["DRJIT_LIBLLVM_PATH"]):
        return env, None
    libdir = "/usr/lib/x86_64-linux-gnu"
    found = []
    if os.path.isdir(libdir):
        for name in os.listdir(libdir):
            m = re.fullmatch(r"libLLVM-(\d+)\.so(\.1)?", name)
            if m and int(m.group(1)) > 15:
                found.append((int(m.group(1)), os.path.join(libdir, name)))
    if not found:
        return None, "no libLLVM newer than 15 (apt-get install libllvm19)"
    env["DRJIT_LIBLLVM_PATH"] = max(found)[1]
    return env, None


def mitsuba(py, variant, case, size, spp, out_base, env, seed=0):
    cmd = [py, os.path.join(HERE, "mitsuba_bench.py"), "--case", case, "--spp", str(spp),
           "--size", str(size), "--variant", variant, "--density", DENSITY, "--seed", str(seed),
           "-o", out_base + ".exr", "--npy", out_base + ".npy", "--json"]
    rc, text, wall = run(cmd, env=env, timeout=3600)
    m = re.search(r"MITSUBA_RESULT (\{.*\})", text)
    if rc != 0 or not m:
        tail = " | ".join(text.strip().splitlines()[-3:])
        return None, f"failed ({rc}): {tail}"
    r = json.loads(m.group(1))
    r["wall"] = wall
    r["cpu_process"] = LAST_CPU[0]
    return r, None


VDB_RE = re.compile(r"ray-tracing.*?completed in ([0-9.e+-]+) sec", re.S)


def vdb_render(exe, vdb, out, size, step, shadow, cutoff=None, threads=0):
    e = IRRADIANCE / (4.0 * math.pi)  # the isotropic phase 1/(4 pi) folded into the light
    mu = KAPPA * VOXEL  # extinction per voxel per unit density: steps are in voxels
    cmd = [exe, vdb, out, "-res", f"{size}x{size}", "-translate", "0.5,-1.6,0.25",
           "-lookat", "0.5,0.5,0.25", "-up", "0,0,1", "-fov", "40",
           "-light", ",".join(f"{v:.9g}" for v in TO_LIGHT + [e, e, e]),
           "-scatter", f"{0.9 * mu:.9g}", "-absorb", f"{0.1 * mu:.9g}", "-gain", "0",
           "-step", str(step), "-shadowstep", str(shadow), "-compression", "none",
           "-cpus", str(threads), "-v"]
    if cutoff is not None:
        cmd += ["-cutoff", str(cutoff)]
    rc, text, wall = run(cmd, timeout=3600)
    m = VDB_RE.search(text)
    if rc != 0 or not m:
        return None, f"failed ({rc}): {text.strip()[-300:]}"
    return {"seconds": float(m.group(1)), "wall": wall, "cpu": LAST_CPU[0], "cmd": " ".join(cmd[1:])}, None


# ---------------------------------------------------------------- main

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="target/peers", help="working folder (images, scenes, results)")
    ap.add_argument("--voltrace", default="target/release/voltrace")
    ap.add_argument("--threads", type=int, default=0, help="voltrace and vdb_render threads (0: all)")
    ap.add_argument("--ss-size", type=int, default=512, help="two-pass vs vdb_render image side")
    ap.add_argument("--size", type=int, default=256, help="path / Mitsuba / p1 image side")
    ap.add_argument("--spp", type=int, default=64, help="samples per pixel, path and Mitsuba")
    ap.add_argument("--ref-spp", type=int, default=256, help="voltrace path reference, all-orders case")
    ap.add_argument("--p1-spp", type=int, default=4)
    ap.add_argument("--ref-step", type=float, default=0.1, help="two-pass reference step (voxels)")
    ap.add_argument("--repeat", type=int, default=3, help="timed two-pass runs before and after the peers")
    ap.add_argument("--vdb-render", default=shutil.which("vdb_render") or "/usr/bin/vdb_render")
    ap.add_argument("--vdb-strict", action="store_true",
                    help="also run vdb_render at half-voxel steps with cutoff 3e-8 (no early termination; slow)")
    ap.add_argument("--mitsuba-python", default=os.environ.get("PYTHON"))
    ap.add_argument("--variants", default="scalar_rgb,llvm_ad_rgb")
    ap.add_argument("--no-vdb", action="store_true")
    ap.add_argument("--no-mitsuba", action="store_true")
    ap.add_argument("--no-roofline", action="store_true")
    a = ap.parse_args()

    os.chdir(ROOT)
    out = os.path.join(ROOT, a.out)
    os.makedirs(out, exist_ok=True)
    P = lambda name: os.path.join(out, name)  # noqa: E731
    vt_exe = os.path.join(ROOT, a.voltrace)
    if not os.path.exists(vt_exe):
        sys.exit(f"{vt_exe} is missing: cargo build --release --bin voltrace (or run bench/peers.sh)")
    if not os.path.exists(DENSITY):
        sys.exit(f"{DENSITY} is missing: run ../shared/bench/make_bench_cloud.py")
    vt = Voltrace(vt_exe, a.threads)
    t_start = time.time()

    # Machine
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load0 = os.getloadavg()
    say(f"voltrace peers: {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()}: {cpu}, "
        f"{os.cpu_count()} cores, load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")
    say(f"  voltrace: {must(vt.cmd('--version'))[0].strip()}, "
        f"{a.threads or os.cpu_count()} threads")
    results = {"machine": {"cpu": cpu, "cores": os.cpu_count(), "load_start": load0}}

    # 1. Roofline
    roof = None
    if not a.no_roofline:
        say("\n== machine rates (voltrace roofline)")
        text, _ = must(vt.cmd("roofline", "--density", DENSITY, "--json", P("roofline.json"),
                              "--seconds", "0.2", "--trials", "3"))
        for line in text.rstrip().splitlines():
            say("  " + line)
        roof = json.load(open(P("roofline.json")))
        results["roofline"] = roof

    # 2. Single scattering, two-pass vs vdb_render
    n = a.ss_size
    say(f"\n== single scattering, {n} x {n}: voltrace two-pass vs OpenVDB vdb_render ({load()})")
    ss_scene = scene_variant("scenes/bench/bench_ss.toml", P("ss.toml"))
    ss_ref_scene = scene_variant("scenes/bench/bench_ss.toml", P("ss_ref.toml"),
                                 render_keys={"min_transmittance": "0.0"})
    b1 = vt.bench(ss_scene, n, 1, a.repeat, out=P("vt_ss"))
    # One `render` process too, for its CPU time (scene load and EXR writing included).
    c1 = vt.render(ss_scene, P("vt_ss_cpu.exr"), "--width", str(n), "--height", str(n))
    ref = vt.render(ss_ref_scene, P("vt_ss_ref.exr"), "--step", str(a.ref_step),
                    "--width", str(n), "--height", str(n))
    img_vt, img_ref = Img(P("vt_ss.exr")), Img(P("vt_ss_ref.exr"))
    e_vt = rel_rmse(img_vt, img_ref)
    say(f"  voltrace two-pass (step 0.5): {', '.join(f'{t:.3f}' for t in b1['totals'])} s; "
        f"error against step {a.ref_step} ({ref['seconds']:.1f} s): relative RMSE {e_vt:.2e}, "
        f"mean {img_vt.mean:.5e} vs {img_ref.mean:.5e}")
    # The same renderer at a one-voxel step: half the samples, still a smaller error than
    # vdb_render's at half-voxel steps (checked below).
    b1c = vt.bench(ss_scene, n, 1, a.repeat, out=P("vt_ss_step1"), step=1.0)
    img_vt1 = Img(P("vt_ss_step1.exr"))
    e_vt1 = rel_rmse(img_vt1, img_ref)
    say(f"  voltrace two-pass (step 1): {', '.join(f'{t:.3f}' for t in b1c['totals'])} s; "
        f"error against step {a.ref_step}: relative RMSE {e_vt1:.2e}, mean {img_vt1.mean:.5e}")
    vdb_rows = {}
    ss_res = {"voltrace": {"bench": b1, "error": e_vt, "mean": img_vt.mean, "ref_mean": img_ref.mean},
              "voltrace_step1": {"bench": b1c, "error": e_vt1, "mean": img_vt1.mean}}
    vdb_exe = a.vdb_render
    vdb_ok = not a.no_vdb and os.path.exists(vdb_exe)
    if a.no_vdb:
        say("  vdb_render: skipped (--no-vdb)")
    elif not vdb_ok:
        say(f"  vdb_render: skipped, {vdb_exe} not found (Debian: apt-get install libopenvdb-tools)")
    if vdb_ok:
        conv = os.path.join(ROOT, "target", "release", "examples", "npy_to_vdb")
        if not os.path.exists(conv):
            say("  building crates/vdb/examples/npy_to_vdb.rs ...")
            must(["cargo", "build", "--release", "-q", "-p", "voltrace-vdb", "--example", "npy_to_vdb"])
        vdb = P("bench.vdb")
        text, _ = must([conv, DENSITY, vdb, "--bounds", "0,0,0,1,1,0.5", "--dilate", "1"])
        say("  " + text.strip().splitlines()[-1])
        # The same density as OpenVDB samples it (trilinear, falling to zero over the
        # outer voxel), rendered converged by voltrace: the reference for vdb_render.
        vdb_ref_scene = scene_variant("scenes/bench/bench_ss.toml", P("ss_vdb_ref.toml"),
                                      render_keys={"min_transmittance": "0.0"},
                                      replace={"density": f'{{ type = "vdb", file = "{vdb}" }}'},
                                      drop={"bounds"})
        vref = vt.render(vdb_ref_scene, P("vt_vdb_ref.exr"), "--step", str(a.ref_step),
                         "--width", str(n), "--height", str(n))
        img_vref = Img(P("vt_vdb_ref.exr"))
        e_field = rel_rmse(img_vref, img_ref)
        say(f"  the .vdb density's converged image against the benchmark's: relative RMSE "
            f"{e_field:.2e}, mean {img_vref.mean:.5e} (the boundary convention, see docs/PEERS.md)")
        runs = [("half-voxel steps", 0.5, 0.5, None), ("default steps (1, shadow 3)", 1.0, 3.0, None)]
        if a.vdb_strict:
            runs.append(("half-voxel steps, cutoff 3e-8", 0.5, 0.5, 3e-8))
        for label, st, sh, cut in runs:
            key = f"vdb_{st}_{sh}" + ("_strict" if cut else "")
            r, err = vdb_render(vdb_exe, vdb, P(key + ".exr"), n, st, sh, cut, a.threads)
            if err:
                say(f"  vdb_render {label}: {err}")
                continue
            im = Img(P(key + ".exr"))
            r["error"] = rel_rmse(im, img_vref)
            r["error_bench"] = rel_rmse(im, img_ref)
            r["vs_voltrace"] = rel_rmse(im, img_vt)
            r["mean"] = im.mean
            r["label"] = label
            vdb_rows[key] = r
            say(f"  vdb_render {label}: {r['seconds']:.2f} s (wall {r['wall']:.2f} s, CPU {r['cpu']:.2f} s); error against "
                f"its density's converged image {r['error']:.2e} (against the benchmark's "
                f"{r['error_bench']:.2e}), mean {im.mean:.5e}")
        ss_res["vdb"] = vdb_rows
        ss_res["vdb_field_error"] = e_field
    c2 = vt.render(ss_scene, P("vt_ss_cpu.exr"), "--width", str(n), "--height", str(n))
    b2 = vt.bench(ss_scene, n, 1, a.repeat)
    b2c = vt.bench(ss_scene, n, 1, a.repeat, step=1.0)
    t_ss1 = median(b1c["totals"] + b2c["totals"])
    ss_res["voltrace_step1"]["seconds"] = t_ss1
    say(f"  voltrace two-pass (step 1) after the peers: {', '.join(f'{t:.3f}' for t in b2c['totals'])} s; "
        f"median of {len(b1c['totals']) + len(b2c['totals'])}: {t_ss1:.3f} s")
    ss_times = b1["totals"] + b2["totals"]
    t_ss = median(ss_times)
    cpu_ss = min(c1["cpu"], c2["cpu"])
    ss_res["voltrace"]["seconds"] = t_ss
    ss_res["voltrace"]["cpu"] = cpu_ss
    ss_res["voltrace"]["all_totals"] = ss_times
    say(f"  voltrace two-pass after the peers: {', '.join(f'{t:.3f}' for t in b2['totals'])} s; "
        f"median of {len(ss_times)}: {t_ss:.3f} s; CPU time of a render process "
        f"{c1['cpu']:.2f} s before, {c2['cpu']:.2f} s after the peers")
    if "vdb_0.5_0.5" in vdb_rows:
        r = vdb_rows["vdb_0.5_0.5"]
        mean_dev = r["mean"] / img_vref.mean - 1.0
        check("vdb_render units (mean against its density's converged image)", abs(mean_dev) < 0.05,
              f"{100 * mean_dev:+.2f}% (a unit mismatch would be a factor)")
        bound = r["error"] + e_vt + e_field
        check("vdb_render agrees with voltrace within the stated errors", r["vs_voltrace"] <= bound,
              f"relative RMSE between them {r['vs_voltrace']:.2e} <= {r['error']:.2e} (vdb_render's) "
              f"+ {e_vt:.2e} (voltrace's) + {e_field:.2e} (boundary convention)")
        check("two-pass error no larger than vdb_render's at the same step", e_vt <= r["error"],
              f"{e_vt:.2e} vs {r['error']:.2e}")
        check("two-pass at step 1 no less accurate than vdb_render at half-voxel steps",
              e_vt1 <= r["error"], f"{e_vt1:.2e} vs {r['error']:.2e}")
    results["ss"] = ss_res

    # 3. path vs Mitsuba
    m = a.size
    py, mi_info = (None, "skipped (--no-mitsuba)") if a.no_mitsuba else find_mitsuba(a.mitsuba_python)
    variants = []
    if py:
        say(f"\n== path vs Mitsuba {mi_info} ({py}), {m} x {m}, {a.spp} spp ({load()})")
        for v in [v.strip() for v in a.variants.split(",") if v.strip()]:
            env = dict(os.environ)
            if v.startswith("llvm"):
                env, why = llvm_env()
                if why:
                    say(f"  Mitsuba {v}: skipped, {why}")
                    continue
            variants.append((v, env))
    else:
        say(f"\n== path, {m} x {m}, {a.spp} spp (Mitsuba: {mi_info})")

    # Two-pass at this size: the smooth reference of the SS case, and its fast answer.
    ref256 = vt.render(ss_ref_scene, P("vt_ss256_ref.exr"), "--step", str(a.ref_step),
                       "--width", str(m), "--height", str(m))
    b256 = vt.bench(ss_scene, m, 1, a.repeat, out=P("vt_ss256"))
    c256 = vt.render(ss_scene, P("vt_ss256_cpu.exr"), "--width", str(m), "--height", str(m))
    img_ref256, img_ss256 = Img(P("vt_ss256_ref.exr")), Img(P("vt_ss256.exr"))
    e_ss256 = rel_rmse(img_ss256, img_ref256)
    path_res = {"two_pass_256": {"seconds": median(b256["totals"]), "cpu": c256["cpu"], "error": e_ss256,
                                 "bench": b256, "ref_seconds": ref256["seconds"]}}
    cases = [
        ("ss", scene_variant("scenes/bench/bench_ms.toml", P("path_ss.toml"),
                             render_keys={"max_depth": "1"}, replace={"albedo": "0.9"})),
        ("ms", scene_variant("scenes/bench/bench_ms.toml", P("path_ms.toml"))),
    ]
    ms_ref = None
    for case, scene in cases:
        say(f"  -- ({load()}) {'single scattering (albedo 0.9; max_depth 1 / Mitsuba 2)' if case == 'ss' else 'all orders (albedo 0.99; max_depth -1)'}")
        if case == "ss":
            ref_img = img_ref256
            say(f"  reference: two-pass, step {a.ref_step} ({ref256['seconds']:.2f} s), mean {ref_img.mean:.5e}")
        else:
            rr = vt.render(scene, P("vt_ms_ref.exr"), "--spp", str(a.ref_spp), "--seed", "7919",
                           "--width", str(m), "--height", str(m))
            ref_img = ms_ref = Img(P("vt_ms_ref.exr"))
            say(f"  reference: voltrace path {a.ref_spp} spp, other seed ({rr['seconds']:.2f} s), mean "
                f"{ref_img.mean:.5e}, standard error {ref_img.se_mean():.2e}, pixel noise {ref_img.noise():.3f}")
            path_res["ms_ref"] = {"seconds": rr["seconds"], "spp": a.ref_spp, "mean": ref_img.mean,
                                  "noise": ref_img.noise()}
        r1 = vt.render(scene, P(f"vt_path_{case}.exr"), "--spp", str(a.spp),
                       "--width", str(m), "--height", str(m))
        img = Img(P(f"vt_path_{case}.exr"))
        se, noise = img.se_mean(), img.noise()
        ref_noise2 = (ref_img.noise() or 0.0) ** 2
        e_meas = rel_rmse(img, ref_img)
        z = z_score(img.mean, se, ref_img.mean, ref_img.se_mean())
        say(f"  voltrace path: {r1['seconds']:.2f} s, mean {img.mean:.5e} (standard error {se:.2e}), "
            f"pixel noise {noise:.3f} (variance layer; {math.sqrt(max(e_meas ** 2 - ref_noise2, 0)):.3f} "
            f"against the reference)")
        check(f"path {case} mean against the reference", abs(z) < Z_FAIL, f"{z:+.2f} standard errors")
        row = {"voltrace": {"seconds": [r1["seconds"]], "cpus": [r1["cpu"]], "mean": img.mean, "se": se,
                            "noise": noise, "spp": a.spp}, "mitsuba": {}}
        for v, env in variants:
            r, err = mitsuba(py, v, case, m, a.spp, P(f"mi_{v}_{case}"), env)
            if err:
                say(f"  Mitsuba {v}: {err}")
                continue
            mimg = Img(P(f"mi_{v}_{case}.npy"))
            mse, mnoise = mitsuba_noise(mimg, ref_img)
            z_ref = z_score(mimg.mean, mse, ref_img.mean, ref_img.se_mean())
            z_vt = z_score(mimg.mean, mse, img.mean, se)
            r.update({"mean": mimg.mean, "se": mse, "noise": mnoise})
            row["mitsuba"][v] = r
            say(f"  Mitsuba {v}: {r['seconds']:.2f} s (wall {r['wall']:.1f} s, CPU {r['cpu']:.1f} s), mean {mimg.mean:.5e} "
                f"(standard error {mse:.2e}), pixel noise {mnoise:.3f}")
            check(f"Mitsuba {v} {case} mean against voltrace path", abs(z_vt) < Z_FAIL,
                  f"{z_vt:+.2f} standard errors (against the reference: {z_ref:+.2f})")
        r2 = vt.render(scene, P(f"vt_path_{case}_again.exr"), "--spp", str(a.spp),
                       "--width", str(m), "--height", str(m))
        row["voltrace"]["seconds"].append(r2["seconds"])
        row["voltrace"]["cpus"].append(r2["cpu"])
        row["voltrace"]["cpu"] = min(row["voltrace"]["cpus"])
        # The work: density lookups per frame (from `voltrace bench` at a quarter of the samples).
        q = max(1, a.spp // 4)
        bw = vt.bench(scene, m, q, 1)
        row["voltrace"]["density_lookups"] = bw["density_lookups"] * a.spp / q
        row["voltrace"]["time"] = sum(row["voltrace"]["seconds"]) / len(row["voltrace"]["seconds"])
        say(f"  voltrace path again after the peers: {r2['seconds']:.2f} s (CPU {r1['cpu']:.2f} s, then "
            f"{r2['cpu']:.2f} s); "
            f"{row['voltrace']['density_lookups'] / 1e6:.1f} M density lookups per frame")
        path_res[case] = row

    # 4. p1 on the all-orders case
    say(f"\n== p1 (all orders, albedo 0.99), {m} x {m}, {a.p1_spp} spp, against the path reference ({load()})")
    p1_scene = scene_variant("scenes/bench/bench_ms.toml", P("p1_ms.toml"),
                             replace={"integrator": '"p1"'})
    rp = vt.render(p1_scene, P("vt_p1.exr"), "--spp", str(a.p1_spp), "--width", str(m), "--height", str(m))
    bp = vt.bench(p1_scene, m, a.p1_spp, 1)
    p1_img = Img(P("vt_p1.exr"))
    e_p1_meas = rel_rmse(p1_img, ms_ref)
    e_p1 = math.sqrt(max(e_p1_meas ** 2 - ms_ref.noise() ** 2, 0.0))
    say(f"  voltrace p1: {rp['seconds']:.2f} s (light pass {rp['light']:.2f} s, solve {rp.get('solve', 0):.2f} s, "
        f"{rp.get('iterations', 0)} CG iterations, eye pass {rp['eye']:.2f} s); relative RMSE "
        f"{e_p1_meas:.3f} against the reference, {e_p1:.3f} without the reference's noise; mean "
        f"{p1_img.mean:.5e}")
    path_res["p1"] = {"render": rp, "bench": bp, "error": e_p1, "error_measured": e_p1_meas,
                      "mean": p1_img.mean}
    results["path"] = path_res

    if roof:
        say(f"\n== machine rates again, after the renders ({load()}); the floors take the better of the two")
        text, _ = must(vt.cmd("roofline", "--density", DENSITY, "--json", P("roofline_end.json"),
                              "--seconds", "0.2", "--trials", "3"))
        for line in text.rstrip().splitlines()[1:]:
            say("  " + line)
        end = json.load(open(P("roofline_end.json")))
        results["roofline_end"] = end
        roof = {k: (max(v, end[k]) if isinstance(v, (int, float)) else v) for k, v in roof.items()}

    # ------------------------------------------------------------ the table
    load1 = os.getloadavg()
    results["machine"]["load_end"] = load1
    say(f"\n== summary ({time.time() - t_start:.0f} s; load average {load0[0]:.2f} at the start, "
        f"{load1[0]:.2f} at the end; times are each renderer's own render time, scene loading excluded)")
    rows = []  # (case, vt s, vt cpu, vt quality, peer, peer s, peer cpu, peer quality)

    def best_peer(cands):
        cands = [c for c in cands if c[1]]
        return min(cands, key=lambda c: c[1]) if cands else (None, None, None)

    # SS two-pass vs vdb_render
    for r in vdb_rows.values():
        first = r["label"] == "half-voxel steps"
        rows.append(((f"single scattering {n}^2, two-pass" if first else "  (same, vdb_render at its defaults)"),
                     t_ss, cpu_ss, f"error {e_vt:.1e}", f"vdb_render {r['label']}",
                     r["seconds"], r["cpu"], f"error {r['error']:.1e}"))
    if "vdb_0.5_0.5" in vdb_rows:
        r = vdb_rows["vdb_0.5_0.5"]
        rows.append(("  (same, two-pass at step 1)", t_ss1, None, f"error {e_vt1:.1e}",
                     f"vdb_render {r['label']}", r["seconds"], r["cpu"], f"error {r['error']:.1e}"))
    if not vdb_rows:
        rows.append((f"single scattering {n}^2, two-pass", t_ss, cpu_ss, f"error {e_vt:.1e}",
                     None, None, None, ""))
    # path rows: equal samples per pixel
    for case in ("ss", "ms"):
        row = path_res[case]
        vtr = row["voltrace"]
        peer, t_peer, c_peer = best_peer([(f"Mitsuba {v}", r["seconds"], r["cpu"])
                                          for v, r in row["mitsuba"].items()])
        pr = row["mitsuba"].get(peer.split()[-1]) if peer else None
        rows.append((f"path {'SS' if case == 'ss' else 'MS'} {m}^2, {a.spp} spp", vtr["time"], vtr["cpu"],
                     f"noise {vtr['noise']:.3f}", peer, t_peer, c_peer,
                     (f"noise {pr['noise']:.3f}" if pr else "")))
        if pr:
            # Time to equal pixel noise: t * noise^2 is constant for a Monte Carlo renderer.
            row["equal_noise_speedup"] = (t_peer * pr["noise"] ** 2) / (vtr["time"] * vtr["noise"] ** 2)

    # The approximations against Mitsuba's time to reach their error (its noise falls as
    # 1 / sqrt(spp), its time grows as spp; extrapolated from the measured run).
    def mitsuba_time_to(case, err):
        best = None
        for v, r in path_res[case]["mitsuba"].items():
            if r["noise"] > 0 and err > 0:
                k = (r["noise"] / err) ** 2
                if best is None or r["seconds"] * k < best[0]:
                    best = (r["seconds"] * k, r["cpu"] * k, v, r["spp"] * k)
        return best

    mt = mitsuba_time_to("ss", e_ss256)
    tp = path_res["two_pass_256"]
    rows.append((f"single scattering {m}^2, two-pass, to its error", tp["seconds"], tp["cpu"],
                 f"error {e_ss256:.1e}", f"Mitsuba {mt[2]}, ~{mt[3]:.3g} spp (extrap.)" if mt else None,
                 mt[0] if mt else None, mt[1] if mt else None, f"error {e_ss256:.1e}" if mt else ""))
    mt = mitsuba_time_to("ms", e_p1)
    rows.append((f"all orders {m}^2, p1, to its error", rp["seconds"], rp["cpu"], f"error {e_p1:.3f}",
                 f"Mitsuba {mt[2]}, ~{mt[3]:.3g} spp (extrap.)" if mt else None,
                 mt[0] if mt else None, mt[1] if mt else None, f"error {e_p1:.3f}" if mt else ""))
    results["rows"] = rows

    w0 = max(len(r[0]) for r in rows)
    w4 = max(len(r[4] or "(none)") for r in rows)
    head = (f"{'case':<{w0}} | {'voltrace s':>10} {'CPU s':>7} {'':<13} | {'best peer':<{w4}} {'peer s':>9} "
            f"{'CPU s':>9} {'':<13} | {'speed-up':>8} {'(CPU)':>8}")
    say(head)
    say("-" * len(head))
    for name, t, c, q, peer, tp_, cp, qp in rows:
        f9 = lambda v: f"{v:9.2f}" if v else f"{'-':>9}"  # noqa: E731
        sp = f"{tp_ / t:7.1f}x" if tp_ else f"{'-':>8}"
        spc = f"{cp / c:7.1f}x" if cp and c else f"{'-':>8}"
        cs = f"{c:>7.2f}" if c else f"{'-':>7}"
        say(f"{name:<{w0}} | {t:>10.3f} {cs} {q:<13} | {peer or '(none)':<{w4}} {f9(tp_)} {f9(cp)} "
            f"{qp:<13} | {sp} {spc}")
    say("(speed-up: peer time / voltrace time, wall clock of each renderer's own render, and CPU "
        "seconds of all threads; voltrace's CPU is its whole render process)")
    for case in ("ss", "ms"):
        row = path_res[case]
        if "equal_noise_speedup" in row:
            say(f"path {case.upper()} at equal pixel noise (time x noise^2): {row['equal_noise_speedup']:.1f}x "
                f"faster than the best Mitsuba variant")

    # ------------------------------------------------------------ roofline
    if roof:
        th = roof["threads"]
        r_rays, r_rand = roof["lookups_rays_1"], roof["lookups_random_1"]
        bw_cache = roof["cache_triad_all"]
        say(f"\n== roofline: floor = work / (one-thread rate x {th} threads); rates measured above "
            f"({r_rays / 1e6:.1f} M lookups/s along rays, {r_rand / 1e6:.1f} M/s at random points, "
            f"{bw_cache / 1e9:.1f} GB/s cache-resident triad on {th} threads)")
        fl = []
        b = b1
        work = b["density_lookups"] + b["light_lookups"]
        fl.append((f"two-pass {n}^2", f"{b['density_lookups'] / 1e6:.1f} M density + {b['light_lookups'] / 1e6:.1f} M light-grid lookups",
                   work / (r_rays * th), t_ss))
        b = b1c
        work = b["density_lookups"] + b["light_lookups"]
        fl.append((f"two-pass {n}^2 step 1", f"{b['density_lookups'] / 1e6:.1f} M density + {b['light_lookups'] / 1e6:.1f} M light-grid lookups",
                   work / (r_rays * th), t_ss1))
        b = path_res["two_pass_256"]["bench"]
        work = b["density_lookups"] + b["light_lookups"]
        fl.append((f"two-pass {m}^2", f"{b['density_lookups'] / 1e6:.1f} M density + {b['light_lookups'] / 1e6:.1f} M light-grid lookups",
                   work / (r_rays * th), path_res["two_pass_256"]["seconds"]))
        for case in ("ss", "ms"):
            vtr = path_res[case]["voltrace"]
            fl.append((f"path {case.upper()} {m}^2 {a.spp} spp", f"{vtr['density_lookups'] / 1e6:.1f} M density lookups (random access)",
                       vtr["density_lookups"] / (r_rand * th), vtr["time"]))
        bp_ = path_res["p1"]["bench"]
        it = rp.get("iterations", 0)
        cells = (128 // 2) * (128 // 2) * (64 // 2)
        bytes_cg = 184.0 * cells * it  # the CG iteration as implemented: 23 f64 streams per cell
        look = bp_["density_lookups"] + 2 * bp_["light_lookups"]  # + one P1-field lookup per light lookup
        fl_p1 = look / (r_rays * th) + bytes_cg / bw_cache
        fl.append((f"p1 {m}^2 {a.p1_spp} spp", f"{bp_['density_lookups'] / 1e6:.1f} M density + {2 * bp_['light_lookups'] / 1e6:.1f} M light/P1 lookups; "
                   f"{it} CG iterations x {cells} cells x 184 B = {bytes_cg / 1e9:.2f} GB", fl_p1, rp["seconds"]))
        results["floors"] = fl
        wl = max(len(x[0]) for x in fl)
        ww = max(len(x[1]) for x in fl)
        say(f"{'mode':<{wl}} {'work':<{ww}} {'floor s':>8} {'measured s':>10} {'ratio':>6}")
        for name, work, floor, meas in fl:
            say(f"{name:<{wl}} {work:<{ww}} {floor:>8.3f} {meas:>10.3f} {meas / floor:>6.1f}")

    failed = [c for c in checks if not c[1]]
    say(f"\nchecks: {len(checks) - len(failed)} passed, {len(failed)} failed"
        + "".join(f"\n  FAIL {c[0]}: {c[2]}" for c in failed))
    results["checks"] = checks
    with open(P("peers.json"), "w") as f:
        json.dump(results, f, indent=1, default=str)
    with open(P("peers.txt"), "w") as f:
        f.write("\n".join(log_lines) + "\n")
    say(f"(log: {P('peers.txt')}, figures: {P('peers.json')})")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
