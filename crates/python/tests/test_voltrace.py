"""voltrace from Python: scenes from files and dicts, numpy densities, every
integrator, layers, generators, and errors with the scene file's own messages.

Run: ``pip install ./crates/python pytest && pytest crates/python/tests`` (or
``.ci/python``). The CLI comparison uses ``target/release/voltrace`` or
``target/debug/voltrace`` (or ``$VOLTRACE_BIN``) when one is built, else it is skipped
(it fails instead with ``VOLTRACE_REQUIRE_CLI=1``, as in ``.ci/run``).
"""

import pathlib
import subprocess

import numpy as np
import pytest

import voltrace
from cli_binary import need_cli  # noqa: E402 (tests/ is on sys.path)

REPO = pathlib.Path(__file__).resolve().parents[3]


def cloud():
    """A smooth blob on voxels 1..n-2 of a 30 x 26 x 14 grid, numpy (nz, ny, nx)."""
    z, y, x = np.meshgrid(np.arange(14), np.arange(26), np.arange(30), indexing="ij")
    r = ((x - 14) / 14) ** 2 + ((y - 12.5) / 12) ** 2 + ((z - 6.5) / 6) ** 2
    rho = np.clip(1.2 - r + 0.3 * np.sin(0.9 * x) * np.cos(0.7 * y), 0.02, None)
    rho[[0, -1], :, :] = 0
    rho[:, [0, -1], :] = 0
    rho[:, :, [0, -1]] = 0
    return rho.astype(np.float32)


def scene_dict(density, integrator="single_scatter", **medium):
    return {
        "render": {"integrator": integrator, "width": 40, "height": 32, "spp": 2},
        "camera": {"position": [0.5, -1.6, 0.9], "look_at": [0.5, 0.4, 0.35], "fov": 35.0},
        "background": {"color": [0.05, 0.1, 0.2]},
        "light": [{"type": "directional", "direction": [-0.5, -0.3, 0.8], "irradiance": 8.0}],
        "medium": [
            dict(
                kappa=30.0,
                albedo=0.9,
                phase={"type": "hg", "g": 0.4},
                density=density,
                **medium,
            )
        ],
    }


SCENE_TOML = """
[render]
integrator = "{integrator}"
width = 40
height = 32
spp = 2

[camera]
position = [0.5, -1.6, 0.9]
look_at = [0.5, 0.4, 0.35]
fov = 35.0

[background]
color = [0.05, 0.1, 0.2]

[[light]]
type = "directional"
direction = [-0.5, -0.3, 0.8]
irradiance = 8.0

[[medium]]
kappa = 30.0
albedo = 0.9
phase = {{ type = "hg", g = 0.4 }}
density = {{ type = "npy", file = "{file}" }}
"""


def test01_load_file_and_render():
    s = voltrace.load_file(REPO / "scenes" / "paper" / "fig1.toml")
    assert (s.width, s.height, s.integrator) == (512, 512, "single_scatter")
    assert s.layouts == ["dense"]
    img = voltrace.render(s, width=32, height=24, spp=1)
    assert img.shape == (24, 32, 4) and img.dtype == np.float32
    assert np.isfinite(img).all() and (img >= 0).all()
    assert 0.5 < img[..., 3].max() <= 1.0
    # A view of the renderer's own buffer (moved, not copied)
    assert img.flags["C_CONTIGUOUS"] and img.base is not None


@pytest.mark.parametrize("integrator", ["single_scatter", "p1", "path"])
def test02_numpy_density_renders_like_the_npy_file(tmp_path, integrator):
    rho = cloud()
    np.save(tmp_path / "c.npy", rho)
    from_dict = voltrace.render(voltrace.load_dict(scene_dict(rho, integrator)))
    text = SCENE_TOML.format(integrator=integrator, file="c.npy")
    from_file = voltrace.render(voltrace.load_toml(text, base=tmp_path))
    assert np.array_equal(from_dict, from_file), "the same grid, the same pixels"
    assert from_dict[..., 3].max() > 0.9
    # Any numeric dtype, any memory order: converted to float32, same image
    again = voltrace.render(voltrace.load_dict(scene_dict(np.asfortranarray(rho.astype(np.float64)), integrator)))
    assert np.array_equal(again, from_dict)


