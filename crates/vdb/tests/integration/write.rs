//! Writing: files our reader reads back exactly, and that OpenVDB itself reads —
//! `vdb_print -l -m` (Debian package `libopenvdb-tools`) and, where installed, the
//! `pyopenvdb` module (Debian `python3-openvdb`). Those checks are skipped with a note
//! when the tool is missing.

use glam::{DAffine3, DQuat, DVec3};
use std::path::{Path, PathBuf};
use std::process::Command;
use voltrace_core::{Affine3A, Bounds3, DenseGrid, Vec3};
use voltrace_vdb::{
    IndexBounds, Leaf, Tile, Transform, ValueType, VdbError, VdbFile, VdbGrid, WriteCompression,
    WriteOptions,
};

/// `vdb_print -l -m path`, or `None` (with a note) when vdb_print is not installed.
fn vdb_print(path: &Path) -> Option<String> {
    match Command::new("vdb_print")
        .arg("-l")
        .arg("-m")
        .arg(path)
        .output()
    {
        Ok(o) => {
            assert!(
                o.status.success(),
                "vdb_print rejected {}: {}",
                path.display(),
                String::from_utf8_lossy(&o.stderr)
            );
            Some(String::from_utf8_lossy(&o.stdout).into_owned())
        }
        Err(_) => {
            eprintln!("note: vdb_print not installed (apt-get install libopenvdb-tools), skipping");
            None
        }
    }
}

/// The value after `key` on its line of vdb_print's output, with thousands separators
/// removed.
fn field(out: &str, key: &str) -> String {
    out.lines()
        .find_map(|l| l.trim().strip_prefix(key))
        .unwrap_or_else(|| panic!("no \"{key}\" in\n{out}"))
        .trim()
        .replace(',', "")
}

/// Runs `script` under a Python that has `pyopenvdb`, or `None` (with a note).
fn pyopenvdb(script: &str) -> Option<String> {
    for py in ["python3", "/usr/bin/python3"] {
        let ok = Command::new(py)
            .args(["-c", "import pyopenvdb"])
            .output()
            .is_ok_and(|o| o.status.success());
        if ok {
            let o = Command::new(py).args(["-c", script]).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            return Some(String::from_utf8_lossy(&o.stdout).trim().to_owned());
        }
    }
    eprintln!("note: pyopenvdb not installed (apt-get install python3-openvdb), skipping");
    None
}

/// A smooth blob over a block that straddles the origin, a root-node boundary (4096)
/// is far away, so a second blob is placed across it.
fn sample_grid(name: &str, transform: Transform) -> (VdbGrid, Vec<f32>, [i32; 3], [usize; 3]) {
    let (min, dims) = ([-13, -7, 4090], [29, 17, 12]);
    let mut data = vec![0.0f32; dims.iter().product()];
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let p = Vec3::new(x as f32 - 14.0, y as f32 - 8.0, z as f32 - 6.0);
                let v = (1.0 - p.length() / 9.0).max(0.0);
                data[(z * dims[1] + y) * dims[0] + x] = v;
            }
        }
    }
    let g = VdbGrid::from_dense(name, min, dims, &data, 0.0, transform).unwrap();
    (g, data, min, dims)
}

fn equal_grids(a: &VdbGrid, b: &VdbGrid) {
    assert_eq!(a.active_voxel_count(), b.active_voxel_count());
    assert_eq!(a.active_bounds(), b.active_bounds());
    assert_eq!(a.background(), b.background());
    assert_eq!(a.transform.world_from_index, b.transform.world_from_index);
    let mut x: Vec<_> = a.active_leaf_voxels().collect();
    let mut y: Vec<_> = b.active_leaf_voxels().collect();
    x.sort_by_key(|v| v.0);
    y.sort_by_key(|v| v.0);
    assert_eq!(x, y);
    for l in a.leaves() {
        for n in 0..512 {
            assert_eq!(a.value(l.coord(n)), b.value(l.coord(n)));
        }
    }
}

