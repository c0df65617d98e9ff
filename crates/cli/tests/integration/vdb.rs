//! OpenVDB end to end: `voltrace noise -o x.vdb` and `voltrace particles --format vdb`
//! write files OpenVDB's `vdb_print` reads (checked where installed) and scenes load;
//! the same density from `.npy`, `.vol` and `.vdb` renders the same image.

use std::path::Path;
use std::process::Command;
use voltrace_core::grid::{npy, vol};
use voltrace_core::{Affine3A, Bounds3, DenseGrid, Vec3};
use voltrace_vdb::{VdbFile, VdbGrid, WriteOptions};

use crate::common;
use common::{stderr, voltrace};

/// `vdb_print -l -m path`, or `None` (with a note) when vdb_print is not installed.
fn vdb_print(path: &Path) -> Option<String> {
    match Command::new("vdb_print")
        .args(["-l", "-m"])
        .arg(path)
        .output()
    {
        Ok(o) => {
            assert!(o.status.success(), "vdb_print: {}", stderr(&o));
            Some(String::from_utf8_lossy(&o.stdout).into_owned())
        }
        Err(_) => {
            eprintln!("note: vdb_print not installed (apt-get install libopenvdb-tools), skipping");
            None
        }
    }
}

/// The value after `key` on its line of vdb_print's output, without thousands commas.
fn field(out: &str, key: &str) -> String {
    out.lines()
        .find_map(|l| l.trim().strip_prefix(key))
        .unwrap_or_else(|| panic!("no \"{key}\" in\n{out}"))
        .trim()
        .replace(',', "")
}

/// A scene around a medium whose density table is `density`.
fn scene(density: &str) -> String {
    format!(
        r#"
[render]
width = 40
height = 32
spp = 1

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
density = {density}
"#
    )
}

fn render(dir: &Path, name: &str, density: &str, extra: &[&str]) -> Vec<f32> {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, scene(density)).unwrap();
    let out = dir.join(format!("{name}.exr"));
    let mut args = vec![
        "render",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--no-png",
        "-q",
    ];
    args.extend_from_slice(extra);
    let o = voltrace(&args);
    assert!(o.status.success(), "{name}: {}", stderr(&o));
    voltrace_image::read_exr_rgba(&out).unwrap().2
}

#[test]
fn the_same_density_from_npy_vol_and_vdb_renders_the_same_image() {
    let dir = tempfile::tempdir().unwrap();
    // A blob that is non-zero exactly on voxels 1..n-2 of every axis: the VDB's active
    // box grown by one voxel (what a scene reads) is then the whole npy box.
    let dims = [30, 26, 14];
    let bounds = Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 26.0 / 30.0, 14.0 / 30.0));
    let mut data = vec![0.0f32; dims.iter().product()];
    for z in 1..dims[2] - 1 {
        for y in 1..dims[1] - 1 {
            for x in 1..dims[0] - 1 {
                let u = [x, y, z].map(|c| c as f32);
                let r = ((u[0] - 14.0) / 14.0).powi(2)
                    + ((u[1] - 12.5) / 12.0).powi(2)
                    + ((u[2] - 6.5) / 6.0).powi(2);
                let ripple = 0.3 * (u[0] * 0.9).sin() * (u[1] * 0.7).cos();
                data[(z * dims[1] + y) * dims[0] + x] = (1.2 - r + ripple).max(0.02);
            }
        }
    }
    npy::write(&dir.path().join("d.npy"), dims, &data).unwrap();
    vol::write(&dir.path().join("d.vol"), dims, &data, bounds).unwrap();
    let grid = DenseGrid::new(dims, data, bounds).unwrap();
    let vdb = VdbGrid::from_dense_grid("density", &grid, Affine3A::IDENTITY).unwrap();
    voltrace_vdb::write(dir.path().join("d.vdb"), &[vdb], &WriteOptions::default()).unwrap();

    for integrator in ["single_scatter", "p1"] {
        let args = ["--integrator", integrator];
        let a = render(
            dir.path(),
            "npy",
            r#"{ type = "npy", file = "d.npy" }"#,
            &args,
        );
        let b = render(
            dir.path(),
            "vol",
            r#"{ type = "vol", file = "d.vol" }"#,
            &args,
        );
        let c = render(
            dir.path(),
            "vdb",
            r#"{ type = "vdb", file = "d.vdb" }"#,
            &args,
        );
        assert_eq!(
            a, b,
            "{integrator}: npy and vol: the same grid, bit for bit"
        );
        // The VDB grid lives in index space behind its transform: f32 rounding only.
        let peak = a.iter().copied().fold(0.0f32, f32::max);
        let worst = a
            .iter()
            .zip(&c)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(peak > 0.05, "{integrator}: the cloud is lit ({peak})");
        assert!(
            worst <= 1e-4 * peak,
            "{integrator}: npy vs vdb differ by {worst} (peak {peak})"
        );
        let opaque = a.chunks(4).filter(|p| p[3] > 0.5).count();
        assert!(
            opaque > 100,
            "{integrator}: the cloud fills the view ({opaque})"
        );
    }
}

