//! End to end: the `voltrace` binary on the repository's scenes and on bad input.

use crate::common;
use common::{repo, stderr, voltrace};

#[test]
fn renders_every_scene_small_to_png_and_exr() {
    let dir = tempfile::tempdir().unwrap();
    let mut scenes = vec![
        "scenes/demo.toml",
        "scenes/paper/fig1.toml",
        "scenes/paper/fig2.toml",
        "scenes/paper/fig3.toml",
        "scenes/fog/valley.toml",
        "scenes/fire/campfire.toml",
        "scenes/clouds/detail.toml",
        "scenes/clouds/focus.toml",
        "scenes/clouds/frontlit_cumulus.toml",
        "scenes/fire/comet.toml",
    ];
    // The benchmark scene reads ../shared/bench (present in CI and in the workspace).
    let bench_npy = repo().join("../shared/bench/bench_cloud_128x128x64.npy");
    if bench_npy.exists() {
        scenes.push("scenes/bench/bench_ss.toml");
    }
    // The OpenVDB dragon reads ../shared/data/vdb/dragon.vdb.
    if repo().join("../shared/data/vdb/dragon.vdb").exists() {
        scenes.push("scenes/vdb/dragon.toml");
    }
    for scene in scenes {
        let out = dir.path().join("img.png");
        let o = voltrace(&[
            "render",
            scene,
            "-o",
            out.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "24",
            "--spp",
            "1",
            "-q",
        ]);
        assert!(o.status.success(), "{scene}: {}", stderr(&o));
        assert!(
            std::fs::metadata(&out).unwrap().len() > 100,
            "{scene}: PNG written"
        );
        let (w, h, rgba) = voltrace_image::read_exr_rgba(&out.with_extension("exr")).unwrap();
        assert_eq!((w, h), (32, 24));
        assert!(
            rgba.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{scene}: finite, non-negative"
        );
        let alpha_max = rgba.chunks(4).map(|p| p[3]).fold(0.0f32, f32::max);
        assert!(
            alpha_max > 0.5 && alpha_max <= 1.0,
            "{scene}: the cloud is in view (alpha max {alpha_max})"
        );
    }
}

