#!/usr/bin/env python3
"""Makes the Mitsuba 3 references of the scenes in crates/mitsuba/tests/data (and the
grids and maps they read), for tests/references.rs.

    python3 -m venv /tmp/mi-venv && /tmp/mi-venv/bin/pip install mitsuba numpy
    /tmp/mi-venv/bin/python crates/mitsuba/tests/make_refs.py [--batches 32] [--spp 256]

Each scene is rendered by Mitsuba 3 (variant scalar_rgb) as BATCHES independent images
of SPP samples per pixel (seeds 0, 1, ...), at the scene's own size. The reference is
their mean; its per-pixel variance is the variance of that mean estimated from the
batches (sample variance over the batches / BATCHES, BATCHES - 1 degrees of freedom).
Batches rather than the `moment` integrator: in the RGB variants `moment` records the
moments of XYZ, not of the R, G and B channels the film develops. Writes
data/NAME.ref.npy, float32 (2, height, width, 3): [0] the mean, [1] the variance of the
mean; and data/NAME.ref.json with the settings and Mitsuba's timing. CI does not need
Mitsuba: the outputs are committed.
"""
import argparse, json, os, struct, time
import numpy as np
import mitsuba as mi

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
SCENES = ["homogeneous_box", "thinlens_box", "gaussian_box", "heterogeneous_vol", "surfaces_area_envmap", "mesh_spot_disk", "thin_glass_fog", "glass_box_fog", "sphere_in_fog", "ply_smooth", "rough_surfaces", "envmap_direct", "textured", "rgb_albedo_vol", "mesh_media", "nested_media", "textured_bsdfs"]


def write_vol(path, data, bbox=(0, 0, 0, 1, 1, 1)):
    """A one-channel float32 .vol: data is (nz, ny, nx), x fastest in the file."""
    nz, ny, nx = data.shape
    with open(path, "wb") as f:
        f.write(b"VOL" + bytes([3]))
        f.write(struct.pack("<iiiii", 1, nx, ny, nz, 1))
        f.write(struct.pack("<6f", *bbox))
        f.write(np.ascontiguousarray(data, dtype="<f4").tobytes())


def write_vol_rgb(path, data, bbox=(0, 0, 0, 1, 1, 1)):
    """A three-channel float32 .vol: data is (nz, ny, nx, 3), the channels of a voxel
    together, x fastest (Mitsuba's data[((z * ny + y) * nx + x) * 3 + c])."""
    nz, ny, nx, channels = data.shape
    assert channels == 3
    with open(path, "wb") as f:
        f.write(b"VOL" + bytes([3]))
        f.write(struct.pack("<iiiii", 1, nx, ny, nz, 3))
        f.write(struct.pack("<6f", *bbox))
        f.write(np.ascontiguousarray(data, dtype="<f4").tobytes())


