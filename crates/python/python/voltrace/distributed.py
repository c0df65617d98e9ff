"""voltrace.distributed: a scene's frames and tiles as Ray tasks.

Every (frame, tile) of a job is one Ray task that loads the scene for its frame
(``voltrace.load_file(path, frame=N)`` or ``voltrace.load_dict(d, frame=N)``: the
``{frame}`` substitution, the camera keyframes and the frame's seed of
``voltrace render --frames``) and renders its band of rows
(``voltrace.render(scene, tile=(i, n))``) in Rust on a worker. The driver (the process
that calls :func:`render_frames`) stitches the bands of a frame and writes the frame
with the command line's writers, each file atomically (a temporary file renamed into
place), to ``OUT/NAME_NNNN.exr`` and ``OUT/NAME_NNNN.png``: the same names and the same
bytes as ``voltrace render SCENE --frames A..B -o OUT/NAME.png``.

- Inputs: a scene *file* is read by the workers at its absolute path, so the file and
  the density files it names must be at that path on every node (a shared directory:
  NFS, a Kubernetes volume, or the same container image). A scene *dict* (numpy
  densities included) is put once in Ray's object store; every task gets it from there
  (numpy arrays arrive as read-only views of the node's shared memory, then one copy is
  made into the renderer's grid).
- Outputs: only the driver writes, so only the driver needs the output directory.
- Resume: frames whose files all exist are skipped (``force=True`` renders them again).
  A frame is written only once all its tiles are in, EXR then PNG, each atomically, so a
  killed job never leaves a half-written file and a re-run redoes at most the frames that
  were in flight.
- Faults: a task whose worker process dies (killed, out of memory, node lost) is
  retried by Ray (``max_retries``, default 3) on any worker. A scene that fails on a
  worker (a missing density file, a bad key) is not retried (it would fail again): it is
  reported naming the frame, the tile, the worker and the renderer's message, and every
  other frame still finishes; :func:`render_frames` then raises
  :class:`DistributedError` listing the failures.
- Cluster: ``address=None`` or ``"local"`` starts a local Ray instance on this machine
  (``num_cpus`` workers); ``"auto"`` joins the cluster started here by ``ray start``;
  ``"HOST:PORT"`` a running head node (GCS port, 6379 by default); ``"ray://HOST:10001"``
  goes through Ray Client. An address that does not answer raises
  :class:`ClusterUnreachable`.

Command line::

    python -m voltrace.distributed SCENE --frames 0..24 --out DIR [--tiles N]
        [--address local|auto|HOST:PORT|ray://HOST:PORT] [--num-cpus N]
        [--width W --height H --spp S --seed S --integrator I --max-depth D]
        [--layers depth,transmittance,scattering] [--no-png] [--no-exr] [--force] [-q]

Exit status 0 when every frame is written, 1 when some failed (the others are written),
2 for bad arguments or an unreachable cluster.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import pathlib
import socket
import sys
import time
from typing import Any, Callable, Iterable, Optional, Sequence, Union

import numpy as np

__all__ = [
    "ClusterUnreachable",
    "DistributedError",
    "Failure",
    "JobResult",
    "connect",
    "frame_files",
    "frame_range",
    "render_frames",
    "main",
]


class ClusterUnreachable(ConnectionError):
    """The Ray cluster at the given address cannot be reached."""


@dataclasses.dataclass
class Failure:
    """A frame (or one tile of it) that failed on a worker."""

    frame: int
    tile: int
    tiles: int
    message: str
    worker: str = ""

    def __str__(self) -> str:
        where = f"frame {self.frame}"
        if self.tiles > 1:
            where += f", tile {self.tile}/{self.tiles}"
        on = f" (on {self.worker})" if self.worker else ""
        return f"{where}{on}: {self.message}"


class DistributedError(RuntimeError):
    """Some frames failed; every other frame was written. ``failures`` lists them and
    ``result`` is the job's :class:`JobResult`."""

    def __init__(self, failures: Sequence[Failure], result: "JobResult"):
        self.failures = list(failures)
        self.result = result
        frames = sorted({f.frame for f in failures})
        lines = [
            f"{len(frames)} of {len(result.frames)} frames failed "
            f"({len(result.rendered)} written, {len(result.skipped)} already there):"
        ]
        lines += [f"  {f}" for f in failures]
        super().__init__("\n".join(lines))