def test03_numpy_density_renders_like_the_cli(tmp_path):
    exe = need_cli()
    OpenEXR = pytest.importorskip("OpenEXR")
    rho = cloud()
    np.save(tmp_path / "c.npy", rho)
    (tmp_path / "c.toml").write_text(SCENE_TOML.format(integrator="path", file="c.npy"))
    out = tmp_path / "c.exr"
    subprocess.run(
        [exe, "render", str(tmp_path / "c.toml"), "-o", str(out), "--no-png", "-q",
         "--layers", "depth,transmittance,scattering"],
        check=True,
    )
    img, layers = voltrace.render(
        voltrace.load_dict(scene_dict(rho, "path")), layers=["depth", "transmittance", "scattering"]
    )
    # OpenEXR's own Python bindings read the CLI's file: the same pixels and layers
    channels = OpenEXR.File(str(out)).channels()
    assert sorted(channels) == ["RGBA", "Z", "multiple", "single", "transmittance.Y", "variance"]
    assert np.array_equal(channels["RGBA"].pixels, img)
    assert np.array_equal(channels["Z"].pixels, layers["Z"])
    single = np.stack([layers[f"single.{c}"] for c in "RGB"], axis=-1)
    assert np.array_equal(channels["single"].pixels, single)


def test04_every_integrator_and_overrides():
    s = voltrace.load_dict(scene_dict(cloud()))
    images = {}
    for integrator in ["single_scatter", "path", "p1"]:
        img = voltrace.render(s, integrator=integrator, spp=4, width=24, height=20, seed=3)
        assert img.shape == (20, 24, 4)
        assert np.isfinite(img).all()
        images[integrator] = img
    # Multiple scattering brightens the cloud over single scattering
    lit = {k: v[..., :3].sum() for k, v in images.items()}
    assert lit["path"] > lit["single_scatter"] and lit["p1"] > lit["single_scatter"]
    # Same seed, same image; max_depth = 1 is single scattering
    a = voltrace.render(s, integrator="path", spp=4, seed=9)
    b = voltrace.render(s, integrator="path", spp=4, seed=9)
    assert np.array_equal(a, b)
    one = voltrace.render(s, integrator="path", spp=4, seed=9, max_depth=1)
    assert one[..., :3].sum() < a[..., :3].sum()


def test05_layers():
    s = voltrace.load_dict(scene_dict(cloud(), "path"))
    img, layers = voltrace.render(s, layers=["depth", "transmittance", "scattering"])
    assert sorted(layers) == sorted(
        ["Z", "transmittance.Y", "variance.R", "variance.G", "variance.B"]
        + [f"{p}.{c}" for p in ("single", "multiple") for c in "RGB"]
    )
    assert all(v.shape == img.shape[:2] and v.dtype == np.float32 for v in layers.values())
    np.testing.assert_array_equal(layers["transmittance.Y"], 1 - img[..., 3])
    np.testing.assert_allclose(layers["single.G"] + layers["multiple.G"], img[..., 1], rtol=1e-6, atol=1e-7)
    z = layers["Z"]
    assert np.isfinite(z[img[..., 3] > 0.5]).all() and (z[np.isfinite(z)] > 1.0).all()
    with pytest.raises(ValueError, match='layers: "normals": expected some of depth, transmittance, scattering'):
        voltrace.render(s, layers=["normals"])