def make_inputs():
    nx, ny, nz = 24, 20, 16
    z, y, x = np.meshgrid(*(((np.arange(n) + 0.5) / n) for n in (nz, ny, nx)), indexing="ij")
    blob = lambda cx, cy, cz, r: np.exp(-((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2) / (2 * r * r))
    density = 0.9 * blob(0.4, 0.5, 0.45, 0.2) + 0.6 * blob(0.7, 0.35, 0.6, 0.12)
    density[density < 0.05] = 0.0
    write_vol(os.path.join(HERE, "blob_density.vol"), density.astype(np.float32))
    albedo = 0.35 + 0.6 * x * (0.7 + 0.3 * z)
    write_vol(os.path.join(HERE, "blob_albedo.vol"), albedo.astype(np.float32))
    # rgb_albedo_vol's albedo: three channels unlike each other (red falls along x, blue
    # rises along it, green falls with z), so that channels out of place differ
    rgb = np.stack([0.95 - 0.7 * x, 0.9 - 0.65 * z, 0.25 + 0.7 * x * (0.6 + 0.4 * y)], axis=-1)
    write_vol_rgb(os.path.join(HERE, "blob_albedo_rgb.vol"), rgb.astype(np.float32))
    w, h = 128, 64
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing="ij")
    sky = np.zeros((h, w, 3), np.float32)
    sky[..., 0] = 0.4 + 0.6 * (1 - v)
    sky[..., 1] = 0.5 + 0.5 * (1 - v)
    sky[..., 2] = 0.7 + 0.8 * (1 - v) * (0.5 + 0.5 * np.cos(2 * np.pi * u))
    sky[v > 0.5] *= 0.3  # dim ground (a step over one texel row)
    # A soft bright patch (a smooth map: Mitsuba interpolates it, voltrace does not)
    sun = np.exp(-(((u - 0.15) / 0.05) ** 2 + ((v - 0.22) / 0.06) ** 2))
    sky += 12.0 * sun[..., None] * np.array([1.0, 0.9, 0.75], np.float32)
    mi.Bitmap(sky).write(os.path.join(HERE, "sky_128x64.exr"))
    # envmap_direct's map, seen directly: 32 x 16 texels of sharp texel-scale features
    # (a checkerboard, single bright texels, one across the u seam, a bright polar row),
    # so that a nearest-texel lookup differs from Mitsuba's bilinear one everywhere.
    w, h = 32, 16
    j, i = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    sharp = np.zeros((h, w, 3), np.float32)
    sharp[..., 0] = 0.25 + 0.5 * (1 - j / (h - 1))
    sharp[..., 1] = 0.35 + 0.4 * (1 - j / (h - 1))
    sharp[..., 2] = 0.6 + 0.6 * (1 - j / (h - 1))
    sharp *= np.where((i + j) % 2 == 0, 2.5, 0.3)[..., None]
    sharp[j >= h // 2] *= np.array([0.5, 0.35, 0.2], np.float32)  # a dim brown ground
    sharp[0] = (3.0, 2.5, 1.5)  # the zenith row
    for (tx, ty, c) in [(5, 4, (30.0, 24.0, 14.0)), (31, 6, (4.0, 12.0, 30.0)), (0, 9, (18.0, 4.0, 2.0)), (20, 7, (0.0, 9.0, 0.0))]:
        sharp[ty, tx] = c
    mi.Bitmap(sharp).write(os.path.join(HERE, "envmap_sharp_32x16.exr"))
    # A closed block [-1, 1]^3, faces wound counter-clockwise seen from outside.
    corners = [(x, y, z) for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)]
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    with open(os.path.join(HERE, "block.obj"), "w") as f:
        f.write("# a closed block, outward counter-clockwise faces (make_refs.py)\n")
        for c in corners:
            f.write("v %d %d %d\n" % c)
        for a_, b, c, d in quads:
            f.write(f"f {a_ + 1} {b + 1} {c + 1}\nf {a_ + 1} {c + 1} {d + 1}\n")
    write_smooth_meshes()
    write_textures()


def write_smooth_meshes():
    """ply_smooth.xml's meshes, without normals (Mitsuba computes them): a low-poly UV
    sphere as binary PLY (triangles: Mitsuba's PLY reader takes no quads), and a
    low-poly torus as OBJ quads whose texture coordinates have seams (a position used
    with two of them is two vertices in Mitsuba's reader, each normal of one side)."""
    rings, segs = 7, 12
    verts = [(0.0, 0.0, 1.0)]
    for i in range(1, rings):
        th = np.pi * i / rings
        verts += [(np.sin(th) * np.cos(2 * np.pi * j / segs), np.sin(th) * np.sin(2 * np.pi * j / segs), np.cos(th)) for j in range(segs)]
    verts.append((0.0, 0.0, -1.0))
    at = lambda i, j: 1 + (i - 1) * segs + j % segs
    south = len(verts) - 1
    tris = []
    for j in range(segs):
        tris += [(0, at(1, j), at(1, j + 1)), (south, at(rings - 1, j + 1), at(rings - 1, j))]
        for i in range(1, rings - 1):
            a_, b, c, d = at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)
            tris += [(a_, b, c), (a_, c, d)]
    with open(os.path.join(HERE, "lowpoly_sphere.ply"), "wb") as f:
        f.write(b"ply\nformat binary_little_endian 1.0\ncomment a low-poly sphere (make_refs.py)\n")
        f.write(b"element vertex %d\nproperty float x\nproperty float y\nproperty float z\n" % len(verts))
        f.write(b"element face %d\nproperty list uchar int vertex_indices\nend_header\n" % len(tris))
        f.write(np.asarray(verts, "<f4").tobytes())
        for t in tris:
            f.write(struct.pack("<B3i", 3, *t))
    n_u, n_v, big, small = 12, 8, 1.0, 0.4
    with open(os.path.join(HERE, "lowpoly_torus.obj"), "w") as f:
        f.write("# a low-poly torus, quads, texture seams, no normals (make_refs.py)\n")
        for i in range(n_u):
            u = 2 * np.pi * i / n_u
            for j in range(n_v):
                v = 2 * np.pi * j / n_v
                r = big + small * np.cos(v)
                f.write("v %.6f %.6f %.6f\n" % (r * np.cos(u), r * np.sin(u), small * np.sin(v)))
        for i in range(n_u + 1):
            for j in range(n_v + 1):
                f.write("vt %.6f %.6f\n" % (i / n_u, j / n_v))
        p = lambda i, j: (i % n_u) * n_v + j % n_v + 1
        t = lambda i, j: i * (n_v + 1) + j + 1
        for i in range(n_u):
            for j in range(n_v):
                c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
                f.write("f " + " ".join(f"{p(*k)}/{t(*k)}" for k in c) + "\n")