@dataclasses.dataclass
class JobResult:
    """What a job did: frames asked for, written and skipped, failures, the wall time
    of the job (connection excluded), and per task the worker-side seconds (scene load
    plus render) with the worker that ran it."""

    frames: list
    rendered: list = dataclasses.field(default_factory=list)
    skipped: list = dataclasses.field(default_factory=list)
    failures: list = dataclasses.field(default_factory=list)
    seconds: float = 0.0
    task_seconds: list = dataclasses.field(default_factory=list)
    workers: set = dataclasses.field(default_factory=set)
    tasks: int = 0


def frame_range(s: str, flag: str = "--frames") -> range:
    """``A..B`` (B excluded), ``A..=B`` or ``N``, as ``voltrace render --frames``."""

    def num(t: str) -> int:
        t = t.strip()
        if not t.isdigit():
            raise ValueError(f'{flag} {s}: "{t}" is not a frame number')
        return int(t)

    if "..=" in s:
        a, b = s.split("..=", 1)
        r = range(num(a), num(b) + 1)
    elif ".." in s:
        a, b = s.split("..", 1)
        r = range(num(a), num(b))
    else:
        n = num(s)
        r = range(n, n + 1)
    if len(r) == 0:
        raise ValueError(f"{flag} {s}: the range holds no frame (use A..B with A < B)")
    return r


def frame_files(out: Union[str, os.PathLike], name: str, frame: int, formats: Iterable[str]) -> dict:
    """The files of `frame`: ``{ext: OUT/NAME_NNNN.ext}`` (the command line's names)."""
    out = pathlib.Path(out)
    return {ext: out / f"{name}_{frame:04d}.{ext}" for ext in formats}


def _import_ray():
    try:
        import ray  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the installation
        raise ImportError(
            "voltrace.distributed needs Ray: pip install 'ray>=2.9' "
            "(or pip install './crates/python[distributed]')"
        ) from e
    return ray


def connect(address: Optional[str] = None, num_cpus: Optional[int] = None, timeout: float = 10.0, **init_kwargs):
    """Connects this process to a Ray cluster (see the module's documentation for
    `address`); a no-op when Ray is already initialised here. Raises
    :class:`ClusterUnreachable` with the reason when the cluster does not answer."""
    ray = _import_ray()
    if address not in (None, "", "local", "auto") and not address.startswith("ray://"):
        host, sep, port = address.rpartition(":")
        if not sep or not port.isdigit() or not host:
            raise ClusterUnreachable(
                f"--address {address}: expected local, auto, HOST:PORT or ray://HOST:PORT"
            )
        try:
            speaks_grpc = _speaks_http2(host.strip("[]"), int(port), timeout)
        except OSError as e:
            raise ClusterUnreachable(
                f"cannot reach the Ray cluster at {address}: {e.strerror or e} "
                f"(is a head node running there? `ray start --head --port {port}`)"
            ) from None
        if not speaks_grpc and os.environ.get("RAY_USE_TLS", "0") in ("0", "", "false"):
            # Ray would retry such an address for minutes
            raise ClusterUnreachable(
                f"cannot reach the Ray cluster at {address}: something listens there, but "
                f"not a Ray head node (its GCS port, 6379 by default, speaks gRPC)"
            )
    if ray.is_initialized():
        return ray
    init_kwargs.setdefault("include_dashboard", False)
    init_kwargs.setdefault("log_to_driver", True)
    try:
        if address in (None, "", "local"):
            ray.init(address="local", num_cpus=num_cpus, **init_kwargs)
        else:
            if num_cpus is not None:
                raise ValueError("num_cpus applies to a local cluster only (address local)")
            init_kwargs.pop("include_dashboard")
            ray.init(address=address, **init_kwargs)
    except (ConnectionError, RuntimeError, TimeoutError) as e:
        raise ClusterUnreachable(f"cannot connect to the Ray cluster at {address}: {e}") from None
    return ray


