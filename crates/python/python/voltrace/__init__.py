"""voltrace: ray tracing volume densities (Kajiya & Von Herzen 1984) from Python.

Scenes come from a scene file, TOML text, or a dict that mirrors the TOML file
(docs/SCENES.md): the same keys, the same checks, the same error messages. A medium's
``density`` (and ``albedo_grid``, ``emission_grid``, ``temperature_grid``) may be a
numpy array of shape ``(nz, ny, nx)``, index ``[z][y][x]`` as an ``.npy`` file, or
``{"type": "array", "data": array, "layout": "sparse"}``.

    import numpy as np, voltrace
    rho = voltrace.noise(dims=(64, 64, 32), seed=7, edge_fade=0.2)   # (32, 64, 64) float32
    scene = voltrace.load_dict({
        "render": {"width": 160, "height": 90, "spp": 4},
        "camera": {"position": [0.5, -1.25, 0.36], "look_at": [0.5, 0.5, 0.2], "fov": 30.0},
        "light": [{"type": "directional", "direction": [-0.6, -0.45, 0.65], "irradiance": 14.0}],
        "medium": [{"kappa": 48.0, "albedo": 0.95, "density": rho}],
    })
    rgba = voltrace.render(scene, integrator="path", spp=16)          # (90, 160, 4) float32

Functions:

- ``load_file(path, frame=None, width=None, height=None, spp=None, seed=None,
  step=None, integrator=None, max_depth=None)``, ``load_toml(text, base=".",
  name="<string>", frame=None)``, ``load_dict(scene, base=".", frame=None)`` ->
  ``Scene`` (``width``, ``height``, ``spp``, ``integrator``, ``layouts``, ``frame``,
  ``keyframes``, ``exposure``, ``tonemap``). With ``frame=N`` the scene is frame N of
  its animation exactly as ``voltrace render --frames N`` renders it: every
  ``{frame}`` / ``{frame:04}`` in the text becomes N before parsing (density
  sequences, particle frames), the camera follows its keyframes, and the seed is keyed
  by the frame. ``load_file``'s other keywords are the command line's overrides,
  applied before the scene is built (as ``--width`` and so on).
- ``load_mitsuba(path, **params)`` -> ``Scene``: a Mitsuba 3 XML scene (the plugins of
  docs/MITSUBA.md); each keyword sets one of its ``<default>`` parameters, as
  ``voltrace render scene.xml -D spp=64``: ``load_mitsuba("s.xml", spp=64)``.
- ``Scene.set(key, value)`` sets any key of a loaded scene, written as errors write it
  (``"camera.position"``, ``"light[0].direction"``, ``"medium[0].phase.g"``), for the
  renders that follow; the value is checked as loading checks it, and a rejected one
  changes nothing. Only what the key touches is built again: ``camera``, ``render``
  and ``output`` keys keep pass 1 (the light grids of ``single_scatter`` and ``p1``,
  P1's solution) unless the integrator, step or light grid settings change; lights,
  surfaces and the background build pass 1 again; a grid medium's ``kappa`` and
  ``albedo`` change in place, other medium keys build the medium again (a dict whose
  media hold numpy arrays takes only those two). ``Scene.to_toml()`` is the scene's
  text with the values set (the file's comments and layout kept), which ``voltrace
  render`` renders to the same image (a Mitsuba scene has no such text: give its
  parameters to ``load_mitsuba``). In Jupyter a ``Scene`` shows as its picture
  (``_repr_png_``: rendered with its own settings, tone-mapped as its PNG).
- ``render(scene, integrator=None, spp=None, width=None, height=None, seed=None,
  max_depth=None, layers=None, window=None, tile=None, threads=None)`` -> RGBA float32
  ``(height, width, 4)`` (linear radiance; alpha = 1 - transmittance), or with
  ``layers`` (some of ``"depth"``, ``"transmittance"``, ``"scattering"``; ``[]`` for
  none) the tuple ``(rgba, {channel: (height, width)})`` with the EXR layers' channels
  (``"Z"``, ``"transmittance.Y"``, ``"single.R"``, ..., and ``"variance.R"``, ... for
  ``path``, even with ``layers=[]``). ``window=(x0, y0, x1, y1)`` (x1, y1 excluded) or
  ``tile=(i, n)`` (horizontal band i of n, as ``voltrace render --tile i/n``) renders
  only those pixels, bit-identical to the same pixels of the whole image (each pixel's
  random stream depends on the pixel, the frame and the seed only); the array is the
  window's size. ``threads`` limits the renderer's threads (default: all cores). With
  a scene loaded for a frame, ``seed`` is keyed by the frame as the scene's own seed.
  The GIL is released while rendering.
- ``write_exr(path, rgba, channels=None, half=False, compression="zip")``,
  ``write_png(path, rgba, scene=None, exposure=None, tonemap=None, dither=None,
  alpha=None, bits=None)``: the command line's writers (the same bytes as
  ``voltrace render``), atomic: a temporary file renamed into place. ``channels`` is
  ``render``'s layer dict; the PNG is tone-mapped with the scene's ``[output]``.
- ``tonemap(rgba, exposure=None, curve=None, scene=None, dither=True, alpha=False,
  bits=8)`` -> uint8 ``(height, width, 3)`` (``(..., 4)`` with ``alpha``, uint16 with
  ``bits=16``): the PNG writer's pixels. ``exposure`` is stops, ``"auto"`` or
  ``"auto+STOPS"``; ``curve`` is ``"agx"``, ``"agx_punchy"``, ``"filmic"`` or ``"linear"``.
- ``noise(dims=(nx, ny, nz), beta=3.4, seed=0, ...)`` -> ``(nz, ny, nx)`` float32, the
  keys of ``density = { type = "noise" }``.
- ``terrain(size=257, extent=(-1, -1, 1, 1), height=0.6, roughness=0.8, seed=0,
  sea_level=None, falloff=None)`` -> ``(size, size)`` heights.
- ``particles_frame(file, frame=0)`` -> ``{"density", "temperature", "bounds", "mass"}``.
- ``simulate(setup, steps=None, frame_every=None)`` -> list of float32 ``(nz, ny, nx)``
  cloud-water (q_l, kg/kg) frames of the cumulus model (``voltrace simulate``,
  docs/CUMULUS.md) of a set-up file or a dict mirroring it; frame n is step
  ``n * frame_every`` (frame 0 the initial state): the values ``voltrace simulate``
  writes as ``ql_NNNN.npy``. Each frame can be a medium's ``density``.

``voltrace.distributed`` (needs Ray: ``pip install "./crates/python[distributed]"``)
renders a scene's frames and tiles as Ray tasks on a cluster, with resume and retries;
see docs/DISTRIBUTED.md.

Copies: an image returned by ``render`` owns the renderer's buffer (no copy). A numpy
density is copied once into the renderer's grid (the grid owns its memory), and not
before: a C-ordered float32 array is read in place, any other dtype or order is first
converted by ``numpy.ascontiguousarray``. ``simulate`` converts the model's float64
field to float32 (as the ``.npy`` frames) and hands that buffer over without a copy.

Every bad input raises ``ValueError`` with the message the command line prints
(``<dict>:LINE: medium[0].kappa: ...`` for dicts); a failure while rendering or
simulating raises ``RuntimeError``; a file that cannot be written ``OSError``.
"""

from ._voltrace import (  # noqa: F401
    Scene,
    __version__,
    load_dict,
    load_file,
    load_mitsuba,
    load_toml,
    noise,
    particles_frame,
    render,
    simulate,
    terrain,
    tonemap,
    write_exr,
    write_png,
)

__all__ = [
    "Scene",
    "load_dict",
    "load_file",
    "load_mitsuba",
    "load_toml",
    "noise",
    "particles_frame",
    "render",
    "simulate",
    "terrain",
    "tonemap",
    "write_exr",
    "write_png",
]