def test06_side_grids_and_sparse_arrays():
    rho = cloud()
    temperature = (300 + 1500 * rho).astype(np.float32)
    albedo = np.full((4, 4, 4), 0.5, dtype=np.float32)
    d = scene_dict({"type": "array", "data": rho, "layout": "sparse"}, albedo_grid=albedo, temperature_grid=temperature)
    s = voltrace.load_dict(d)
    assert s.layouts == ["sparse"]
    dense = voltrace.load_dict(scene_dict(rho, albedo_grid=albedo, temperature_grid=temperature))
    assert dense.layouts == ["dense"]
    a, b = voltrace.render(s), voltrace.render(dense)
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    # Sparse bricks are read from the array in place, any dtype and order (a transposed
    # view, float64, Fortran order, float16 through numpy): the same image
    for same in (np.ascontiguousarray(rho.T).T, np.asfortranarray(rho.astype(np.float64))):
        d["medium"][0]["density"]["data"] = same
        assert np.array_equal(voltrace.render(voltrace.load_dict(d)), a)
    steps = (rho * 8).round()
    d["medium"][0]["density"]["data"] = steps.astype(np.float32)
    want = voltrace.render(voltrace.load_dict(d))
    for dtype in (np.uint8, np.int16, np.float16):
        d["medium"][0]["density"]["data"] = steps.astype(dtype)
        assert np.array_equal(voltrace.render(voltrace.load_dict(d)), want), dtype
    d["medium"][0]["density"]["data"] = rho > 0.5
    d["medium"][0]["kappa"] = 10.0
    assert voltrace.render(voltrace.load_dict(d))[..., 3].max() > 0.5
    # The blackbody glow (1800 K at the core) reaches the image
    plain = voltrace.render(voltrace.load_dict(scene_dict(rho, albedo_grid=albedo)))
    assert a[..., 0].sum() > plain[..., 0].sum()


def test07_errors_carry_the_scene_files_messages(tmp_path):
    rho = cloud()
    d = scene_dict(rho)
    d["medium"][0]["kappa"] = -1.0
    with pytest.raises(ValueError, match=r"^<dict>:\d+: medium\[0\]\.kappa: -1: must be finite and >= 0"):
        voltrace.load_dict(d)
    with pytest.raises(ValueError, match=r"medium\[0\]\.colour: unknown field `colour`"):
        voltrace.load_dict(scene_dict(rho, colour=1.0))
    # A typed table names the key of a wrong value, whatever the dict's key order
    d = scene_dict(rho)
    d["light"] = [{"irradiance": 8.0, "direction": "up", "type": "directional"}]
    with pytest.raises(ValueError, match=r"^<dict>:\d+: light\[0\]\.direction: "):
        voltrace.load_dict(d)
    with pytest.raises(ValueError, match=r"medium\[0\]\.albedo_grid: the albedo grid reaches 2"):
        voltrace.load_dict(scene_dict(rho, albedo_grid=np.full((2, 2, 2), 2.0)))
    bad = rho.copy()
    bad[3, 4, 5] = np.nan
    with pytest.raises(ValueError, match=r"medium\[0\]\.density: density at voxel \(x=5, y=4, z=3\) is NaN"):
        voltrace.load_dict(scene_dict(bad))
    with pytest.raises(ValueError, match=r"needs 3 dimensions \(nz, ny, nx\)"):
        voltrace.load_dict(scene_dict(rho[0]))
    with pytest.raises(ValueError, match="an array is allowed only as a medium's density"):
        voltrace.load_dict(scene_dict(rho) | {"camera": {"position": np.zeros(3), "look_at": [0, 0, 1]}})
    with pytest.raises(ValueError, match=r'integrator "mc": expected "single_scatter", "path" or "p1"'):
        voltrace.render(voltrace.load_dict(scene_dict(rho)), integrator="mc")
    with pytest.raises(ValueError, match=r"render\.spp: 0: must be at least 1"):
        voltrace.render(voltrace.load_dict(scene_dict(rho)), spp=0)
    # A file's errors name the file and the line, as on the command line
    f = tmp_path / "bad.toml"
    f.write_text(SCENE_TOML.format(integrator="path", file="missing.npy"))
    with pytest.raises(ValueError, match=r"bad\.toml:25: medium\[0\]\.density\.file: .*missing\.npy"):
        voltrace.load_file(f)