#[test]
fn noise_writes_a_vdb_that_openvdb_and_scenes_read() {
    let dir = tempfile::tempdir().unwrap();
    let mut transforms = Vec::new();
    let mut values = Vec::new();
    // The FFT synthesis, and the tiled one that builds the VDB's leaves brick by brick
    for synthesis in ["fft", "tiled"] {
        let base = [
            "noise",
            "--dims",
            "40,32,20",
            "--seed",
            "3",
            "--edge-fade",
            "0.2",
            "--synthesis",
            synthesis,
        ];
        for ext in ["npy", "vdb"] {
            let out = dir.path().join(format!("c.{ext}"));
            let mut args = base.to_vec();
            args.extend(["-o", out.to_str().unwrap()]);
            let o = voltrace(&args);
            assert!(o.status.success(), "{}", stderr(&o));
            assert!(stderr(&o).contains("non-zero"), "{}", stderr(&o));
        }
        let n = npy::read(&dir.path().join("c.npy")).unwrap();
        let vdb_path = dir.path().join("c.vdb");
        let f = VdbFile::open(&vdb_path).unwrap();
        assert_eq!(f.grid_names(), ["density"]);
        let g = f.read_grid("density").unwrap();
        assert_eq!(g.class(), Some("fog volume"));
        // Every non-zero voxel is active and holds the npy's value
        let active = n.data.iter().filter(|&&v| v != 0.0).count() as u64;
        assert!(active > 1000, "{synthesis}: {active}");
        assert_eq!(g.active_voxel_count(), active);
        for z in 0..20 {
            for y in 0..32 {
                for x in 0..40 {
                    let v = n.data[(z * 32 + y) * 40 + x];
                    assert_eq!(g.value([x as i32, y as i32, z as i32]), v);
                }
            }
        }
        // Voxel (0, 0, 0) is centred half a voxel inside the npy's default box corner
        let voxel = 1.0f64 / 40.0;
        let p = g.transform.world_from_index.translation.to_array();
        assert!(p.iter().all(|c| (c - 0.5 * voxel).abs() < 1e-7), "{p:?}");
        if let Some(out) = vdb_print(&vdb_path) {
            assert_eq!(field(&out, "Number of active voxels:"), active.to_string());
            assert_eq!(field(&out, "Type:"), "Tree_float_5_4_3");
            assert!(out.contains("density"), "{out}");
        }
        transforms.push(g.transform.world_from_index);
        values.push(n.data);
    }
    assert_eq!(transforms[0], transforms[1]);
    assert_ne!(values[0], values[1]);
    // Bad extensions are refused before anything is computed
    let o = voltrace(&["noise", "-o", dir.path().join("c.raw").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("must end in .npy, .vol or .vdb"),
        "{}",
        stderr(&o)
    );
}

const FIRE: &str = r#"
seed = 2
dt = 0.05
frames = 3

[grid]
bounds = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 1.0] }
dims = [16, 16, 8]

[[emitter]]
type = "sphere"
center = [0.0, 0.0, 0.3]
radius = 0.25
rate = 2000
lifetime = 1
size = 0.2
temperature = 1400
mass = 0.01
"#;

#[test]
fn particle_frames_as_vdb_hold_density_and_temperature() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fire.toml");
    std::fs::write(&file, FIRE).unwrap();
    let (vdb_dir, npy_dir) = (dir.path().join("vdb"), dir.path().join("npy"));
    for (format, out) in [("vdb", &vdb_dir), ("npy", &npy_dir)] {
        let o = voltrace(&[
            "particles",
            file.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--format",
            format,
            "-q",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let mut names: Vec<String> = std::fs::read_dir(&vdb_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["frame_0000.vdb", "frame_0001.vdb", "frame_0002.vdb"]
    );
    let path = vdb_dir.join("frame_0002.vdb");
    let f = VdbFile::open(&path).unwrap();
    assert_eq!(f.grid_names(), ["density", "temperature"]);
    let (d, t) = (
        f.read_grid("density").unwrap(),
        f.read_grid("temperature").unwrap(),
    );
    assert_eq!(
        t.background(),
        300.0,
        "empty voxels hold the ambient temperature"
    );
    assert_eq!(d.transform, t.transform);
    let dn = npy::read(&npy_dir.join("density_0002.npy")).unwrap();
    let tn = npy::read(&npy_dir.join("temperature_0002.npy")).unwrap();
    for z in 0..8 {
        for y in 0..16 {
            for x in 0..16 {
                let i = (z * 16 + y) * 16 + x;
                let ijk = [x as i32, y as i32, z as i32];
                assert_eq!(d.value(ijk), dn.data[i]);
                assert_eq!(t.value(ijk), tn.data[i]);
            }
        }
    }
    if let Some(out) = vdb_print(&path) {
        assert!(
            out.contains("density") && out.contains("temperature"),
            "{out}"
        );
    }
    // A scene reads the frame: density, and the temperature on its voxels
    let scene = dir.path().join("fire_scene.toml");
    std::fs::write(
        &scene,
        r#"
[render]
width = 16
height = 16
spp = 1
[camera]
position = [0.0, -4.0, 0.5]
look_at = [0.0, 0.0, 0.4]
[[medium]]
kappa = 5.0
albedo = 0.2
density = { type = "vdb", file = "vdb/frame_0002.vdb" }
temperature_grid = { type = "vdb", file = "vdb/frame_0002.vdb", grid = "temperature" }
"#,
    )
    .unwrap();
    let out = dir.path().join("fire.exr");
    let o = voltrace(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--no-png",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rgba = voltrace_image::read_exr_rgba(&out).unwrap().2;
    let red = rgba.chunks(4).map(|p| p[0]).fold(0.0f32, f32::max);
    assert!(red > 1e-3, "the fire glows ({red})");
}