#[test]
fn dense_round_trip_raw_and_zip_read_by_openvdb() {
    let dir = tempfile::tempdir().unwrap();
    let t = Transform::scale_translate(DVec3::new(0.5, 0.5, 0.5), DVec3::new(1.0, -2.0, 3.0));
    let (g, data, min, dims) = sample_grid("density", t);
    let active = data.iter().filter(|&&v| v > 0.0).count() as u64;
    assert_eq!(g.active_voxel_count(), active);
    for (c, file) in [
        (WriteCompression::None, "raw.vdb"),
        (WriteCompression::Zip, "zip.vdb"),
    ] {
        let path = dir.path().join(file);
        voltrace_vdb::write(
            &path,
            std::slice::from_ref(&g),
            &WriteOptions {
                compression: c,
                ..WriteOptions::default()
            },
        )
        .unwrap();
        let back = voltrace_vdb::read(&path, "density").unwrap();
        equal_grids(&g, &back);
        let box_ = IndexBounds {
            min,
            max: [0, 1, 2].map(|a| min[a] + dims[a] as i32 - 1),
        };
        assert_eq!(back.to_dense_in(box_).unwrap().data, data);
        let b = back.active_bounds().unwrap();

        let Some(out) = vdb_print(&path) else {
            continue;
        };
        assert_eq!(field(&out, "Number of active voxels:"), active.to_string());
        assert_eq!(
            field(&out, "Bounding box of active voxels:"),
            format!(
                "[{} {} {}] -> [{} {} {}]",
                b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
            )
        );
        assert_eq!(field(&out, "Max value:"), "1");
        assert_eq!(field(&out, "Type:"), "Tree_float_5_4_3");
        assert_eq!(field(&out, "voxel size:"), "0.5");
        assert_eq!(field(&out, "file_voxel_count:"), active.to_string());
        assert!(out.contains("[1, -2, 3, 1]"), "{out}");
    }
    let zip = std::fs::metadata(dir.path().join("zip.vdb")).unwrap().len();
    let raw = std::fs::metadata(dir.path().join("raw.vdb")).unwrap().len();
    assert!(zip < raw / 4, "zip {zip} bytes, raw {raw}");

    // OpenVDB's own reader agrees voxel for voxel (sum over the active values).
    let sum: f64 = data.iter().map(|&v| v as f64).sum();
    let script = format!(
        "import pyopenvdb as v\ng = v.read({:?}, 'density')\nprint(g.activeVoxelCount(), repr(sum(x.value for x in g.citerOnValues())), g.getConstAccessor().getValue((1, 1, 4096)))",
        dir.path().join("zip.vdb").to_str().unwrap()
    );
    if let Some(out) = pyopenvdb(&script) {
        let f: Vec<&str> = out.split(' ').collect();
        assert_eq!(f[0], active.to_string());
        let s: f64 = f[1].parse().unwrap();
        assert!((s - sum).abs() < 1e-6 * sum, "{s} vs {sum}");
        let v: f32 = f[2].parse().unwrap();
        assert_eq!(v, g.value([1, 1, 4096]));
    }
}

#[test]
fn affine_transform_tiles_and_two_grids() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.vdb");
    let m = DAffine3::from_scale_rotation_translation(
        DVec3::new(0.1, 0.2, 0.3),
        DQuat::from_rotation_z(0.5),
        DVec3::new(4.0, 5.0, 6.0),
    );
    let (a, ..) = sample_grid("density", Transform::from_affine(m));
    assert_eq!(a.transform.map_type, "AffineMap");
    // A grid of one leaf and three tiles: 8³ and 128³ active, one inactive 8³.
    let mut leaf = Leaf::new([-8, 0, 0], 0.0);
    leaf.values[Leaf::offset(7, 0, 3)] = 2.5;
    leaf.set_active(Leaf::offset(7, 0, 3), true);
    let tiles = vec![
        Tile {
            origin: [0, 0, 0],
            dim: 8,
            value: 1.0,
            active: true,
        },
        Tile {
            origin: [16, 0, 0],
            dim: 8,
            value: 0.5,
            active: false,
        },
        Tile {
            origin: [128, 128, -128],
            dim: 128,
            value: 0.25,
            active: true,
        },
    ];
    let b = VdbGrid::from_leaves(
        "temperature",
        Transform::uniform_scale(0.25),
        0.0,
        vec![leaf],
        tiles,
    )
    .unwrap();
    voltrace_vdb::write(&path, &[a.clone(), b.clone()], &WriteOptions::default()).unwrap();
    let f = VdbFile::open(&path).unwrap();
    assert_eq!(f.grid_names(), ["density", "temperature"]);
    equal_grids(&a, &f.read_grid("density").unwrap());
    let back = f.read_grid("temperature").unwrap();
    equal_grids(&b, &back);
    assert_eq!(back.tiles().len(), 3);
    assert_eq!(back.active_voxel_count(), 1 + 512 + 128u64.pow(3));
    assert_eq!(back.value([20, 3, 3]), 0.5);
    assert!(!back.is_active([20, 3, 3]));
    assert_eq!(back.value([200, 255, -1]), 0.25);
    assert_eq!(
        back.active_bounds(),
        Some(IndexBounds {
            min: [-1, 0, -128],
            max: [255, 255, 7]
        })
    );

    let Some(out) = vdb_print(&path) else { return };
    assert!(
        out.contains("Name: density") && out.contains("Name: temperature"),
        "{out}"
    );
    let counts: Vec<String> = out
        .lines()
        .filter_map(|l| l.trim().strip_prefix("Number of active voxels:"))
        .map(|s| s.trim().replace(',', ""))
        .collect();
    assert_eq!(
        counts,
        [
            a.active_voxel_count().to_string(),
            (1 + 512 + 128u64.pow(3)).to_string()
        ]
    );
    assert!(
        out.contains("Bounding box of active voxels: [-1, 0, -128] -> [255, 255, 7]"),
        "{out}"
    );
    // The affine map's matrix, row 4 the translation.
    assert!(out.contains("[4, 5, 6, 1]"), "{out}");
}

