//! Signals sent to a real `voltrace render` child process: a first SIGINT or SIGTERM
//! writes the samples done and exits with status 130, a second exits at once, and
//! SIGKILL at any moment never leaves a broken file where a good one was.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A homogeneous cube lit by a sun, path traced at `spp` samples.
fn scene(dir: &Path, width: usize, spp: usize, integrator: &str) -> PathBuf {
    let path = dir.join("cube.toml");
    crate::common::cube_scene(&path, integrator, width, spp);
    path
}

fn start(scene: &Path, out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args([
            "render",
            scene.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .expect("start voltrace")
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status()
        .expect("run kill");
    assert!(status.success(), "kill -{name} failed");
}

/// Waits for the child at most `limit`, killing it if it is still running then.
fn wait(mut child: Child, limit: Duration) -> (Option<i32>, String, Duration) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (status.code(), err, start.elapsed());
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            panic!("voltrace did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn first_interrupt_writes_the_samples_done_and_exits_130() {
    for sig in ["INT", "TERM"] {
        let dir = tempfile::tempdir().unwrap();
        // Far more samples than can finish before the signal: 1600 spp in 16 passes, on
        // 96 x 96 pixels (at 48 x 48 a lightly loaded machine finished all 1600 in 2.5 s).
        let scene = scene(dir.path(), 96, 1600, "path");
        let out = dir.path().join("img.png");
        let child = start(&scene, &out);
        std::thread::sleep(Duration::from_millis(2500));
        signal(&child, sig);
        let (code, err, _) = wait(child, Duration::from_secs(120));
        assert_eq!(code, Some(130), "SIG{sig}: stderr: {err}");
        let done: usize = err
            .split("interrupted: wrote the ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("SIG{sig}: no sample count in {err}"));
        assert!(
            done < 1600 && done.is_multiple_of(100),
            "SIG{sig}: {done} samples"
        );
        // Both files are complete and readable; the image holds the samples done.
        let (w, h, rgba) = voltrace_image::read_exr_rgba(&out.with_extension("exr")).unwrap();
        assert_eq!((w, h), (96, 96));
        assert!(rgba.iter().all(|v| v.is_finite() && *v >= 0.0));
        let lit = rgba.chunks(4).filter(|p| p[0] > 0.0).count();
        if done > 0 {
            assert!(lit > 96 * 96 / 4, "SIG{sig}: only {lit} pixels lit");
        }
        let png = std::fs::read(out.with_extension("png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}

#[test]
fn second_interrupt_exits_at_once() {
    let dir = tempfile::tempdir().unwrap();
    // Rows of 400 pixels at 4096 samples each (the first of 16 passes of 65536 spp)
    // take seconds: the first interrupt alone would wait for the rows in progress, the
    // second must not.
    let scene = scene(dir.path(), 400, 65536, "path");
    let out = dir.path().join("img.png");
    std::fs::write(out.with_extension("png"), b"old image").unwrap();
    let child = start(&scene, &out);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "INT");
    std::thread::sleep(Duration::from_millis(100));
    signal(&child, "INT");
    let (code, err, took) = wait(child, Duration::from_secs(60));
    assert_eq!(code, Some(130), "stderr: {err}");
    assert!(
        took < Duration::from_secs(1),
        "took {took:?} after the signals"
    );
    // Whatever it had reached, the old file is intact or wholly replaced.
    let png = std::fs::read(out.with_extension("png")).unwrap();
    assert!(png == b"old image" || &png[1..4] == b"PNG");
}

#[test]
fn kill_at_any_moment_leaves_the_old_file_or_a_whole_new_one() {
    let dir = tempfile::tempdir().unwrap();
    // Single scattering of a 1000 x 1000 image: quick to render, slow enough to write
    // (about a tenth of the run) that some kills land during the writes.
    let scene = scene(dir.path(), 1000, 1, "single_scatter");
    let out = dir.path().join("img.png");
    // Time one whole run, then kill later and later runs around its end, when the
    // files are being written.
    let t0 = Instant::now();
    let (code, err, _) = wait(start(&scene, &out), Duration::from_secs(300));
    assert_eq!(code, Some(0), "{err}");
    let whole = t0.elapsed().as_millis() as u64;
    let (mut old, mut new, mut mismatched) = (0, 0, 0);
    for step in 0..10u64 {
        let delay_ms = whole * (75 + 5 * step) / 100;
        for ext in ["png", "exr"] {
            std::fs::write(out.with_extension(ext), b"old image").unwrap();
        }
        let mut child = start(&scene, &out);
        std::thread::sleep(Duration::from_millis(delay_ms));
        child.kill().unwrap(); // SIGKILL: no handler runs
        child.wait().unwrap();
        let olds = ["png", "exr"]
            .iter()
            .filter(|ext| std::fs::read(out.with_extension(ext)).unwrap() == b"old image")
            .count();
        if olds == 1 {
            mismatched += 1;
        }
        for ext in ["png", "exr"] {
            let path = out.with_extension(ext);
            let bytes = std::fs::read(&path).unwrap();
            if bytes == b"old image" {
                old += 1;
                continue;
            }
            new += 1;
            match ext {
                "png" => {
                    assert_eq!(&bytes[1..4], b"PNG", "after {delay_ms} ms");
                    // A whole PNG ends with its IEND chunk.
                    assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
                }
                _ => {
                    let (w, h, _) = voltrace_image::read_exr_rgba(&path)
                        .unwrap_or_else(|e| panic!("after {delay_ms} ms: {e}"));
                    assert_eq!((w, h), (1000, 1000));
                }
            }
        }
    }
    // Temporary files of the killed runs (named `.img.png.<pid>.<random>.tmp`, or the
    // library writer's `..img.exr.<pid>.<random>.tmp.<random>.tmp`) are removed by the
    // next run writing the same outputs, their processes being gone.
    let temporaries = || {
        std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                name.to_string_lossy().contains(".tmp")
            })
            .count()
    };
    let leftovers = temporaries();
    eprintln!(
        "kills over a {whole} ms run: {old} files left old, {new} wholly new ({mismatched} of 10 runs left one old and one new), {leftovers} temporary files left"
    );
    let (code, err, _) = wait(start(&scene, &out), Duration::from_secs(300));
    assert_eq!(code, Some(0), "{err}");
    if Path::new("/proc/self").exists() {
        assert_eq!(
            temporaries(),
            0,
            "a complete run removes the killed runs' temporaries"
        );
    }
}
