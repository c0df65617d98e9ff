//! End to end: `voltrace --threads N render` writes byte-identical files at 1 and 8
//! threads with the path tracer (the Monte Carlo integrator, whose EXR also carries the
//! variance layer), on a small scene of a noise cloud in height fog.

use std::path::Path;
use std::process::Command;

const SCENE: &str = r#"
[render]
seed = 11

[camera]
position = [0.5, -1.4, 0.4]
look_at = [0.5, 0.5, 0.3]
fov = 40.0

[background]
color = [0.02, 0.04, 0.08]

[[light]]
type = "directional"
direction = [-0.5, -0.4, 0.7]
irradiance = 6.0
color = [1.0, 0.9, 0.8]

[[light]]
type = "point"
position = [0.5, 0.5, 0.3]
intensity = 0.5

[[medium]]
kappa = 30.0
albedo = 0.9
phase = { type = "hg", g = 0.5 }
density = { type = "noise", dims = [24, 24, 12], beta = 3.0, seed = 5 }
bounds = { min = [0.0, 0.0, 0.0], max = [1.0, 1.0, 0.5] }

[[medium]]
kappa = 0.8
albedo = 0.95
density = { type = "height_fog", scale_height = 0.2 }
bounds = { min = [-1.0, -2.0, 0.0], max = [2.0, 2.0, 1.0] }
"#;

/// Renders `scene` with `threads` threads to `out` (.png and .exr), small.
fn render(scene: &Path, threads: &str, out: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(["--threads", threads, "render"])
        .arg(scene)
        .arg("-o")
        .arg(out)
        .args(["--integrator", "path", "--width", "24", "--height", "16"])
        .args(["--spp", "20", "-q"])
        .output()
        .expect("run voltrace");
    assert!(
        o.status.success(),
        "{threads} threads: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn path_tracer_files_are_byte_identical_at_1_and_8_threads() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let (one, eight) = (dir.path().join("one.png"), dir.path().join("eight.png"));
    render(&scene, "1", &one);
    render(&scene, "8", &eight);
    for ext in ["exr", "png"] {
        let a = std::fs::read(one.with_extension(ext)).unwrap();
        let b = std::fs::read(eight.with_extension(ext)).unwrap();
        assert!(a.len() > 100, "{ext} written");
        assert!(a == b, "{ext} files differ between 1 and 8 threads");
    }
    // Not vacuous: the cloud is in view, lit and noisy.
    let (w, h, rgba) = voltrace_image::read_exr_rgba(&one.with_extension("exr")).unwrap();
    assert_eq!((w, h), (24, 16));
    assert!(rgba.chunks(4).any(|p| p[0] > 0.05 && p[3] > 0.5));
}