def test08_generators():
    a = voltrace.noise(dims=(32, 24, 16), seed=5, edge_fade=0.2)
    b = voltrace.noise(dims=(32, 24, 16), seed=5, edge_fade=0.2)
    c = voltrace.noise(dims=(32, 24, 16), seed=6, edge_fade=0.2)
    assert a.shape == (16, 24, 32) and a.dtype == np.float32
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.max() == 1.0 and a.min() == 0.0
    # The same cloud as a scene's noise density
    s_noise = voltrace.load_dict(scene_dict({"type": "noise", "dims": [32, 24, 16], "seed": 5, "edge_fade": 0.2}))
    s_array = voltrace.load_dict(scene_dict(a))
    assert np.array_equal(voltrace.render(s_noise), voltrace.render(s_array))
    with pytest.raises(ValueError, match=r"beta: 9: must lie in \[0, 8\]"):
        voltrace.noise(beta=9.0)

    h = voltrace.terrain(size=65, height=0.5, seed=2)
    assert h.shape == (65, 65) and abs(h.max() - 0.5) < 1e-6 and h.min() >= 0

    p = pathlib.Path(__file__).parent / "tiny_particles.toml"
    frame = voltrace.particles_frame(p, frame=3)
    assert frame["density"].shape == (8, 10, 12) and frame["temperature"].shape == (8, 10, 12)
    assert frame["bounds"] == ([-1.0, -1.0, 0.0], [1.0, 1.0, 1.0])
    assert frame["mass"] > 0 and frame["temperature"].max() > 1000
    with pytest.raises(ValueError, match="frame 9: the particle file .* has frames 0..4"):
        voltrace.particles_frame(p, frame=9)


