//! `density = { type = "vdb", ... }`: OpenVDB grids in scene files. The Houdini dragon
//! (`../shared/data/vdb/dragon.vdb`) lands where its transform puts it and samples as
//! OpenVDB's trilinear `BoxSampler` does; side grids share the density's voxels; the
//! medium's `transform` applies after the file's; bad files and keys give located
//! errors.

use glam::{DAffine3, DVec3};
use std::path::{Path, PathBuf};
use voltrace_core::Vec3;
use voltrace_scene::{load_str, LoadedScene};
use voltrace_vdb::{Leaf, Transform, VdbGrid, WriteOptions};

fn dragon() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vdb/dragon.vdb");
    if p.exists() {
        Some(p.canonicalize().unwrap())
    } else {
        eprintln!("note: {} is absent, skipping", p.display());
        None
    }
}

/// A scene around one medium whose table body is `medium`.
fn scene(medium: &str) -> String {
    format!(
        r#"
[render]
width = 8
height = 8

[camera]
position = [5.0, 2.5, 20.0]
look_at = [5.0, 2.5, 5.0]
up = [0.0, 1.0, 0.0]

[[light]]
type = "directional"
direction = [0.0, 1.0, 0.0]

[[medium]]
kappa = 2.0
{medium}
"#
    )
}

fn load(text: &str, base: &Path) -> Result<LoadedScene, String> {
    load_str(text, Path::new("s.toml"), base).map_err(|e| e.to_string())
}

fn err(text: &str, base: &Path) -> String {
    match load(text, base) {
        Ok(_) => panic!("scene should fail:\n{text}"),
        Err(e) => e,
    }
}

fn assert_starts(got: &str, want: &str) {
    assert!(
        got.starts_with(want),
        "error\n  {got}\nshould start with\n  {want}"
    );
}

/// OpenVDB's `BoxSampler`: trilinear in index space over every voxel, the background
/// where nothing is stored.
fn box_sample(g: &VdbGrid, ijk: DVec3) -> f64 {
    let lo = ijk.floor();
    let f = ijk - lo;
    let mut s = 0.0;
    for c in 0..8 {
        let d = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
        let w = (0..3)
            .map(|a| if d[a] == 1 { f[a] } else { 1.0 - f[a] })
            .product::<f64>();
        let p = [0, 1, 2].map(|a| lo[a] as i32 + d[a]);
        s += w * g.value(p) as f64;
    }
    s
}