def write_textures():
    """A 16 x 8 PNG (and JPEG) of sharp, coloured texel-scale marks (so that a wrong
    filter, wrap or orientation shows), and a quad OBJ with texture coordinates beyond [0, 1]."""
    h, w = 8, 16
    img = np.zeros((h, w, 3), np.uint8)
    for y in range(h):
        for x in range(w):
            img[y, x] = (40 + 13 * x, 30 + 26 * y, 200 if (x + 2 * y) % 5 == 0 else 60)
    img[0, :] = (250, 250, 40)  # the top row bright yellow: flips show
    img[:, 0] = (30, 200, 230)  # the first column cyan
    mi.Bitmap(img).write(os.path.join(HERE, "marks_16x8.png"))
    # The same marks as a JPEG (Mitsuba's writer, quality 95), for the OBJ quad.
    mi.Bitmap(img).write(os.path.join(HERE, "marks_16x8.jpg"), quality=95)
    with open(os.path.join(HERE, "textured_quad.obj"), "w") as f:
        f.write("# a unit quad in the xz plane facing -y, uv over [0, 1.5] x [0, 1] (make_refs.py)\n")
        for x, z in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
            f.write(f"v {x} 0 {z}\n")
        for u, v in [(0, 0), (1.5, 0), (1.5, 1), (0, 1)]:
            f.write(f"vt {u} {v}\n")
        f.write("vn 0 -1 0\n")
        f.write("f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--batches", type=int, default=32)
    p.add_argument("--spp", type=int, default=256, help="samples per pixel of each batch")
    p.add_argument("--only", help="one scene")
    a = p.parse_args()
    mi.set_variant("scalar_rgb")
    make_inputs()
    for name in SCENES:
        if a.only and name != a.only:
            continue
        path = os.path.join(HERE, name + ".xml")
        scene = mi.load_file(path, spp=a.spp)
        images = []
        start = time.perf_counter()
        for seed in range(a.batches):
            img = np.array(mi.render(scene, seed=seed, spp=a.spp), dtype=np.float64)[..., :3]
            images.append(img)
        seconds = time.perf_counter() - start
        images = np.stack(images)
        mean = images.mean(axis=0)
        var_of_mean = images.var(axis=0, ddof=1) / a.batches
        np.save(os.path.join(HERE, name + ".ref.npy"), np.stack([mean, var_of_mean]).astype(np.float32))
        h, w = mean.shape[:2]
        info = {"scene": name + ".xml", "variant": "scalar_rgb", "mitsuba": mi.__version__,
                "width": w, "height": h, "batches": a.batches, "spp_per_batch": a.spp,
                "seconds": round(seconds, 2), "threads": os.cpu_count()}
        with open(os.path.join(HERE, name + ".ref.json"), "w") as f:
            json.dump(info, f, indent=1)
            f.write("\n")
        print(name, info, "mean", mean.mean(axis=(0, 1)))


if __name__ == "__main__":
    main()