#[test]
fn thread_count_does_not_change_the_image() {
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: &str, name: &str| {
        let out = dir.path().join(name);
        let o = voltrace(&[
            "--threads",
            threads,
            "render",
            "scenes/paper/fig1.toml",
            "-o",
            out.to_str().unwrap(),
            "--width",
            "48",
            "--height",
            "48",
            "--spp",
            "4",
            "-q",
            "--no-png",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        voltrace_image::read_exr_rgba(&out.with_extension("exr"))
            .unwrap()
            .2
    };
    assert!(run("1", "a.exr") == run("2", "b.exr"));
}

#[test]
fn bad_scene_fails_cleanly_and_keeps_the_old_image() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [0, 0, 1]\nlook_at = [0, 1, 1]\nzoom = 2\n",
    )
    .unwrap();
    let out = dir.path().join("keep.png");
    std::fs::write(&out, b"the previous good image").unwrap();
    let o = voltrace(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("bad.toml:4: camera.zoom: unknown field `zoom`"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(std::fs::read(&out).unwrap(), b"the previous good image");
    assert!(!out.with_extension("exr").exists());
    // Nothing else (no temporary files) was left in the folder.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn bad_overrides_and_missing_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let o = voltrace(&[
        "render",
        "scenes/demo.toml",
        "-o",
        out.to_str().unwrap(),
        "--width",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("render.width: 0 pixels"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&["render", "no/such/scene.toml", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("no/such/scene.toml: cannot read scene file"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let o = voltrace(&[
        "noise",
        "--dims",
        "100000,100000,100000",
        "-o",
        dir.path().join("n.npy").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("exceed the limit"), "{}", stderr(&o));
}

#[test]
fn noise_command_writes_a_reproducible_npy() {
    let dir = tempfile::tempdir().unwrap();
    let gen = |name: &str, seed: &str| {
        let p = dir.path().join(name);
        let o = voltrace(&[
            "noise",
            "--dims",
            "16,12,8",
            "--beta",
            "2.5",
            "--seed",
            seed,
            "-o",
            p.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read(p).unwrap()
    };
    let (a, b, c) = (gen("a.npy", "3"), gen("b.npy", "3"), gen("c.npy", "4"));
    assert_eq!(a, b);
    assert_ne!(a, c);
    let g = voltrace_core::grid::npy::read(&dir.path().join("a.npy")).unwrap();
    assert_eq!(g.dims, [16, 12, 8]);
}

#[test]
fn path_integrator_writes_a_variance_layer() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.exr");
    let o = voltrace(&[
        "render",
        "scenes/paper/fig1.toml",
        "-o",
        out.to_str().unwrap(),
        "--integrator",
        "path",
        "--width",
        "16",
        "--height",
        "16",
        "--spp",
        "16",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, h, var) = voltrace_image::read_exr_channel(&out, "variance.R").unwrap();
    assert_eq!((w, h), (16, 16));
    assert!(var.iter().all(|v| v.is_finite() && *v >= 0.0) && var.iter().any(|v| *v > 0.0));
    let o = voltrace(&[
        "render",
        "scenes/paper/fig1.toml",
        "-o",
        out.to_str().unwrap(),
        "--integrator",
        "p2",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("render.integrator: unknown integrator \"p2\""),
        "{}",
        stderr(&o)
    );
}

#[test]
fn preview_and_denoise_flags() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("cube.toml");
    common::cube_scene(&scene, "path", 16, 8);
    let out = dir.path().join("p.png");
    let (s, o) = (scene.to_str().unwrap(), out.to_str().unwrap());
    // --preview: half the width and height, a quarter of the samples
    let r = voltrace(&["render", s, "-o", o, "--preview"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(stderr(&r).contains("path 8x8 at 2 spp"), "{}", stderr(&r));
    // Another integrator without --spp takes its own: 4 for single_scatter
    let r = voltrace(&["render", s, "-o", o, "--integrator", "single_scatter"]);
    assert!(
        stderr(&r).contains("single_scatter 16x16 at 4 spp"),
        "{}",
        stderr(&r)
    );
    // --denoise without the feature is an error saying how to build it; nothing written
    let dn = dir.path().join("d.png");
    let r = voltrace(&["render", s, "-o", dn.to_str().unwrap(), "--denoise"]);
    if cfg!(feature = "denoise") {
        assert!(r.status.success(), "{}", stderr(&r));
    } else {
        assert_eq!(r.status.code(), Some(1));
        assert!(stderr(&r).contains("--features denoise"), "{}", stderr(&r));
        assert!(!dn.exists());
    }
    // Only path renders are denoised
    let r = voltrace(&["render", s, "-o", o, "--integrator", "p1", "--denoise"]);
    assert!(!r.status.success());
    // Frames are denoised one by one
    let seq = dir.path().join("seq.png");
    let r = voltrace(&[
        "render",
        s,
        "-o",
        seq.to_str().unwrap(),
        "--frames",
        "0..2",
        "--denoise",
    ]);
    let first = dir.path().join("seq_0000.exr");
    if cfg!(feature = "denoise") {
        assert!(r.status.success(), "{}", stderr(&r));
        assert!(first.exists() && dir.path().join("seq_0001.png").exists());
    } else {
        assert_eq!(r.status.code(), Some(1));
        assert!(stderr(&r).contains("--features denoise"), "{}", stderr(&r));
        assert!(!first.exists());
    }
}

#[test]
fn bench_finds_its_scene_from_any_folder() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_voltrace"))
            .args(args)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = run(&["bench", "--size", "8", "--repeat", "1"]);
    if repo()
        .join("../shared/bench/bench_cloud_128x128x64.npy")
        .exists()
    {
        assert!(o.status.success(), "{}", stderr(&o));
    } else {
        // The scene is found; the error is the density's, naming where it comes from
        let e = stderr(&o);
        assert!(
            e.contains("bench_ss.toml") && e.contains("make_bench_cloud.py"),
            "{e}"
        );
    }
    let o = run(&["bench", "--scene", "missing.toml"]);
    assert!(
        stderr(&o).contains("--scene missing.toml: no such scene file"),
        "{}",
        stderr(&o)
    );
}