#[test]
fn dragon_is_placed_by_its_transform_and_samples_like_openvdb() {
    let Some(path) = dragon() else { return };
    let base = path.parent().unwrap();
    let loaded = load(
        &scene(r#"density = { type = "vdb", file = "dragon.vdb" }"#),
        base,
    )
    .unwrap();
    let m = loaded.scene.media[0].as_grid().unwrap();
    // Active voxels [16, 1, 35] -> [85, 49, 65] (vdb_print), grown by one voxel of
    // background, voxel centres at 0.1 * ijk (UniformScaleMap 0.1).
    assert_eq!(m.density.dims(), [72, 51, 33]);
    let b = m.world_bounds();
    let s = 0.1f32;
    for (got, want) in [
        (b.min, Vec3::new(14.5, -0.5, 33.5) * s),
        (b.max, Vec3::new(86.5, 50.5, 66.5) * s),
    ] {
        assert!((got - want).abs().max_element() < 1e-5, "{got} vs {want}");
    }
    assert_eq!(m.density.max_value(), 1.0);
    // At voxel centres, between them, and across the outer voxels the density is
    // OpenVDB's trilinear sample of the grid (to 1e-5 of the peak: f32 positions in
    // world units, 0.1 per voxel).
    let g = voltrace_vdb::read(&path, "density").unwrap();
    let world_from_index = g.transform.world_from_index;
    let mut state = 7u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut nonzero = 0;
    for k in 0..3000 {
        let ijk = if k < 20 {
            // Voxel centres, with the bits pyopenvdb printed (voltrace-vdb: tests/integration/dragon.rs).
            DVec3::new(50.0 + k as f64, 25.0, 50.0)
        } else {
            // Anywhere in the grown box and half a voxel beyond it
            DVec3::new(
                14.0 + 73.0 * rnd(),
                -1.0 + 52.0 * rnd(),
                33.0 + 34.0 * rnd(),
            )
        };
        let p = world_from_index.transform_point3(ijk).as_vec3();
        let got = m.sigma_t(p) / 2.0;
        let want = box_sample(&g, ijk);
        assert!(
            (got as f64 - want).abs() < 1e-5,
            "at index {ijk}: {got} vs BoxSampler {want}"
        );
        nonzero += usize::from(want > 0.0);
    }
    assert!(nonzero > 300, "the points reach the smoke ({nonzero})");
    // pyopenvdb: voxel [50, 25, 50] is 0x3e9d9c6c
    let p = world_from_index
        .transform_point3(DVec3::new(50.0, 25.0, 50.0))
        .as_vec3();
    assert!((m.sigma_t(p) / 2.0 - f32::from_bits(0x3e9d9c6c)).abs() < 1e-6);
}

#[test]
fn medium_transform_applies_after_the_files() {
    let Some(path) = dragon() else { return };
    let base = path.parent().unwrap();
    let loaded = load(
        &scene(
            r#"density = { type = "vdb", file = "dragon.vdb", grid = "density" }
transform = { scale = 2.0, rotate = { axis = [0, 0, 1], degrees = 90 }, translate = [1, 2, 3] }"#,
        ),
        base,
    )
    .unwrap();
    let m = loaded.scene.media[0].as_grid().unwrap();
    // Voxel [50, 25, 50] sits at 0.1 * ijk in the file, then x -> y, y -> -x, scale 2,
    // translate.
    let file = Vec3::new(5.0, 2.5, 5.0);
    let world = Vec3::new(-2.0 * file.y, 2.0 * file.x, 2.0 * file.z) + Vec3::new(1.0, 2.0, 3.0);
    assert!((m.sigma_t(world) / 2.0 - f32::from_bits(0x3e9d9c6c)).abs() < 1e-6);
    let b = m.world_bounds();
    let want_min = Vec3::new(-2.0 * 5.05, 2.0 * 1.45, 2.0 * 3.35) + Vec3::new(1.0, 2.0, 3.0);
    assert!((b.min - want_min).abs().max_element() < 1e-4, "{:?}", b.min);
}

#[test]
fn unknown_grid_lists_the_names_present() {
    let Some(path) = dragon() else { return };
    let base = path.parent().unwrap();
    let e = err(
        &scene(r#"density = { type = "vdb", file = "dragon.vdb", grid = "smoke" }"#),
        base,
    );
    assert_starts(
        &e,
        &format!(
            "s.toml:17: medium[0].density.grid: {}: no grid named \"smoke\" (grids present: \"density\")",
            path.display()
        ),
    );
}

#[test]
fn bad_keys_and_files_are_located_errors() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path();
    // No file key, a key of another type, bounds, a missing file
    assert_starts(
        &err(&scene(r#"density = { type = "vdb" }"#), base),
        "s.toml:17: medium[0].density: missing field `file`",
    );
    assert_starts(
        &err(
            &scene(r#"density = { type = "vdb", file = "a.vdb", dims = [2, 2, 2] }"#),
            base,
        ),
        "s.toml:17: medium[0].density.dims: unknown field `dims`, expected one of `file`, `grid`, `layout`",
    );
    assert_starts(
        &err(
            &scene(r#"density = { type = "npy", file = "a.npy", grid = "density" }"#),
            base,
        ),
        "s.toml:17: medium[0].density.grid: unknown field `grid`, expected `file` or `layout`",
    );
    assert_starts(
        &err(
            &scene(
                r#"density = { type = "homogeneous", grid = "density" }
bounds = { min = [0, 0, 0], max = [1, 1, 1] }"#,
            ),
            base,
        ),
        "s.toml:17: medium[0].density.grid: unknown field `grid`, there are no fields",
    );
    let e = err(
        &scene(r#"density = { type = "vdb", file = "missing.vdb" }"#),
        base,
    );
    assert_starts(&e, "s.toml:17: medium[0].density.file: ");
    assert!(e.contains("missing.vdb"), "{e}");
    // A truncated file: an error naming it, never a panic
    let good = base.join("good.vdb");
    write(
        &good,
        &[fog(
            "density",
            [0, 0, 0],
            0.0,
            Transform::uniform_scale(0.5),
        )],
    );
    let bytes = std::fs::read(&good).unwrap();
    for cut in [10, bytes.len() / 3, bytes.len() / 2, bytes.len() - 7] {
        std::fs::write(base.join("cut.vdb"), &bytes[..cut]).unwrap();
        let e = err(
            &scene(r#"density = { type = "vdb", file = "cut.vdb" }"#),
            base,
        );
        assert_starts(&e, "s.toml:17: medium[0].density.file: ");
        assert!(
            e.contains("cut.vdb") && (e.contains("truncated") || e.contains("corrupt")),
            "{e}"
        );
    }
    let e = err(
        &scene(
            r#"density = { type = "vdb", file = "good.vdb" }
bounds = { min = [0, 0, 0], max = [1, 1, 1] }"#,
        ),
        base,
    );
    assert_starts(
        &e,
        "s.toml:18: medium[0].bounds: an OpenVDB grid fills its own voxels",
    );
}

/// A fog volume: one leaf at `origin` holding a ramp, active where non-zero.
fn fog(name: &str, origin: [i32; 3], background: f32, t: Transform) -> VdbGrid {
    let mut leaf = Leaf::new(origin, background);
    for x in 2..6 {
        for y in 1..7 {
            for z in 3..5 {
                let n = Leaf::offset(x, y, z);
                leaf.values[n] = 0.1 * (x + y + z) as f32 + background;
                leaf.set_active(n, true);
            }
        }
    }
    VdbGrid::from_leaves(name, t, background, vec![leaf], vec![]).unwrap()
}

fn write(path: &Path, grids: &[VdbGrid]) {
    voltrace_vdb::write(path, grids, &WriteOptions::default()).unwrap();
}

#[test]
fn side_grids_share_the_density_voxels() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path();
    let t = Transform::from_affine(DAffine3::from_scale_rotation_translation(
        DVec3::new(0.25, 0.5, 0.2),
        glam::DQuat::from_rotation_z(0.3),
        DVec3::new(4.0, 2.0, 5.0),
    ));
    // Temperature over a wider region with an ambient background, as simulators write
    let density = fog("density", [8, 0, -8], 0.0, t.clone());
    let mut hot = Leaf::new([8, 0, -8], 300.0);
    hot.values.fill(1500.0);
    hot.value_mask = [u64::MAX; 8];
    let temperature =
        VdbGrid::from_leaves("temperature", t.clone(), 300.0, vec![hot], vec![]).unwrap();
    write(&base.join("fire.vdb"), &[temperature, density.clone()]);
    let text = scene(
        r#"density = { type = "vdb", file = "fire.vdb" }
temperature_grid = { type = "vdb", file = "fire.vdb", grid = "temperature" }"#,
    );
    let loaded = load(&text, base).unwrap();
    let m = loaded.scene.media[0].as_grid().unwrap();
    // "density" is chosen by name, not by order
    assert_eq!(m.density.dims(), [4 + 2, 6 + 2, 2 + 2]);
    let temp = &m.temperature.as_ref().unwrap().grid;
    assert_eq!(temp.dims(), m.density.dims());
    assert_eq!(temp.bounds(), m.density.bounds());
    // Inside the density's voxels the temperature is 1500; in its outer ring (inside
    // the leaf) too: the side grid reads the file's voxels, not an interpolated copy
    let at = |ijk: DVec3| m.to_medium(t.world_from_index.transform_point3(ijk).as_vec3());
    assert!((temp.sample(at(DVec3::new(12.0, 3.0, -5.0))) - 1500.0).abs() < 1e-3);
    assert!((temp.sample(at(DVec3::new(9.0, 0.5, -6.0))) - 1500.0).abs() < 1e-3);
    let d = density.value([11, 4, -4]);
    let p = t
        .world_from_index
        .transform_point3(DVec3::new(11.0, 4.0, -4.0))
        .as_vec3();
    assert!(
        (m.sigma_t(p) - 2.0 * d).abs() < 1e-5,
        "{} vs {}",
        m.sigma_t(p),
        2.0 * d
    );

    // Another transform: refused, naming both grids
    let other = fog(
        "temperature",
        [8, 0, -8],
        0.0,
        Transform::uniform_scale(0.5),
    );
    write(&base.join("other.vdb"), &[other]);
    let e = err(
        &scene(
            r#"density = { type = "vdb", file = "fire.vdb" }
temperature_grid = { type = "vdb", file = "other.vdb" }"#,
        ),
        base,
    );
    assert_starts(&e, "s.toml:18: medium[0].temperature_grid.file: ");
    assert!(e.contains("its transform differs"), "{e}");
    // A VDB side grid needs a VDB density
    let e = err(
        &scene(
            r#"density = { type = "constant" }
albedo_grid = { type = "vdb", file = "fire.vdb" }"#,
        ),
        base,
    );
    assert_starts(
        &e,
        "s.toml:18: medium[0].albedo_grid.type: an OpenVDB side grid",
    );
    // A non-VDB side grid fills the VDB density's box, as always
    let loaded = load(
        &scene(
            r#"density = { type = "vdb", file = "fire.vdb" }
albedo_grid = { type = "constant", value = 0.5 }"#,
        ),
        base,
    )
    .unwrap();
    let m = loaded.scene.media[0].as_grid().unwrap();
    assert_eq!(m.albedo_grid.as_ref().unwrap().bounds(), m.density.bounds());
}

#[test]
fn grids_that_are_not_densities_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path();
    let t = Transform::uniform_scale(1.0);
    let text = |file: &str| scene(&format!(r#"density = {{ type = "vdb", file = "{file}" }}"#));
    // A level set
    let mut sdf = fog("surface", [0, 0, 0], 0.3, t.clone());
    sdf.metadata
        .set("class", voltrace_vdb::MetaValue::String("level set".into()));
    write(&base.join("sdf.vdb"), &[sdf]);
    let e = err(&text("sdf.vdb"), base);
    assert!(e.contains("grid \"surface\": is a level set"), "{e}");
    // A non-zero background
    write(
        &base.join("bg.vdb"),
        &[fog("density", [0, 0, 0], 0.5, t.clone())],
    );
    let e = err(&text("bg.vdb"), base);
    assert!(
        e.contains("has background 0.5: a density's background must be 0"),
        "{e}"
    );
    // A negative voxel, named by its index
    let mut neg = fog("density", [8, 8, 8], 0.0, t.clone());
    let mut leaf = neg.leaves()[0].clone();
    leaf.values[Leaf::offset(3, 4, 3)] = -2.0;
    neg = VdbGrid::from_leaves("density", t.clone(), 0.0, vec![leaf], vec![]).unwrap();
    write(&base.join("neg.vdb"), &[neg]);
    let e = err(&text("neg.vdb"), base);
    assert!(
        e.contains("voxel [11, 12, 11] is -2: values must be finite and >= 0"),
        "{e}"
    );
    // Leaves are decoded in parallel, dense or into bricks: the first bad voxel in
    // the file's order of leaves is the one named
    let mut leaves = Vec::new();
    for (k, origin) in [[8, 8, 8], [64, 8, 8], [8, 64, 8], [8, 8, 64]]
        .into_iter()
        .enumerate()
    {
        let mut l = fog("density", origin, 0.0, t.clone()).leaves()[0].clone();
        if k > 0 {
            l.values[Leaf::offset(1, 2, 3)] = -(k as f32);
        }
        leaves.push(l);
    }
    let bad = VdbGrid::from_leaves("density", t.clone(), 0.0, leaves, vec![]).unwrap();
    write(&base.join("bad.vdb"), &[bad]);
    let first = voltrace_vdb::read(base.join("bad.vdb"), "density").unwrap();
    let named = first
        .leaves()
        .iter()
        .find(|l| l.values.iter().any(|v| *v < 0.0))
        .map(|l| {
            (
                l.coord(Leaf::offset(1, 2, 3)),
                l.values[Leaf::offset(1, 2, 3)],
            )
        })
        .unwrap();
    for layout in ["dense", "sparse"] {
        let e = err(
            &scene(&format!(
                r#"density = {{ type = "vdb", file = "bad.vdb", layout = "{layout}" }}"#
            )),
            base,
        );
        let want = format!("voxel {:?} is {}: values must be", named.0, named.1);
        assert!(e.contains(&want), "{layout}: {e}");
    }
    // No active voxel
    let empty = VdbGrid::from_leaves("density", t.clone(), 0.0, vec![], vec![]).unwrap();
    write(&base.join("empty.vdb"), &[empty]);
    assert!(err(&text("empty.vdb"), base).contains("has no active voxels"));
}

#[test]
fn the_first_float_grid_is_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path();
    let t = Transform::uniform_scale(1.0);
    write(
        &base.join("two.vdb"),
        &[
            fog("smoke", [0, 0, 0], 0.0, t.clone()),
            fog("heat", [64, 0, 0], 0.0, t.clone()),
        ],
    );
    let loaded = load(
        &scene(r#"density = { type = "vdb", file = "two.vdb" }"#),
        base,
    )
    .unwrap();
    let b = loaded.scene.media[0].world_bounds();
    assert_eq!(b.min, Vec3::new(0.5, -0.5, 1.5));
    let loaded = load(
        &scene(r#"density = { type = "vdb", file = "two.vdb", grid = "heat" }"#),
        base,
    )
    .unwrap();
    assert_eq!(loaded.scene.media[0].world_bounds().min.x, 64.5);
}

#[test]
fn every_kind_of_map_puts_the_voxels_where_the_file_does() {
    let dir = tempfile::tempdir().unwrap();
    let base = dir.path();
    let shear = DAffine3 {
        matrix3: glam::DMat3::from_cols(
            DVec3::new(0.3, 0.0, 0.0),
            DVec3::new(0.1, 0.25, 0.0),
            DVec3::new(0.0, 0.05, 0.4),
        ),
        translation: DVec3::new(-1.0, 0.5, 2.0),
    };
    let maps = [
        Transform::uniform_scale(0.1),
        Transform::scale_translate(DVec3::new(0.2, 0.3, 0.1), DVec3::new(5.0, -3.0, 1.0)),
        Transform::scale_translate(DVec3::new(-0.2, 0.3, 0.1), DVec3::new(5.0, -3.0, 1.0)),
        Transform::from_affine(DAffine3::from_scale_rotation_translation(
            DVec3::splat(0.5),
            glam::DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7),
            DVec3::new(1.0, 2.0, 3.0),
        )),
        Transform::from_affine(shear),
    ];
    for (k, t) in maps.into_iter().enumerate() {
        let g = fog("density", [-16, 8, 0], 0.0, t.clone());
        write(&base.join(format!("m{k}.vdb")), std::slice::from_ref(&g));
        let text = scene(&format!(
            r#"density = {{ type = "vdb", file = "m{k}.vdb" }}"#
        ));
        let loaded = load(&text, base).unwrap();
        let m = loaded.scene.media[0].as_grid().unwrap();
        let mut r = 0.37f64;
        for n in 0..500 {
            r = (r * 9301.0 + 49297.0) % 233280.0;
            let u = r / 233280.0;
            let ijk = if n < 48 {
                DVec3::new(
                    (-14 + n % 4) as f64,
                    (9 + n / 4 % 6) as f64,
                    (3 + n / 24) as f64,
                )
            } else {
                DVec3::new(
                    -16.0 + 8.0 * u,
                    8.0 + 8.0 * ((u * 7.0) % 1.0),
                    8.0 * ((u * 13.0) % 1.0),
                )
            };
            let p = t.world_from_index.transform_point3(ijk).as_vec3();
            let got = m.sigma_t(p) as f64 / 2.0;
            let want = box_sample(&g, ijk);
            assert!(
                (got - want).abs() < 2e-5,
                "map {k} at {ijk}: {got} vs {want}"
            );
        }
        // Scale-translate maps need no medium transform at all
        let rigid = m.world_from_medium();
        if k < 2 {
            assert_eq!(*rigid, glam::Affine3A::IDENTITY, "map {k}");
        }
    }
}
