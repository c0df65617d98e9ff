//! `voltrace render --frames`: camera keyframes make a numbered frame sequence; frames
//! already written are skipped (a rerun resumes), `--force` renders them again.

use crate::common;
use common::{repo, voltrace};

#[test]
fn frames_render_skip_and_resume() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fly.png");
    let out = out.to_str().unwrap();
    let args = |frames: &str, extra: &[&str]| {
        let mut a = vec![
            "render",
            "scenes/paper/flythrough.toml",
            "--width",
            "24",
            "--height",
            "16",
            "--spp",
            "1",
            "--frames",
        ];
        a.push(frames);
        a.extend_from_slice(&["-o", out]);
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |frames: &str, extra: &[&str]| {
        let a = args(frames, extra);
        let o = voltrace(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let frame = |n: usize, ext: &str| dir.path().join(format!("fly_{n:04}.{ext}"));
    let err = run("0..=2", &[]);
    assert!(err.contains("3 frames rendered, 0 already there"), "{err}");
    for n in 0..3 {
        assert!(frame(n, "png").exists() && frame(n, "exr").exists());
    }
    // The camera moves: frames differ.
    let f0 = std::fs::read(frame(0, "exr")).unwrap();
    let f2 = std::fs::read(frame(2, "exr")).unwrap();
    assert_ne!(f0, f2);
    // Frame 2 of the sequence (pass 1 built at frame 0 and kept) equals frame 2
    // rendered alone, bit for bit.
    run("2", &["--force"]);
    assert_eq!(f2, std::fs::read(frame(2, "exr")).unwrap());
    // A rerun over a longer range renders only what is missing.
    std::fs::remove_file(frame(1, "png")).unwrap();
    let err = run("0..4", &[]);
    assert!(err.contains("2 frames rendered, 2 already there"), "{err}");
    // The frame rendered again equals the first rendering, bit for bit.
    let again = std::fs::read(frame(1, "exr")).unwrap();
    let err = run("1", &["--force"]);
    assert!(err.contains("1 frames rendered, 0 already there"), "{err}");
    assert_eq!(again, std::fs::read(frame(1, "exr")).unwrap());
    assert_eq!(f0, std::fs::read(frame(0, "exr")).unwrap());
}

#[test]
fn bad_frame_ranges_and_keyframes_are_errors() {
    let o = voltrace(&["render", "scenes/paper/flythrough.toml", "--frames", "5..2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--frames 5..2: the range holds no frame"));
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("scenes/paper/flythrough.toml"))
        .unwrap()
        .replace("{ frame = 16,", "{ frame = -1,");
    let scene = dir.path().join("bad.toml");
    std::fs::write(&scene, text).unwrap();
    let o = voltrace(&["render", scene.to_str().unwrap(), "--frames", "0..2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("camera.keyframes[1].frame: -1: keyframes must be in increasing frame order"),
        "{err}"
    );
}

#[test]
fn frame_placeholders_animate_the_density() {
    // The dust trail with its particle frame following the render frame.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("scenes/dust/trail.toml"))
        .unwrap()
        .replace("frame = 60", "frame = {frame}")
        .replace("../particles/dust.toml", "../scenes/particles/dust.toml");
    let scene = repo().join(format!(
        "target/anim-{}.toml",
        dir.path().file_name().unwrap().to_string_lossy()
    ));
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("dust.png");
    let o = voltrace(&[
        "render",
        scene.to_str().unwrap(),
        "--width",
        "32",
        "--height",
        "16",
        "--spp",
        "1",
        "--frames",
        "20..=21",
        "-o",
        out.to_str().unwrap(),
    ]);
    std::fs::remove_file(&scene).ok();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = std::fs::read(dir.path().join("dust_0020.exr")).unwrap();
    let b = std::fs::read(dir.path().join("dust_0021.exr")).unwrap();
    assert_ne!(a, b, "the dust must move between frames");
}