def _speaks_http2(host: str, port: int, timeout: float) -> bool:
    """Whether the server at host:port answers the HTTP/2 preface with a SETTINGS frame
    (as Ray's GCS, a gRPC server, does). Raises OSError when nothing listens."""
    with socket.create_connection((host, port), timeout=timeout) as c:
        c.settimeout(timeout)
        c.sendall(b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0]))
        head = b""
        try:
            while len(head) < 9:
                chunk = c.recv(9 - len(head))
                if not chunk:
                    break
                head += chunk
        except socket.timeout:
            return False
        return len(head) == 9 and head[3] == 4


# The task. Its process title on a worker is "ray::_render_tile" while it runs.
def _render_tile(scene, frame, tile, tiles, overrides, layers, threads):
    import voltrace

    t0 = time.perf_counter()
    worker = f"{socket.gethostname()} pid {os.getpid()}"
    try:
        if isinstance(scene, dict):
            s = voltrace.load_dict(scene["scene"], base=scene["base"], frame=frame)
        else:
            s = voltrace.load_file(scene, frame=frame, **overrides)
        img, channels = voltrace.render(
            s, layers=list(layers), tile=(tile, tiles) if tiles > 1 else None, threads=threads
        )
    except Exception as e:  # the scene's own message, to be reported for this frame
        return {"ok": False, "error": str(e) or type(e).__name__, "worker": worker}
    return {
        "ok": True,
        "rgba": img,
        "channels": channels,
        "exposure": s.exposure,
        "tonemap": s.tonemap,
        "dither": s.dither,
        "alpha": s.alpha,
        "png_bits": s.png_bits,
        "exr_half": s.exr_half,
        "exr_compression": s.exr_compression,
        "seconds": time.perf_counter() - t0,
        "worker": worker,
    }


def _crash_message(e) -> str:
    text = str(e).strip().splitlines()
    return text[-1] if text else type(e).__name__


