//! A 1024³ sparse grid with 2% of its voxels active (five smooth spheres of bricks)
//! loads and renders in every integrator, in memory proportional to its bricks: a
//! dense copy would take 4 GiB. Its own test binary, so that the process's resident
//! memory measures this grid alone.

use std::path::Path;
use std::time::Instant;
use voltrace_core::grid::sparse::brick_offset;
use voltrace_core::grid::SparseGridBuilder;
use voltrace_core::{Bounds3, DensityGrid, PhaseFunction, Vec3};
use voltrace_media::{GridMedium, Medium};

const N: usize = 1024;
const SPHERES: [([f32; 3], f32); 5] = [
    ([300.0, 300.0, 300.0], 101.0),
    ([700.0, 350.0, 500.0], 101.0),
    ([500.0, 700.0, 300.0], 101.0),
    ([300.0, 650.0, 750.0], 101.0),
    ([750.0, 750.0, 700.0], 101.0),
];

/// Resident memory of this process, bytes (Linux `/proc/self/statm`).
fn rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

fn density_at(p: Vec3) -> f32 {
    SPHERES
        .iter()
        .map(|&(c, r)| (1.0 - (p - Vec3::from(c)).length_squared() / (r * r)).max(0.0))
        .fold(0.0, f32::max)
}

const SCENE: &str = r#"
[render]
width = 32
height = 32
spp = 2
light_grid_resolution = [64, 64, 64]
p1_resolution = [32, 32, 32]

[camera]
position = [0.5, -1.2, 0.5]
look_at = [0.5, 0.5, 0.5]
fov = 50.0

[[light]]
type = "directional"
direction = [0.4, -0.3, 0.85]
irradiance = 4.0

[[medium]]
density = { type = "constant" }
"#;

/// Set in the child process that runs a memory test alone.
const ALONE: &str = "VOLTRACE_MEMORY_TEST_ALONE";

