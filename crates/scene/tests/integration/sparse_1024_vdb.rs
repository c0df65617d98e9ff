//! The 1024³ grid of `sparse_1024.rs` (five spheres, 2% of the voxels active) as an
//! OpenVDB file, with a speck in two opposite corners: a scene reads it without a
//! dense copy (the `auto` layout picks the sparse grid: 1026³ voxels in the box, 4.3 GB
//! dense) and renders it. Its own test binary, so that the resident memory measures
//! this load alone.

use std::path::Path;
use voltrace_core::Vec3;
use voltrace_vdb::{Leaf, Transform, VdbGrid, WriteCompression, WriteOptions};

const SPHERES: [([f32; 3], f32); 5] = [
    ([300.0, 300.0, 300.0], 101.0),
    ([700.0, 350.0, 500.0], 101.0),
    ([500.0, 700.0, 300.0], 101.0),
    ([300.0, 650.0, 750.0], 101.0),
    ([750.0, 750.0, 700.0], 101.0),
];

fn rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

#[test]
fn a_1024_cubed_vdb_with_two_percent_active_loads_sparse_and_renders() {
    if !crate::sparse_1024::alone(
        "sparse_1024_vdb::a_1024_cubed_vdb_with_two_percent_active_loads_sparse_and_renders",
    ) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spheres.vdb");
    // Leaves touching a sphere; voxel centres at integer index points
    let mut active = 0u64;
    {
        let mut leaves = Vec::new();
        for (c, r) in SPHERES {
            let c = Vec3::from(c);
            let lo = ((c - r - 1.0) / 8.0).floor().max(Vec3::ZERO);
            let hi = ((c + r + 1.0) / 8.0).ceil().min(Vec3::splat(128.0));
            for bz in lo.z as i32..hi.z as i32 {
                for by in lo.y as i32..hi.y as i32 {
                    for bx in lo.x as i32..hi.x as i32 {
                        let mut l = Leaf::new([bx * 8, by * 8, bz * 8], 0.0);
                        for n in 0..512 {
                            let p = Vec3::from(l.coord(n).map(|v| v as f32)) + 0.5;
                            let v = (1.0 - (p - c).length_squared() / (r * r)).max(0.0);
                            if v > 0.0 {
                                l.values[n] = v;
                                l.set_active(n, true);
                            }
                        }
                        if l.active_count() > 0 {
                            active += l.active_count() as u64;
                            leaves.push(l);
                        }
                    }
                }
            }
        }
        // A speck in two opposite corners: the active box is the whole 1024³
        for (origin, n) in [([0, 0, 0], 0), ([1016, 1016, 1016], 511)] {
            let mut l = Leaf::new(origin, 0.0);
            l.values[n] = 0.5;
            l.set_active(n, true);
            active += 1;
            leaves.push(l);
        }
        let g = VdbGrid::from_leaves(
            "density",
            Transform::uniform_scale(1.0 / 1024.0),
            0.0,
            leaves,
            vec![],
        )
        .unwrap();
        let options = WriteOptions {
            compression: WriteCompression::None,
            ..WriteOptions::default()
        };
        voltrace_vdb::write(&path, &[g], &options).unwrap();
    }
    let fraction = active as f64 / 1024f64.powi(3);
    assert!((0.019..0.021).contains(&fraction), "{fraction}");

    let before = rss();
    let text = r#"
[render]
integrator = "path"
width = 32
height = 32
spp = 2

[camera]
position = [0.5, -1.2, 0.5]
look_at = [0.5, 0.5, 0.5]
fov = 50.0

[[light]]
type = "directional"
direction = [0.4, -0.3, 0.85]
irradiance = 4.0

[[medium]]
kappa = 30.0
albedo = 0.9
density = { type = "vdb", file = "spheres.vdb" }
"#;
    let loaded = voltrace_scene::load_str(text, Path::new("big.toml"), dir.path()).unwrap();
    let grid = &loaded.scene.media[0].as_grid().unwrap().density;
    assert_eq!(grid.layout(), "sparse", "auto: a large, mostly empty box");
    assert_eq!(grid.dims(), [1026; 3], "the active box grown by one voxel");
    let bytes = grid.memory_bytes();
    assert!(bytes < 160 << 20, "{} MiB", bytes >> 20);
    let film = loaded
        .integrator
        .render(&loaded.scene, &loaded.settings, &|_| {})
        .unwrap();
    let opaque = film.alpha.iter().filter(|&&a| a > 0.5).count();
    assert!((20..800).contains(&opaque), "{opaque}");
    if let (Some(a), Some(b)) = (before, rss()) {
        let grown = b.saturating_sub(a);
        eprintln!(
            "1024^3 VDB ({active} active voxels): grid {:.1} MiB, box {:?}, RSS grew {:.1} MiB \
             after the load (the file is read whole) and a 32 x 32 path render",
            bytes as f64 / (1 << 20) as f64,
            grid.dims(),
            grown as f64 / (1 << 20) as f64
        );
        assert!(grown < 600 << 20, "RSS grew {} MiB", grown >> 20);
    }
}