def render_frames(
    scene: Union[str, os.PathLike, dict],
    frames: Iterable[int],
    out: Union[str, os.PathLike],
    *,
    tiles: int = 1,
    name: Optional[str] = None,
    formats: Sequence[str] = ("exr", "png"),
    layers: Sequence[str] = (),
    overrides: Optional[dict] = None,
    base: Union[str, os.PathLike] = ".",
    address: Optional[str] = None,
    num_cpus: Optional[int] = None,
    cpus_per_task: float = 1,
    threads: Optional[int] = None,
    max_retries: int = 3,
    force: bool = False,
    progress: Union[bool, Callable[[str], Any]] = True,
) -> JobResult:
    """Renders `frames` of `scene` (a scene file, or a dict as ``voltrace.load_dict``
    takes, relative paths from `base`) on a Ray cluster into the folder `out`, each
    frame as `tiles` horizontal bands (tasks); see the module's documentation.

    `overrides`: the command line's ``width``, ``height``, ``spp``, ``seed``, ``step``,
    ``integrator``, ``max_depth``, applied before the scene is built. `layers`: EXR
    layers as ``voltrace render --layers``. `name`: the files' stem (default the scene
    file's stem, ``"frame"`` for a dict). `threads`: renderer threads per task (default
    `cpus_per_task`, rounded up). `progress`: print a line per finished tile and frame
    to stderr, or a callable given each line.

    Returns a :class:`JobResult`; raises :class:`DistributedError` (after every other
    frame is written) when frames failed, :class:`ClusterUnreachable` when `address`
    does not answer, ``ValueError`` for bad arguments.
    """
    frames = list(frames)
    formats = tuple(formats)
    if not frames:
        raise ValueError("frames: no frame to render")
    if any((not isinstance(f, (int, np.integer))) or f < 0 for f in frames):
        raise ValueError("frames: expected frame numbers >= 0")
    frames = [int(f) for f in frames]
    if not formats or any(f not in ("exr", "png") for f in formats):
        raise ValueError(f"formats {list(formats)}: expected some of exr, png")
    if layers and "exr" not in formats:
        raise ValueError("layers adds EXR layers: it needs the EXR format")
    if not isinstance(tiles, int) or tiles < 1:
        raise ValueError(f"tiles {tiles}: must be at least 1")
    overrides = dict(overrides or {})
    known = {"width", "height", "spp", "seed", "step", "integrator", "max_depth"}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ValueError(f"overrides: unknown {', '.join(unknown)} (expected some of {', '.join(sorted(known))})")
    if threads is None:
        threads = max(1, int(np.ceil(cpus_per_task)))

    if callable(progress):
        say = progress
    elif progress:
        def say(line):
            print(line, file=sys.stderr, flush=True)
    else:
        def say(line):
            pass

    out = pathlib.Path(out)
    if isinstance(scene, dict):
        name = name or "frame"
        d = dict(scene)
        if overrides:
            render_table = dict(d.get("render", {}))
            for k, v in overrides.items():
                render_table[k] = v
            d["render"] = render_table
        spec_local = {"scene": d, "base": str(pathlib.Path(base).resolve())}
    else:
        path = pathlib.Path(scene).resolve()
        name = name or path.stem
        spec_local = str(path)

    result = JobResult(frames=frames)
    todo = []
    for f in frames:
        files = frame_files(out, name, f, formats)
        if not force and all(p.exists() for p in files.values()):
            result.skipped.append(f)
        else:
            todo.append(f)
    if result.skipped:
        say(f"{len(result.skipped)} of {len(frames)} frames already in {out}: skipped")
    if not todo:
        return result

    ray = connect(address, num_cpus=num_cpus)
    out.mkdir(parents=True, exist_ok=True)
    task = ray.remote(_render_tile).options(
        num_cpus=cpus_per_task, max_retries=max_retries, retry_exceptions=False
    )
    start = time.perf_counter()
    spec = ray.put(spec_local) if isinstance(spec_local, dict) else spec_local
    want_layers = tuple(layers) if "exr" in formats else ()
    pending = {}
    for f in todo:
        for t in range(tiles):
            ref = task.remote(spec, f, t, tiles, overrides, want_layers, threads)
            pending[ref] = (f, t)
    result.tasks = len(pending)
    parts: dict = {f: {} for f in todo}
    failed: set = set()
    total_tiles = len(pending)
    tiles_done = 0

    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            f, t = pending.pop(ref)
            tiles_done += 1
            try:
                r = ray.get(ref)
            except ray.exceptions.RayError as e:  # the worker died more than max_retries times
                r = {"ok": False, "error": f"the task was lost ({type(e).__name__}): {_crash_message(e)}", "worker": ""}
            if not r["ok"]:
                fail = Failure(frame=f, tile=t, tiles=tiles, message=r["error"], worker=r["worker"])
                result.failures.append(fail)
                failed.add(f)
                parts.pop(f, None)
                say(f"FAILED {fail}")
                continue
            result.task_seconds.append(r["seconds"])
            result.workers.add(r["worker"])
            if f in failed:
                continue
            parts[f][t] = r
            if tiles > 1:
                say(f"frame {f} tile {t}/{tiles} done on {r['worker']} in {r['seconds']:.2f} s "
                    f"({tiles_done}/{total_tiles} tiles)")
            if len(parts[f]) == tiles:
                done = parts.pop(f)
                _write_frame(out, name, f, [done[i] for i in range(tiles)], formats)
                result.rendered.append(f)
                n = len(result.rendered) + len(result.skipped)
                say(f"frame {f} written ({n}/{len(frames)} frames, {tiles_done}/{total_tiles} tiles, "
                    f"{time.perf_counter() - start:.1f} s) -> {out / f'{name}_{f:04d}'}.{{{','.join(formats)}}}")
    result.seconds = time.perf_counter() - start
    result.rendered.sort()
    if result.failures:
        result.failures.sort(key=lambda x: (x.frame, x.tile))
        raise DistributedError(result.failures, result)
    return result


