//! `voltrace simulate`: a tiny set-up to .npy (and .vdb) frames in a temporary folder,
//! a rerun that resumes, bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use voltrace_core::grid::npy;

fn voltrace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run voltrace")
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const TINY: &str = r#"
[grid]
dims = [8, 6, 10]
cell_size = 100.0

[time]
dt = 4.0
steps = 24

[atmosphere]
theta = [[0.0, 300.0], [300.0, 299.7], [1000.0, 302.0]]
humidity = [[0.0, 0.97], [1000.0, 0.5]]
seed = 2

[heat_source]
type = "hot_spot"
rate = 0.5
radius = 200.0

[output]
frame_every = 3
checkpoint_every = 6
"#;

#[test]
fn writes_frames_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("tiny.toml");
    std::fs::write(&file, TINY).unwrap();
    let out = dir.path().join("frames");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());

    // 24 steps, a frame every 3: frames 0..=8
    let r = voltrace(&["simulate", f, "-o", o, "--vdb"]);
    assert!(r.status.success(), "{}", stderr(&r));
    let log = stderr(&r);
    assert!(log.contains("24 steps (0 to 24) of 8x6x10 cells"), "{log}");
    assert!(log.contains("frames 0..=8 written (9)"), "{log}");
    assert!(log.contains("CG iterations a step"), "{log}");
    for frame in 0..9 {
        let g = npy::read(&out.join(format!("ql_{frame:04}.npy"))).unwrap();
        assert_eq!(g.dims, [8, 6, 10]);
        assert!(g.data.iter().all(|v| v.is_finite() && *v >= 0.0));
        // No cloud in the initial state (humidity below 1)
        if frame == 0 {
            assert!(g.data.iter().all(|&v| v == 0.0));
        }
        assert!(out.join(format!("ql_{frame:04}.vdb")).exists());
    }
    assert!(!out.join("ql_0009.npy").exists());
    assert!(out.join("checkpoint.bin").exists());
    // The VDB holds the same cloud water
    let last = npy::read(&out.join("ql_0008.npy")).unwrap();
    let vdb = voltrace_vdb::read(out.join("ql_0008.vdb"), "density").unwrap();
    let cloudy = last.data.iter().filter(|&&v| v > 0.0).count() as u64;
    assert_eq!(vdb.active_voxel_count(), cloudy);
    assert!(cloudy > 0, "no cloud formed");

    // Rerun to 30 steps: resumes at 24, writes frames 9 and 10
    let before = std::fs::read(out.join("ql_0008.npy")).unwrap();
    let r = voltrace(&["simulate", f, "-o", o, "--steps", "30", "--log"]);
    assert!(r.status.success(), "{}", stderr(&r));
    let log = stderr(&r);
    assert!(
        log.contains("resuming from the checkpoint at step 24"),
        "{log}"
    );
    assert!(log.contains("6 steps (24 to 30)"), "{log}");
    assert!(log.contains(" frame    t (s)"), "{log}");
    assert!(out.join("ql_0010.npy").exists());
    assert_eq!(std::fs::read(out.join("ql_0008.npy")).unwrap(), before);

    // ... which equals a straight run to 30
    let straight = dir.path().join("straight");
    let s = straight.to_str().unwrap();
    let r = voltrace(&["simulate", f, "-o", s, "--steps", "30", "-q"]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(stderr(&r).is_empty(), "{}", stderr(&r));
    for frame in 0..11 {
        let name = format!("ql_{frame:04}.npy");
        assert_eq!(
            std::fs::read(out.join(&name)).unwrap(),
            std::fs::read(straight.join(&name)).unwrap(),
            "{name}"
        );
    }

    // --resume without a checkpoint is an error; --fresh starts over
    let empty = dir.path().join("empty");
    let r = voltrace(&["simulate", f, "-o", empty.to_str().unwrap(), "--resume"]);
    assert!(!r.status.success());
    assert!(
        stderr(&r).contains("no checkpoint to resume from"),
        "{}",
        stderr(&r)
    );
    let r = voltrace(&["simulate", f, "-o", o, "--fresh", "--steps", "3", "-q"]);
    assert!(r.status.success(), "{}", stderr(&r));
}

#[test]
fn bad_set_ups_are_errors_with_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.toml");
    std::fs::write(
        &file,
        TINY.replace("radius = 200.0", "radius = 200.0\nradious = 3"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let r = voltrace(&[
        "simulate",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!r.status.success());
    let e = stderr(&r);
    assert!(
        e.contains("bad.toml:19: heat_source.radious: unknown field `radious`"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written for a bad file");

    // The paper's scheme past its stability limit: a clear error, not a blow-up
    std::fs::write(
        &file,
        TINY.replace("dt = 4.0", "dt = 60.0")
            .replace("[output]", "[numerics]\nadvection = \"upwind\"\n\n[output]"),
    )
    .unwrap();
    let r = voltrace(&[
        "simulate",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(!r.status.success());
    let e = stderr(&r);
    assert!(
        e.contains("upwind advection is unstable: dt = 60 s exceeds the CFL limit"),
        "{e}"
    );
}
