//! The real Houdini file `shared/data/vdb/dragon.vdb` (OpenVDB 5.2, format 224, one
//! Blosc-compressed float fog volume, uniform scale 0.1). Expected numbers come from
//! OpenVDB itself: `vdb_print -l -m` (Debian `libopenvdb-tools` 10.0.1) and the
//! `pyopenvdb` module (`python3-openvdb`): active count, bounding box, leaf count,
//! min/max, the sum of all active values and single voxels (exact float bits).

use std::path::PathBuf;
use voltrace_vdb::{IndexBounds, MetaValue, ValueType, VdbError, VdbFile};

fn dragon() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vdb/dragon.vdb");
    if p.exists() {
        Some(p)
    } else {
        eprintln!("note: {} is absent, skipping", p.display());
        None
    }
}

#[test]
fn header_grids_and_metadata() {
    let Some(path) = dragon() else { return };
    let f = VdbFile::open(&path).unwrap();
    assert_eq!(f.file_version, 224);
    assert_eq!(f.library_version, (5, 2));
    assert_eq!(
        f.metadata.get_str("creator"),
        Some("Houdini 17.5.173/GEO_VDBTranslator")
    );
    assert_eq!(f.grid_names(), ["density"]);
    assert_eq!(f.grids[0].grid_type, "Tree_float_5_4_3");
    let g = f.read_grid("density").unwrap();
    assert_eq!(g.class(), Some("fog volume"));
    assert_eq!(g.value_type(), ValueType::Float);
    assert!(!g.saved_as_half());
    // COMPRESS_BLOSC | COMPRESS_ACTIVE_MASK ("blosc + active values")
    assert_eq!(g.compression(), 0x6);
    assert_eq!(
        g.metadata.get("file_voxel_count"),
        Some(&MetaValue::Int64(19_660))
    );
}

#[test]
fn counts_bounds_and_values_match_openvdb() {
    let Some(path) = dragon() else { return };
    let g = voltrace_vdb::read(&path, "density").unwrap();
    // vdb_print: "Number of active voxels: 19,660", "Leaf(131 x 8^3)",
    // "Bounding box of active voxels: [16, 1, 35] -> [85, 49, 65]", background 0.
    assert_eq!(g.active_voxel_count(), 19_660);
    assert_eq!(g.leaves().len(), 131);
    assert!(g.tiles().is_empty());
    assert_eq!(
        g.active_bounds(),
        Some(IndexBounds {
            min: [16, 1, 35],
            max: [85, 49, 65]
        })
    );
    assert_eq!(g.background(), 0.0);
    // Transform: UniformScaleMap, voxel size 0.1 (the f32 0.1 widened to double).
    assert_eq!(g.transform.map_type, "UniformScaleMap");
    let s = 0.1f32 as f64;
    assert_eq!(g.transform.voxel_size().to_array(), [s, s, s]);
    let p = g.transform.index_to_world(glam::DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(p.to_array(), [s, 2.0 * s, 3.0 * s]);
    // Voxels, as pyopenvdb's probeValue gives them (value bits, active).
    for (ijk, bits, active) in [
        ([22, 2, 39], 0x3d04a350u32, true),
        ([23, 3, 39], 0x3e030070, true),
        ([50, 25, 50], 0x3e9d9c6c, true),
        ([60, 30, 50], 0x3e517b92, true),
        ([30, 10, 40], 0x3e03773c, true),
        // An active voxel on each face of the bounding box.
        ([16, 32, 52], 0x3c503f0a, true),
        ([85, 29, 48], 0x3c8e65cd, true),
        ([29, 1, 47], 0x3bc4578a, true),
        ([40, 49, 44], 0x3dee2e02, true),
        ([63, 2, 35], 0x3d8cee08, true),
        ([30, 6, 65], 0x3c80e6a5, true),
        ([85, 30, 50], 0, false),
        ([16, 20, 50], 0, false),
        ([-100, 0, 1000], 0, false),
    ] {
        assert_eq!(g.value(ijk).to_bits(), bits, "{ijk:?}");
        assert_eq!(g.is_active(ijk), active, "{ijk:?}");
    }
    // Min/max of active values and their sum (pyopenvdb: 10186.861159738584 in
    // double; evalMinMax (2.89331e-05, 1)).
    let (mut sum, mut lo, mut hi) = (0f64, f32::MAX, f32::MIN);
    for (_, v) in g.active_leaf_voxels() {
        sum += v as f64;
        lo = lo.min(v);
        hi = hi.max(v);
    }
    assert!((sum - 10186.861159738584).abs() < 1e-9, "{sum}");
    assert_eq!(hi, 1.0);
    assert!((lo - 2.89331e-05).abs() < 1e-9, "{lo}");
}

#[test]
fn dense_grid_of_the_active_box() {
    let Some(path) = dragon() else { return };
    let g = voltrace_vdb::read(&path, "density").unwrap();
    let d = g.to_dense().unwrap();
    assert_eq!(d.dims, [70, 49, 31]);
    // pyopenvdb copyToArray over the same box: sum 10186.861159738584, 19660 non-zero.
    let sum: f64 = d.data.iter().map(|&v| v as f64).sum();
    assert!((sum - 10186.861159738584).abs() < 1e-9);
    assert_eq!(d.data.iter().filter(|&&v| v != 0.0).count(), 19_660);
    let (grid, world_from_index) = g.to_dense_grid().unwrap();
    assert_eq!(grid.dims(), [70, 49, 31]);
    // The box in index space: cell-centred samples on the integer voxels.
    assert_eq!(grid.bounds().min.to_array(), [15.5, 0.5, 34.5]);
    assert_eq!(grid.bounds().max.to_array(), [85.5, 49.5, 65.5]);
    let c = grid.voxel_center(50 - 16, 25 - 1, 50 - 35);
    assert_eq!(c.to_array(), [50.0, 25.0, 50.0]);
    assert_eq!(grid.value(50 - 16, 25 - 1, 50 - 35), g.value([50, 25, 50]));
    let w = world_from_index.transform_point3(c);
    assert!((w - glam::Vec3::new(5.0, 2.5, 5.0)).length() < 1e-5);
}

#[test]
fn unknown_grid_lists_the_names() {
    let Some(path) = dragon() else { return };
    let e = voltrace_vdb::read(&path, "temperature").unwrap_err();
    assert!(matches!(e, VdbError::UnknownGrid { .. }));
    let m = e.to_string();
    assert!(
        m.contains("dragon.vdb") && m.contains("\"temperature\"") && m.contains("\"density\""),
        "{m}"
    );
}