/// Whether this process runs the test `name` alone (the resident memory is the whole
/// process's: a memory test measures in a process of its own, not beside the other
/// tests of this binary running at the same time). In the test harness's own process it
/// runs `name` alone in a child, checks that it passed, and returns false.
pub(crate) fn alone(name: &str) -> bool {
    if std::env::var_os(ALONE).is_some() {
        return true;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([name, "--exact", "--nocapture", "--test-threads=1"])
        .env(ALONE, "1")
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    eprintln!("{text}");
    assert!(out.status.success(), "{name} alone failed:\n{text}");
    assert!(
        text.contains("1 passed"),
        "{name} did not run alone:\n{text}"
    );
    false
}

#[test]
fn a_1024_cubed_grid_with_two_percent_active_renders_in_little_memory() {
    if !alone("sparse_1024::a_1024_cubed_grid_with_two_percent_active_renders_in_little_memory") {
        return;
    }
    let before = rss();
    let start = Instant::now();
    // Bricks that touch a sphere, voxel values at the cell centres (in voxel units)
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
    let mut b = SparseGridBuilder::new([N; 3], bounds, 0.0, [0; 3]).unwrap();
    let mut active = 0u64;
    for (c, r) in SPHERES {
        let lo = c.map(|v| ((v - r - 1.0) / 8.0).floor().max(0.0) as usize);
        let hi = c.map(|v| (((v + r + 1.0) / 8.0).ceil() as usize).min(N / 8));
        for bz in lo[2]..hi[2] {
            for by in lo[1]..hi[1] {
                for bx in lo[0]..hi[0] {
                    // Skip bricks the sphere does not reach
                    let b0 = Vec3::new(bx as f32, by as f32, bz as f32) * 8.0;
                    let nearest = Vec3::from(c).clamp(b0, b0 + Vec3::splat(8.0));
                    if (nearest - Vec3::from(c)).length() > r {
                        continue;
                    }
                    let brick = b.brick_mut([bx, by, bz]).unwrap();
                    for z in 0..8 {
                        for y in 0..8 {
                            for x in 0..8 {
                                let p = b0 + Vec3::new(x as f32, y as f32, z as f32) + 0.5;
                                let v = density_at(p);
                                let slot = &mut brick[brick_offset(x, y, z)];
                                active += u64::from(*slot == 0.0 && v > 0.0);
                                *slot = slot.max(v);
                            }
                        }
                    }
                }
            }
        }
    }
    let grid = b.build().unwrap();
    let built = start.elapsed().as_secs_f64();
    let fraction = active as f64 / (N * N * N) as f64;
    assert!(
        (0.019..0.021).contains(&fraction),
        "{active} active voxels: {:.3}%",
        100.0 * fraction
    );
    // Memory: 2 KiB per brick, 4 bytes per 8³ cell for the table and the majorant
    let bytes = grid.memory_bytes();
    let bricks = grid.brick_count();
    let expected = bricks * 2048 + 2 * (N / 8).pow(3) * 4 + 2048;
    assert!(bytes <= expected + 2048, "{bytes} vs {expected}");
    assert!(bytes < 160 << 20, "{} MiB", bytes >> 20);
    assert!(grid.max_value() > 0.99 && grid.max_value() <= 1.0);
    // Spot checks against the field
    for p in [
        Vec3::new(300.5, 300.5, 300.5),
        Vec3::new(700.5, 380.5, 520.5),
        Vec3::new(120.5, 900.5, 40.5),
    ] {
        let got = grid.sample(p / N as f32);
        assert!((got - density_at(p)).abs() < 1e-5, "{got} at {p}");
    }

    // Render it with every integrator
    let grid = DensityGrid::Sparse(grid);
    let medium = GridMedium::new(
        grid,
        30.0,
        Vec3::splat(0.9),
        PhaseFunction::henyey_greenstein(0.3).unwrap(),
        None,
    )
    .unwrap();
    let mut loaded =
        voltrace_scene::load_str(SCENE, Path::new("big.toml"), Path::new(".")).unwrap();
    loaded.scene.media = vec![Medium::Grid(medium)];
    let mut times = Vec::new();
    for integrator in ["single_scatter", "path", "p1"] {
        let i = match integrator {
            "single_scatter" => voltrace_render::Integrator::SingleScatter(Default::default()),
            "path" => voltrace_render::Integrator::Path(Default::default()),
            _ => voltrace_render::Integrator::P1(
                voltrace_render::P1::new(voltrace_render::P1Options {
                    resolution: Some([32, 32, 32]),
                    ..Default::default()
                })
                .unwrap(),
            ),
        };
        let t = Instant::now();
        let film = i.render(&loaded.scene, &loaded.settings, &|_| {}).unwrap();
        times.push((integrator, t.elapsed().as_secs_f64()));
        assert!(
            film.rgb
                .iter()
                .all(|c| c.is_finite() && c.min_element() >= 0.0),
            "{integrator}: finite"
        );
        let opaque = film.alpha.iter().filter(|&&a| a > 0.5).count();
        assert!(
            (20..800).contains(&opaque),
            "{integrator}: the spheres are in view ({opaque} of 1024 pixels opaque)"
        );
        let lit = film
            .rgb
            .iter()
            .map(|c| c.max_element())
            .fold(0.0f32, f32::max);
        assert!(lit > 0.01, "{integrator}: lit ({lit})");
    }
    // The process holds the bricks, not the box
    let after = rss();
    if let (Some(a), Some(b)) = (before, after) {
        let grown = b.saturating_sub(a);
        eprintln!(
            "1024^3 sparse grid: {active} active voxels ({:.2}%), {bricks} bricks, {:.1} MiB \
             (dense: 4096 MiB); built in {built:.2} s; RSS grew {:.1} MiB; renders {times:?}",
            100.0 * fraction,
            bytes as f64 / (1 << 20) as f64,
            grown as f64 / (1 << 20) as f64
        );
        assert!(grown < 400 << 20, "RSS grew {} MiB", grown >> 20);
    }
}