#[test]
fn dragon_rewritten_reads_the_same() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vdb/dragon.vdb");
    if !src.exists() {
        eprintln!("note: {} is absent, skipping", src.display());
        return;
    }
    let g = voltrace_vdb::read(&src, "density").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dragon.vdb");
    voltrace_vdb::write(&path, std::slice::from_ref(&g), &WriteOptions::default()).unwrap();
    let back = voltrace_vdb::read(&path, "density").unwrap();
    equal_grids(&g, &back);
    assert_eq!(back.class(), Some("fog volume"));
    let Some(out) = vdb_print(&path) else { return };
    assert_eq!(field(&out, "Number of active voxels:"), "19660");
    assert_eq!(
        field(&out, "Bounding box of active voxels:"),
        "[16 1 35] -> [85 49 65]"
    );
    assert_eq!(field(&out, "Min value:"), "2.89331e-05");
    assert_eq!(field(&out, "class:"), "fog volume");
}

#[test]
fn from_dense_grid_keeps_world_positions() {
    let bounds = Bounds3::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(1.0, 1.0, 3.0));
    let grid = DenseGrid::from_fn([8, 4, 4], bounds, |p| (p.x + 1.0) * 0.5).unwrap();
    let world_from_medium = Affine3A::from_translation(Vec3::new(10.0, 0.0, 0.0));
    let g = VdbGrid::from_dense_grid("density", &grid, world_from_medium).unwrap();
    assert_eq!(g.active_voxel_count(), 128);
    assert_eq!(g.class(), Some("fog volume"));
    // Voxel (x, y, z) at index (x, y, z), its centre where the dense grid has it.
    let c = grid.voxel_center(5, 2, 1);
    let w = g
        .transform
        .index_to_world(DVec3::new(5.0, 2.0, 1.0))
        .as_vec3();
    assert!(
        (w - world_from_medium.transform_point3(c)).length() < 1e-6,
        "{w}"
    );
    assert_eq!(g.value([5, 2, 1]), grid.value(5, 2, 1));
    let (back, world_from_index) = g.to_dense_grid().unwrap();
    assert_eq!(back.data(), grid.data());
    let p = world_from_index.transform_point3(back.voxel_center(5, 2, 1));
    assert!((p - world_from_medium.transform_point3(c)).length() < 1e-5);
}

#[test]
fn invalid_grids_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.vdb");
    let (g, ..) = sample_grid("density", Transform::uniform_scale(1.0));
    let e =
        voltrace_vdb::write(&path, &[g.clone(), g.clone()], &WriteOptions::default()).unwrap_err();
    assert!(
        matches!(e, VdbError::InvalidGrid { .. }) && e.to_string().contains("two grids"),
        "{e}"
    );
    let mut singular = g.clone();
    singular.transform = Transform::uniform_scale(0.0);
    let e = voltrace_vdb::write(&path, &[singular], &WriteOptions::default()).unwrap_err();
    assert!(
        e.to_string().contains("bad.vdb") && e.to_string().contains("singular"),
        "{e}"
    );
    let mut nan = Leaf::new([0, 0, 0], 0.0);
    nan.values[3] = f32::NAN;
    let g =
        VdbGrid::from_leaves("n", Transform::uniform_scale(1.0), 0.0, vec![nan], vec![]).unwrap();
    assert!(voltrace_vdb::write(
        &path,
        &[g],
        &WriteOptions {
            compression: WriteCompression::None,
            ..WriteOptions::default()
        }
    )
    .is_err());
    assert!(!path.exists());
    assert!(VdbGrid::from_dense(
        "d",
        [0; 3],
        [2, 2, 2],
        &[1.0; 7],
        0.0,
        Transform::uniform_scale(1.0)
    )
    .is_err());
}

#[test]
fn double_trees_round_trip_and_read_by_openvdb() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("double.vdb");
    let (g, ..) = sample_grid("density", Transform::uniform_scale(0.2));
    let opts = WriteOptions {
        value_type: ValueType::Double,
        ..WriteOptions::default()
    };
    voltrace_vdb::write(&path, std::slice::from_ref(&g), &opts).unwrap();
    let back = voltrace_vdb::read(&path, "density").unwrap();
    assert_eq!(back.value_type(), ValueType::Double);
    assert_eq!(
        VdbFile::open(&path).unwrap().grids[0].grid_type,
        "Tree_double_5_4_3"
    );
    equal_grids(&g, &back);
    let Some(out) = vdb_print(&path) else { return };
    assert_eq!(field(&out, "Type:"), "Tree_double_5_4_3");
    assert_eq!(
        field(&out, "Number of active voxels:"),
        g.active_voxel_count().to_string()
    );
    assert_eq!(field(&out, "Max value:"), "1");
}
