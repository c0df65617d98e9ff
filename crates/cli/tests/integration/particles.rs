//! `voltrace particles`: a tiny particle file to .npy frames, the example files, and
//! bad input.

use voltrace_core::grid::npy;

use crate::common;
use common::{stderr, voltrace};

const TINY: &str = r#"
seed = 5
dt = 0.05
frames = 4

[grid]
bounds = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 1.0] }
dims = [12, 10, 8]

[[emitter]]
type = "sphere"
center = [0.0, 0.0, 0.3]
radius = 0.2
rate = 400
lifetime = 1
size = 0.15
temperature = 1200
mass = 0.01

[forces]
buoyancy = 1.0
"#;

#[test]
fn writes_valid_npy_frames() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tiny.toml");
    std::fs::write(&file, TINY).unwrap();
    let out = dir.path().join("frames");
    let o = voltrace(&[
        "particles",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The summary: one line per frame, then the total.
    let log = stderr(&o);
    assert!(log.contains("4 frames of [12, 10, 8] voxels"), "{log}");
    for frame in 0..4 {
        let d = npy::read(&out.join(format!("density_{frame:04}.npy"))).unwrap();
        let t = npy::read(&out.join(format!("temperature_{frame:04}.npy"))).unwrap();
        assert_eq!((d.dims, t.dims), ([12, 10, 8], [12, 10, 8]));
        // Mass in the grid: 400 particles per second of mass 0.01, all inside.
        let voxel_volume = (2.0 / 12.0) * (2.0 / 10.0) * (1.0 / 8.0);
        let mass: f64 = d.data.iter().map(|&v| v as f64).sum::<f64>() * voxel_volume;
        let expected = 0.01 * (400.0f64 * 0.05 * frame as f64 - 0.5).max(0.0).ceil();
        assert!(
            (mass - expected).abs() <= 1e-6 * expected.max(1.0),
            "frame {frame}: mass {mass} vs {expected}"
        );
        // Hot where there is gas, ambient elsewhere.
        let hottest = t.data.iter().copied().fold(0.0f32, f32::max);
        assert!(
            if frame == 0 {
                hottest == 300.0
            } else {
                hottest > 1100.0
            },
            "{hottest}"
        );
        assert!(t.data.iter().all(|&v| (300.0..=1200.0).contains(&v)));
    }
    // Nothing else written (no temporary files left), nothing beyond the frames.
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 8);

    // A range, quietly.
    let out2 = dir.path().join("range");
    let o = voltrace(&[
        "particles",
        file.to_str().unwrap(),
        "-o",
        out2.to_str().unwrap(),
        "--frames",
        "2..=3",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "quiet: {}", stderr(&o));
    let mut names: Vec<String> = std::fs::read_dir(&out2)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "density_0002.npy",
            "density_0003.npy",
            "temperature_0002.npy",
            "temperature_0003.npy"
        ]
    );
    // The same frame as the full run, bit for bit.
    assert_eq!(
        std::fs::read(out2.join("density_0003.npy")).unwrap(),
        std::fs::read(out.join("density_0003.npy")).unwrap()
    );
}

#[test]
fn example_files_run() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["campfire", "dust"] {
        let out = dir.path().join(name);
        let o = voltrace(&[
            "particles",
            &format!("scenes/particles/{name}.toml"),
            "-o",
            out.to_str().unwrap(),
            "--frames",
            "24",
            "-q",
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let d = npy::read(&out.join("density_0024.npy")).unwrap();
        let peak = d.data.iter().copied().fold(0.0f32, f32::max);
        assert!(peak > 0.1, "{name}: peak density {peak}");
    }
}

#[test]
fn bad_file_is_reported_with_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(&file, TINY.replace("mass = 0.01", "mass = -0.01")).unwrap();
    let out = dir.path().join("frames");
    let o = voltrace(&[
        "particles",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("bad.toml:18: emitter[0].mass: -0.01: must be finite and >= 0"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written");
    let o = voltrace(&[
        "particles",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--frames",
        "5..2",
    ]);
    assert!(!o.status.success());
}
