//! Files written by OpenVDB 10 itself (`tests/data/fixtures.vdb`, made by
//! `tests/data/make_fixtures.py` with Debian's pyopenvdb, which also printed every
//! expected number below): a narrow-band level set under an affine map (background
//! 1.5, inactive voxels ±1.5, so mask compression with stored inactive values and
//! selection masks), an instance of it (sharing its tree) under another map, and a
//! fog volume saved as 16-bit halves with active 8³ and 128³ tiles, all
//! Blosc-compressed.

use glam::DVec3;
use std::path::PathBuf;
use voltrace_vdb::{IndexBounds, VdbFile, VdbGrid, WriteOptions};

fn fixtures() -> VdbFile {
    VdbFile::open(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/fixtures.vdb"))
        .unwrap()
}

/// Sum of active values, tiles weighted by their voxel count (as the script sums).
fn active_sum(g: &VdbGrid) -> f64 {
    let leaves: f64 = g.active_leaf_voxels().map(|(_, v)| v as f64).sum();
    let tiles: f64 = g
        .tiles()
        .iter()
        .filter(|t| t.active)
        .map(|t| t.value as f64 * (t.dim as f64).powi(3))
        .sum();
    leaves + tiles
}

fn check_probes(g: &VdbGrid, probes: &[([i32; 3], u32, bool)]) {
    for &(ijk, bits, active) in probes {
        assert_eq!(g.value(ijk).to_bits(), bits, "{} {ijk:?}", g.name);
        assert_eq!(g.is_active(ijk), active, "{} {ijk:?}", g.name);
    }
}

#[test]
fn level_set_with_affine_map() {
    let f = fixtures();
    assert_eq!(f.grid_names(), ["sphere", "half", "sphere_instance"]);
    let g = f.read_grid("sphere").unwrap();
    assert_eq!(g.class(), Some("level set"));
    assert_eq!(g.active_voxel_count(), 7674);
    assert_eq!(g.leaves().len(), 46);
    assert_eq!(
        g.active_bounds(),
        Some(IndexBounds {
            min: [-10, -8, -6],
            max: [14, 16, 18]
        })
    );
    assert_eq!(g.background(), 1.5);
    assert!((active_sum(&g) - 2071.2980728149414).abs() < 1e-9);
    assert_eq!(g.transform.map_type, "AffineMap");
    let w = g.transform.index_to_world(DVec3::new(1.0, 2.0, 3.0));
    assert!((w - DVec3::new(1.071112154692792, 3.11577016515721, 4.5)).length() < 1e-12);
    check_probes(
        &g,
        &[
            ([0, 0, 0], 0xbfa1115e, true),
            ([2, 4, 16], 0x00000000, true),
            // Inside: inactive -background; outside: the background.
            ([2, 4, 6], 0xbfc00000, false),
            ([0, 0, 2], 0xbfc00000, false),
            ([1, 2, 3], 0xbfc00000, false),
            ([10, 0, 2], 0xbdcee3c0, true),
            ([-5, 3, 1], 0xbf2b7cc8, true),
            ([66, 66, 66], 0x3fc00000, false),
            ([300, 0, 0], 0x3fc00000, false),
        ],
    );
    // A level set is no density: negative values are refused by the dense grid.
    assert!(g.to_dense_grid().is_err());
    assert_eq!(g.to_dense().unwrap().dims, [25, 25, 25]);
}

#[test]
fn instanced_grid_shares_the_tree() {
    let f = fixtures();
    assert_eq!(f.grids[2].instance_parent, "sphere");
    let (a, b) = (
        f.read_grid("sphere").unwrap(),
        f.read_grid("sphere_instance").unwrap(),
    );
    assert_eq!(b.leaves(), a.leaves());
    assert_eq!(b.active_voxel_count(), 7674);
    assert_eq!(b.transform.map_type, "UniformScaleMap");
    let w = b.transform.index_to_world(DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(w, DVec3::new(2.0, 4.0, 6.0));
}

#[test]
fn half_floats_and_tiles() {
    let g = fixtures().read_grid("half").unwrap();
    assert!(g.saved_as_half());
    assert_eq!(g.active_voxel_count(), 2_098_185);
    assert_eq!(g.leaves().len(), 4);
    assert_eq!(g.tiles().iter().filter(|t| t.active).count(), 2);
    assert_eq!(
        g.active_bounds(),
        Some(IndexBounds {
            min: [-5, -5, 0],
            max: [255, 127, 127]
        })
    );
    assert!((active_sum(&g) - 1573283.9364013672).abs() < 1e-6);
    assert_eq!(g.transform.map_type, "UniformScaleMap");
    assert_eq!(g.transform.voxel_size(), DVec3::splat(0.25));
    check_probes(
        &g,
        &[
            ([0, 0, 0], 0x3f2ae000, true),
            ([2, 4, 16], 0, false),
            ([0, 0, 2], 0x3f802000, true),
            ([4, 1, 3], 0x3e968000, true),
            ([-5, 3, 1], 0x3c758000, true),
            ([1, 2, 3], 0x3f17c000, true),
            ([66, 66, 66], 0x3f000000, true),
            ([200, 100, 100], 0x3f400000, true),
            ([300, 0, 0], 0, false),
        ],
    );
}

#[test]
fn fixtures_survive_our_writer() {
    let f = fixtures();
    let grids = [f.read_grid("sphere").unwrap(), f.read_grid("half").unwrap()];
    // (The instance is written as a grid of its own.)
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("again.vdb");
    voltrace_vdb::write(&path, &grids, &WriteOptions::default()).unwrap();
    let back = VdbFile::open(&path).unwrap();
    // OpenVDB reads the rewritten level set (inactive -background tiles inside) too.
    match std::process::Command::new("vdb_print")
        .arg("-l")
        .arg(&path)
        .output()
    {
        Ok(o) => {
            let out = String::from_utf8_lossy(&o.stdout);
            assert!(
                o.status.success() && out.contains("Number of active voxels:       7,674"),
                "{out}"
            );
            assert!(out.contains("Background value: 1.5"), "{out}");
        }
        Err(_) => {
            eprintln!("note: vdb_print not installed (apt-get install libopenvdb-tools), skipping")
        }
    }
    for g in &grids {
        let b = back.read_grid(&g.name).unwrap();
        assert_eq!(b.active_voxel_count(), g.active_voxel_count());
        assert_eq!(b.active_bounds(), g.active_bounds());
        assert_eq!(b.transform, g.transform);
        assert_eq!(active_sum(&b), active_sum(g));
        // Every stored value, active or not, is kept.
        for l in g.leaves() {
            for n in 0..512 {
                let p = l.coord(n);
                assert_eq!(b.value(p).to_bits(), g.value(p).to_bits(), "{p:?}");
                assert_eq!(b.is_active(p), g.is_active(p));
            }
        }
    }
}

#[test]
fn leaves_decoded_one_by_one_are_the_grid_read_whole() {
    // Every fixture grid (level set, instance, half floats with tiles), one decoder
    // reused over all leaves; the active boxes computed from the masks alone
    let f = fixtures();
    let mut compared = 0;
    for d in &f.grids {
        let name = d.unique_name.clone();
        let (Ok(whole), Ok(topology)) = (f.read_grid(&name), f.read_topology(&name)) else {
            continue;
        };
        assert_eq!(topology.leaves().len(), whole.leaves().len(), "{name}");
        assert_eq!(topology.tiles(), whole.tiles(), "{name}");
        assert_eq!(topology.active_bounds(), whole.active_bounds(), "{name}");
        assert_eq!(topology.background(), whole.background(), "{name}");
        let mut decoder = topology.decoder();
        let mut values = [0.0f32; voltrace_vdb::LEAF_VOXELS];
        for (i, (t, l)) in topology.leaves().iter().zip(whole.leaves()).enumerate() {
            assert_eq!((t.origin, t.value_mask), (l.origin, l.value_mask), "{name}");
            assert_eq!(t.active_count(), l.active_count());
            decoder.decode(i, &mut values).unwrap();
            assert!(
                values
                    .iter()
                    .zip(&l.values)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{name}: leaf {i}"
            );
        }
        compared += 1;
    }
    assert_eq!(compared, f.grids.len());
}