def _write_frame(out, name, frame, bands, formats):
    """Stitches a frame's bands (in order) and writes it, each file atomically."""
    if len(bands) == 1:
        rgba, channels = bands[0]["rgba"], bands[0]["channels"]
    else:
        rgba = np.concatenate([b["rgba"] for b in bands], axis=0)
        channels = {k: np.concatenate([b["channels"][k] for b in bands], axis=0) for k in bands[0]["channels"]}
    import voltrace

    files = frame_files(out, name, frame, formats)
    if "exr" in files:
        voltrace.write_exr(
            files["exr"],
            rgba,
            channels or None,
            half=bands[0]["exr_half"],
            compression=bands[0]["exr_compression"],
        )
    if "png" in files:
        b = bands[0]
        voltrace.write_png(
            files["png"],
            rgba,
            exposure=b["exposure"],
            tonemap=b["tonemap"],
            dither=b["dither"],
            alpha=b["alpha"],
            bits=b["png_bits"],
        )


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m voltrace.distributed",
        description="Render a scene's frames (and tiles) on a Ray cluster; frames already in OUT are skipped.",
    )
    p.add_argument("scene", help="the scene file (TOML); it and its density files must be readable at the same path on every node")
    p.add_argument("--frames", required=True, help="A..B (B excluded), A..=B, or N")
    p.add_argument("--out", required=True, help="output folder: NAME_NNNN.exr / .png (written by this process only)")
    p.add_argument("--name", help="file stem (default the scene file's stem)")
    p.add_argument("--tiles", type=int, default=1, help="horizontal bands per frame, one task each (default 1)")
    p.add_argument("--address", default="local", help="local (start Ray here, default), auto, HOST:PORT or ray://HOST:PORT")
    p.add_argument("--num-cpus", type=int, help="with --address local: workers (CPUs) of the local cluster")
    p.add_argument("--cpus-per-task", type=float, default=1, help="Ray CPUs (and renderer threads) per task (default 1)")
    p.add_argument("--max-retries", type=int, default=3, help="retries of a task whose worker died (default 3)")
    for key, typ in [("width", int), ("height", int), ("spp", int), ("seed", int), ("step", float), ("integrator", str)]:
        p.add_argument(f"--{key}", type=typ, help=f"override render.{key}")
    p.add_argument("--max-depth", type=int, help="override render.max_depth")
    p.add_argument("--layers", default="", help="extra EXR layers, comma-separated: depth, transmittance, scattering, albedo, normal")
    p.add_argument("--no-png", action="store_true", help="skip the PNG")
    p.add_argument("--no-exr", action="store_true", help="skip the EXR")
    p.add_argument("--force", action="store_true", help="render frames even where their files exist")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    a = p.parse_args(argv)

    def fail(message, code):
        print(f"error: {message}", file=sys.stderr)
        return code

    try:
        frames = frame_range(a.frames)
    except ValueError as e:
        return fail(e, 2)
    formats = tuple(f for f, skip in (("exr", a.no_exr), ("png", a.no_png)) if not skip)
    if not formats:
        return fail("--no-png and --no-exr: nothing to write", 2)
    if not pathlib.Path(a.scene).is_file():
        return fail(f"{a.scene}: cannot read scene file (no such file)", 2)
    overrides = {k: getattr(a, k) for k in ("width", "height", "spp", "seed", "step", "integrator", "max_depth")
                 if getattr(a, k) is not None}
    layers = [x for x in a.layers.split(",") if x]
    try:
        r = render_frames(
            a.scene, frames, a.out, tiles=a.tiles, name=a.name, formats=formats, layers=layers,
            overrides=overrides, address=a.address, num_cpus=a.num_cpus, cpus_per_task=a.cpus_per_task,
            max_retries=a.max_retries, force=a.force, progress=not a.quiet,
        )
    except ClusterUnreachable as e:
        return fail(e, 2)
    except DistributedError as e:
        return fail(e, 1)
    except ValueError as e:
        return fail(e, 2)
    if not a.quiet:
        print(f"{len(r.rendered)} frames rendered, {len(r.skipped)} already there, in {r.seconds:.1f} s "
              f"({r.tasks} tasks on {len(r.workers)} workers)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