def test09_frames_tiles_and_writers_like_the_cli(tmp_path):
    rho = cloud()
    np.save(tmp_path / "c.npy", rho)
    text = SCENE_TOML.format(integrator="path", file="c.npy").replace(
        "[camera]\n",
        "[camera]\nkeyframes = [{ frame = 0, position = [0.5, -1.6, 0.9], look_at = [0.5, 0.4, 0.35] },"
        " { frame = 10, position = [1.5, -1.0, 0.6], look_at = [0.5, 0.4, 0.35] }]\n",
    )
    f = tmp_path / "c.toml"
    f.write_text(text)
    still = voltrace.load_file(f)
    s4 = voltrace.load_file(f, frame=4)
    assert (still.frame, s4.frame, s4.keyframes) == (None, 4, (0.0, 10.0))
    assert (s4.exposure, s4.tonemap) == (0.0, "agx")
    # A frame has its own camera and seed; the same frame loads the same every time
    a, b = voltrace.render(s4), voltrace.render(voltrace.load_file(f, frame=4))
    assert np.array_equal(a, b) and not np.array_equal(a, voltrace.render(still))
    # load_toml and load_dict take the frame too
    assert np.array_equal(voltrace.render(voltrace.load_toml(text, base=tmp_path, frame=4)), a)
    # Overrides are applied before the scene is built, as --width on the command line
    small = voltrace.load_file(f, frame=4, width=20, height=16, spp=1)
    assert (small.width, small.height, small.spp) == (20, 16, 1)
    # Writers: atomic, no temporary file left
    img, extra = voltrace.render(s4, layers=[])
    assert sorted(extra) == ["variance.B", "variance.G", "variance.R"]
    voltrace.write_exr(tmp_path / "py.exr", img, extra)
    voltrace.write_png(tmp_path / "py.png", img, scene=s4)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    with pytest.raises(ValueError, match=r"rgba: an array of shape \[4, 4\]: expected \(height, width, 4\)"):
        voltrace.write_exr(tmp_path / "x.exr", np.zeros((4, 4)))
    with pytest.raises(OSError, match="no_such_dir"):
        voltrace.write_png(tmp_path / "no_such_dir" / "x.png", img)
    with pytest.raises(ValueError, match=r'tonemap: unknown tone map "aces": expected linear, filmic, agx or agx_punchy'):
        voltrace.write_png(tmp_path / "x.png", img, tonemap="aces")
    # The PNG keywords override the scene's [output]: bit depth and colour type in the header
    assert (s4.dither, s4.alpha, s4.png_bits, s4.exr_half, s4.exr_compression) == (True, False, 8, False, "zip")
    voltrace.write_png(tmp_path / "deep.png", img, scene=s4, alpha=True, bits=16)
    header = (tmp_path / "deep.png").read_bytes()[24:26]
    assert tuple(header) == (16, 6)  # 16 bits, RGBA
    with pytest.raises(ValueError, match="bits: 12: expected 8 or 16"):
        voltrace.write_png(tmp_path / "x.png", img, bits=12)
    voltrace.write_exr(tmp_path / "half.exr", img, half=True, compression="piz")
    with pytest.raises(ValueError, match=r"compression: unknown EXR compression \"jpeg\""):
        voltrace.write_exr(tmp_path / "x.exr", img, compression="jpeg")
    # tonemap returns the PNG's pixels; one stop up on half the radiance is the same
    px = voltrace.tonemap(img, scene=s4)
    assert px.dtype == np.uint8 and px.shape == img.shape[:2] + (3,)
    half = img.copy()
    half[..., :3] *= 0.5
    assert np.array_equal(voltrace.tonemap(half, exposure=1.0, scene=s4), px)
    assert voltrace.tonemap(img, alpha=True, bits=16, curve="filmic").dtype == np.uint16
    with pytest.raises(ValueError, match="bits: 12: expected 8 or 16"):
        voltrace.tonemap(img, bits=12)
    with pytest.raises(ValueError, match="threads: 0: must be at least 1"):
        voltrace.render(s4, threads=0)
    exe = need_cli()
    # `voltrace render --frames 4` writes the same bytes
    subprocess.run([exe, "render", str(f), "--frames", "4", "-o", str(tmp_path / "cli.png"), "-q"], check=True)
    assert (tmp_path / "cli_0004.exr").read_bytes() == (tmp_path / "py.exr").read_bytes()
    assert (tmp_path / "cli_0004.png").read_bytes() == (tmp_path / "py.png").read_bytes()
    # `--tile 1/3` is the band render(tile=(1, 3)), bit for bit
    OpenEXR = pytest.importorskip("OpenEXR")
    subprocess.run([exe, "render", str(f), "--frames", "4", "--tile", "1/3", "-o", str(tmp_path / "t.png"), "-q"],
                   check=True)
    band = OpenEXR.File(str(tmp_path / "t_0004.exr")).channels()["RGBA"].pixels
    assert np.array_equal(band, voltrace.render(s4, tile=(1, 3)))
    assert np.array_equal(band, img[32 * 1 // 3:32 * 2 // 3])


def test10_simulate_like_the_cli(tmp_path):
    setup = REPO / "scenes" / "cumulus" / "paper.toml"
    frames = voltrace.simulate(setup, steps=400)
    assert len(frames) == 41  # frame_every = 10: frames 0..=40
    assert all(q.shape == (20, 10, 10) and q.dtype == np.float32 for q in frames)
    assert frames[0].max() == 0.0 and frames[-1].max() > 1e-4, "a cloud forms after 6 minutes"
    # A dict mirroring the file gives the same frames; frame_every thins them
    import tomllib

    d = tomllib.loads(setup.read_text())
    every = voltrace.simulate(d, steps=400, frame_every=100)
    assert len(every) == 5 and all(np.array_equal(every[i], frames[10 * i]) for i in range(5))
    # As a density for the renderer
    s = voltrace.load_dict(scene_dict(frames[-1] / frames[-1].max()))
    assert voltrace.render(s)[..., 3].max() > 0.1
    d["grid"]["dims"] = [1, 10, 20]
    with pytest.raises(ValueError, match=r"^<dict>:\d+: grid\.dims"):
        voltrace.simulate(d, steps=1)
    with pytest.raises(ValueError, match="cannot read the set-up file"):
        voltrace.simulate(tmp_path / "missing.toml")
    exe = need_cli()
    subprocess.run([exe, "simulate", str(setup), "-o", str(tmp_path / "sim"), "--steps", "400", "-q"], check=True)
    for n in (0, 20, 40):
        assert np.array_equal(np.load(tmp_path / "sim" / f"ql_{n:04d}.npy"), frames[n]), f"frame {n}"


def test11_set_and_render_again():
    s = voltrace.load_dict(scene_dict(cloud()))
    first = voltrace.render(s)
    # Render settings and the PNG's tone change in place
    s.set("render.width", 20)
    s.set("output.exposure", 1.0)
    assert (s.width, s.exposure) == (20, 1.0)
    assert voltrace.render(s).shape == (32, 20, 4)
    s.set("render.width", 40)
    # The light pass kept between renders gives the same image as a fresh one
    assert np.array_equal(voltrace.render(s), first)
    # A medium change is seen (the kept light pass is dropped): darker at a lower albedo
    s.set("medium[0].albedo", 0.3)
    darker = voltrace.render(s)
    d = scene_dict(cloud())
    d["medium"][0]["albedo"] = 0.3
    fresh = voltrace.render(voltrace.load_dict(d))
    assert np.array_equal(darker, fresh)
    # The light the medium scatters (the background of 0.05 seen through it taken out)
    # scales with the albedo: 0.3 / 0.9
    def scattered(rgba):
        return (rgba[..., 0] - 0.05 * (1.0 - rgba[..., 3])).sum()

    assert 0.3 < scattered(darker) / scattered(first) < 0.37
    s.set("medium[0].kappa", 0.0)
    assert voltrace.render(s)[..., 3].max() == 0.0
    # Errors name the key
    with pytest.raises(ValueError, match=r"^medium\[0\]\.albedo: 2(\.0)?: must lie in \[0, 1\]"):
        s.set("medium[0].albedo", 2.0)
    with pytest.raises(ValueError, match=r"^medium\[3\]\.kappa: the scene has 1 media"):
        s.set("medium[3].kappa", 1.0)
    with pytest.raises(ValueError, match=r"a scene whose media hold numpy arrays"):
        s.set("medium[0].phase.g", 0.5)
    with pytest.raises(ValueError, match=r"^<dict>:\d+: camera\.lens: unknown field `lens`"):
        s.set("camera.lens", 20.0)


def test11b_set_any_key_and_save(tmp_path):
    """Camera, light and medium keys set on a file scene give the image of the file
    written with those values; pass 1 is kept across camera moves (p1 too), and
    `to_toml` keeps the file's comments and renders on the command line the same."""
    np.save(tmp_path / "cloud.npy", cloud())
    text = "# the test cloud\n" + SCENE_TOML.format(integrator="p1", file="cloud.npy")
    (tmp_path / "s.toml").write_text(text)
    s = voltrace.load_file(tmp_path / "s.toml")
    first = voltrace.render(s)

    def fresh(old, new):
        (tmp_path / "f.toml").write_text(text.replace(old, new))
        return voltrace.render(voltrace.load_file(tmp_path / "f.toml"))

    s.set("camera.position", [0.9, -1.5, 1.0])
    moved = voltrace.render(s)
    assert np.array_equal(moved, fresh("position = [0.5, -1.6, 0.9]", "position = [0.9, -1.5, 1.0]"))
    assert not np.array_equal(moved, first)
    s.set("camera.position", [0.5, -1.6, 0.9])
    assert np.array_equal(voltrace.render(s), first), "the kept P1 solution gives the first image"
    s.set("light[0].irradiance", 4.0)
    assert np.array_equal(voltrace.render(s), fresh("irradiance = 8.0", "irradiance = 4.0"))
    s.set("light[0].irradiance", 8.0)
    s.set("medium[0].phase.g", 0.7)
    assert np.array_equal(voltrace.render(s), fresh("g = 0.4", "g = 0.7"))
    s.set("medium[0].phase.g", 0.4)
    assert np.array_equal(voltrace.render(s), first)
    # A rejected value changes nothing
    with pytest.raises(ValueError, match=r"s\.toml:\d+: camera\.fov"):
        s.set("camera.fov", -3.0)
    with pytest.raises(ValueError, match=r"light: has 1 entries"):
        s.set("light[2].irradiance", 1.0)
    assert np.array_equal(voltrace.render(s), first)
    # Saved, comments kept, and the command line renders it to the same image
    s.set("render.width", 24)
    saved = s.to_toml()
    assert saved.startswith("# the test cloud") and "width = 24" in saved
    (tmp_path / "saved.toml").write_text(saved)
    exe = need_cli()
    subprocess.run([exe, "render", str(tmp_path / "saved.toml"), "-o", str(tmp_path / "saved.exr"), "-q"],
                   check=True)
    OpenEXR = pytest.importorskip("OpenEXR")
    cli_image = OpenEXR.File(str(tmp_path / "saved.exr")).channels()["RGBA"].pixels
    assert np.array_equal(cli_image, voltrace.render(s))


def test12_repr_png_and_dict_errors():
    s = voltrace.load_dict(scene_dict(cloud()))
    png = s._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # With alpha and the scene, the backdrop (0.05, 0.1, 0.2) seen through the media is
    # taken out of the colour, as the command line's PNG does: the media alone over a
    # transparent background
    img = voltrace.render(s)
    with_scene = voltrace.tonemap(img, scene=s, alpha=True, dither=False)
    backdrop = np.array([0.05, 0.1, 0.2], np.float32)
    media = img.copy()
    media[..., :3] = np.maximum(img[..., :3] - backdrop * (1.0 - img[..., 3:4]), 0.0)
    assert np.array_equal(with_scene, voltrace.tonemap(media, alpha=True, dither=False))
    # Without the scene the colour is kept: thin pixels are bluer
    plain = voltrace.tonemap(img, alpha=True, dither=False)
    thin = (img[..., 3] > 0.01) & (img[..., 3] < 0.5)
    assert thin.sum() > 10
    assert (plain[thin][:, 2].astype(int) - with_scene[thin][:, 2]).mean() > 10
    assert np.array_equal(with_scene[..., 3], plain[..., 3])
    # Errors speak of dicts and lists, not of the Rust types behind the scene file
    d = scene_dict(cloud())
    d["render"] = 5
    with pytest.raises(ValueError, match=r"render: invalid type: integer `5`, expected a dict") as e:
        voltrace.load_dict(d)
    assert "struct" not in str(e.value)
    d = scene_dict(cloud())
    d["medium"][0]["phase"] = [1, 2]
    with pytest.raises(ValueError, match=r"medium\[0\]\.phase: invalid type: list, expected a dict") as e:
        voltrace.load_dict(d)


def test_load_mitsuba_reads_xml_with_parameters():
    xml = REPO / "crates" / "mitsuba" / "tests" / "data" / "homogeneous_box.xml"
    scene = voltrace.load_mitsuba(xml, spp=4, res=16)
    assert (scene.width, scene.height, scene.spp, scene.integrator) == (16, 16, 4, "path")
    rgba = voltrace.render(scene)
    assert rgba.shape == (16, 16, 4) and np.isfinite(rgba).all() and rgba[..., :3].mean() > 0.1
    with pytest.raises(ValueError, match=r"parameter `nope` was given"):
        voltrace.load_mitsuba(xml, nope=1)


def test14_media_inside_shapes_and_their_holes():
    # An absorber (albedo 0) of sigma_t 2 filling a unit ball, seen along its diameter
    # (a view 0.09 across) before a white sky: exp(-2 x 2); with a hole of radius 0.5,
    # exp(-2 x 1). Each sample passes or not: 4 standard errors of the Bernoulli mean.
    def scene(**region):
        return {
            "render": {"integrator": "path", "width": 9, "height": 9, "spp": 256},
            "camera": {"type": "orthographic", "position": [0, 0, 3], "look_at": [0, 0, 0],
                       "up": [0, 1, 0], "height": 0.09},
            "background": {"color": [1.0, 1.0, 1.0]},
            "medium": [{"kappa": 2.0, "albedo": 0.0, "density": {"type": "homogeneous"},
                        "inside": {"type": "sphere", "center": [0, 0, 0], "radius": 1.0},
                        **region}],
        }
    for region, chord in [({}, 2.0), ({"holes": [{"type": "sphere", "center": [0, 0, 0], "radius": 0.5}]}, 1.0)]:
        rgba = voltrace.render(voltrace.load_dict(scene(**region)))
        want = np.exp(-2.0 * chord)
        se = np.sqrt(want * (1 - want) / (81 * 256))
        got = rgba[..., 0].mean()
        assert abs(got - want) < 4 * se + 2e-3 * want, (region, got, want)
    d = scene()
    d["render"]["integrator"] = "single_scatter"
    with pytest.raises(ValueError, match=r"render.integrator: single_scatter: medium\[0\] fills a region"):
        voltrace.render(voltrace.load_dict(d))
