//! Issue 20, the command line: a bad-input corpus, one test per class, each case a row
//! of a table. Whatever the input, `voltrace` exits with a clear error (status 1, or 2
//! for a bad flag or variable) naming the flag, key or file, never panics (101) or
//! aborts on an allocation (134), never hangs, never replaces a good output with a
//! worse one and never leaves temporary files.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A homogeneous cube lit by a sun: a tiny image unless the flags say otherwise.
fn scene(dir: &Path, integrator: &str, size: usize, spp: usize) -> PathBuf {
    let path = dir.join("ok.toml");
    crate::common::cube_scene(&path, integrator, size, spp);
    path
}

/// Runs `voltrace ARGS` in `dir` with the variables `env`, at most 60 s.
fn run_in(dir: &Path, env: &[(&str, &str)], args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_voltrace"));
    c.args(args)
        .current_dir(dir)
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null());
    for (k, v) in env {
        c.env(k, v);
    }
    let child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_output(child, Duration::from_secs(60), &format!("{args:?}"))
}

/// Waits for `child` at most `limit` (then kills it and fails: a hang).
fn wait_output(mut child: Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            child.kill().unwrap();
            panic!("{what}: did not exit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Files in `dir` (recursively) with `.tmp` in their names.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(temporaries(&p));
        } else if e.file_name().to_string_lossy().contains(".tmp") {
            out.push(p);
        }
    }
    out
}

/// Asserts a refused run: status `code`, every `expect` in its one-line error, no
/// panic or abort, no temporary file left, and the error names no temporary file.
fn assert_refused(dir: &Path, case: &str, o: &Output, code: i32, expect: &[&str]) {
    let e = err(o);
    assert_eq!(o.status.code(), Some(code), "{case}: stderr: {e}");
    for x in expect {
        assert!(e.contains(x), "{case}: {x:?} not in: {e}");
    }
    assert!(
        !e.contains("panicked") && !e.contains(".tmp"),
        "{case}: {e}"
    );
    assert_eq!(
        e.lines().filter(|l| l.starts_with("error")).count(),
        1,
        "{case}: one error line: {e}"
    );
    assert!(
        temporaries(dir).is_empty(),
        "{case}: {:?}",
        temporaries(dir)
    );
}

/// A PNG frame of `w` x `h` pixels.
fn png(path: &Path, w: u32, h: u32) {
    image::RgbImage::from_pixel(w, h, image::Rgb([90, 120, 200]))
        .save(path)
        .unwrap();
}

/// A row: the environment, the arguments, what the error must say.
type BudgetCase<'a> = (&'a [(&'a str, &'a str)], &'a [&'a str], &'a [&'a str]);

/// Case 1 and 2 (budget): sizes that overflow or exceed the memory budget are errors
/// before anything is allocated, naming the key or flag and the bytes.
#[test]
fn sizes_beyond_the_memory_budget_are_errors_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d, "single_scatter", 4, 1);
    png(&d.join("f_1.png"), 4, 4);
    let terrain = std::fs::read_to_string(d.join("ok.toml")).unwrap()
        + "\n[[surface]]\ntype = \"terrain\"\nsize = 8193\n";
    std::fs::write(d.join("terrain.toml"), terrain).unwrap();
    let paper =
        std::fs::read_to_string(crate::common::repo().join("scenes/cumulus/paper.toml")).unwrap();
    let dims = paper.lines().find(|l| l.starts_with("dims = ")).unwrap();
    std::fs::write(
        d.join("sim.toml"),
        paper.replace(dims, "dims = [256, 256, 256]"),
    )
    .unwrap();
    let max = "18446744073709551615";
    let gib = "1073741824";
    #[rustfmt::skip]
    let cases: &[BudgetCase] = &[
        (&[("VOLTRACE_MAX_SPP", max)],
         &["render", "ok.toml", "-o", "a.png", "--spp", max],
         &["render.spp (--spp)", "18446744073709551615 bytes", "VOLTRACE_MAX_MEMORY"]),
        (&[("VOLTRACE_MAX_SPP", max)],
         &["render", "ok.toml", "-o", "a.png", "--spp", "4611686018427387904", "--width", "1", "--height", "1"],
         &["render.spp (--spp)", "bytes"]),
        // Without the raised limit the samples per pixel are refused by the limit
        (&[],
         &["render", "ok.toml", "-o", "a.png", "--spp", "4611686018427387904", "--width", "1", "--height", "1"],
         &["render.spp", "VOLTRACE_MAX_SPP"]),
        (&[("VOLTRACE_MAX_PIXELS", "10000000000"), ("VOLTRACE_MAX_MEMORY", gib)],
         &["render", "ok.toml", "-o", "a.png", "--width", "32768", "--height", "32768"],
         &["render.width x render.height", "32768 x 32768", "137438953472 bytes"]),
        (&[("VOLTRACE_MAX_MEMORY", gib)],
         &["animate", "f_1.png", "-o", "l.gif", "--width", "100000"],
         &["f_1.png", "--width 100000", "bytes", "memory budget"]),
        (&[],
         &["animate", "f_1.png", "-o", "l.gif", "--width", "0"],
         &["--width 0"]),
        (&[("VOLTRACE_MAX_MEMORY", gib)],
         &["noise", "--dims", "1024,1024,1024", "-o", "n.npy"],
         &["--dims 1024,1024,1024", "17179869184 bytes"]),
        (&[],
         &["noise", "--dims", "4096,4096,4096", "-o", "n.npy"],
         &["--dims 4096,4096,4096", "exceed the limit", "VOLTRACE_MAX_VOXELS"]),
        // The tiled synthesis holds the cloud's bricks: refused once they pass the budget
        (&[("VOLTRACE_MAX_MEMORY", "1000000")],
         &["noise", "--dims", "256,256,256", "--synthesis", "tiled", "-o", "n.vdb"],
         &["dims: [256, 256, 256]: the cloud holds more than", "non-empty 8^3 bricks", "memory budget"]),
        (&[("VOLTRACE_MAX_MEMORY", gib)],
         &["terrain", "--size", "8193", "-o", "n.npy"],
         &["--size 8193: a terrain of 8193 x 8193 samples", "bytes", "memory budget"]),
        (&[("VOLTRACE_MAX_MEMORY", gib)],
         &["render", "terrain.toml", "-o", "a.png"],
         &["terrain.toml:", "surface[0].size: a terrain of 8193 x 8193 samples with its mesh and BVH", "bytes"]),
        (&[("VOLTRACE_MAX_MEMORY", gib)],
         &["simulate", "sim.toml", "-o", "out"],
         &["sim.toml:", "grid.dims: 16777216 cells", "bytes", "memory budget"]),
    ];
    for (env, args, expect) in cases {
        let o = run_in(d, env, args);
        assert_refused(d, &format!("{env:?} {args:?}"), &o, 1, expect);
        for f in ["a.png", "a.exr", "l.gif", "n.npy", "n.vdb", "out"] {
            assert!(!d.join(f).exists(), "{args:?}: {f} written");
        }
    }
}

/// The hangs (bounded work): `path` through an optical depth of 1e8 (the majorant walk
/// stood still, its steps below the ulp of the ray parameter) and from inside a
/// conservative medium of optical depth 1e4 (a path of 1e8 events) finish, and say
/// what their caps cut.
#[test]
fn paths_through_extreme_optical_depths_finish_and_say_what_was_cut() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = std::fs::read_to_string(scene(d, "path", 4, 1)).unwrap();
    let cases = [
        (
            base.replace("kappa = 6.0", "kappa = 1e8")
                .replace("albedo = 0.9", "albedo = 0.999")
                .replace(
                    r#"density = { type = "constant", value = 1.0 }"#,
                    r#"density = { type = "noise", dims = [16, 16, 16], seed = 3 }"#,
                ),
            "majorant steps",
        ),
        (
            base.replace("kappa = 6.0", "kappa = 1e4")
                .replace("albedo = 0.9", "albedo = 1.0")
                .replace("position = [0.5, -2.0, 0.5]", "position = [0.5, 0.4, 0.5]"),
            "paths stopped at 65536 scattering events; set render.max_depth",
        ),
    ];
    for (text, expect) in cases {
        assert_ne!(text, base);
        std::fs::write(d.join("deep.toml"), &text).unwrap();
        let o = run_in(d, &[], &["render", "deep.toml", "-o", "deep.png"]);
        assert!(o.status.success(), "{text}\n{}", err(&o));
        assert!(err(&o).contains(expect), "{text}\n{}", err(&o));
        assert!(d.join("deep.png").exists());
    }
}

/// Case 3, 8, 9 (output validation, messages): outputs checked before any work. The
/// scene would take minutes (256 x 256 pixels at 65536 spp): a refusal is quick.
#[test]
fn outputs_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d, "path", 256, 65536);
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("a.exr"), b"not an image").unwrap();
    std::fs::write(d.join("file"), b"a file").unwrap();
    png(&d.join("f_1.png"), 4, 4);
    std::fs::write(d.join("p.toml"), "frames = 1\n").unwrap();
    #[rustfmt::skip]
    let cases: &[(&[&str], &[&str])] = &[
        (&["render", "ok.toml", "-o", "nodir/a.png"], &["-o nodir/a.png", "the folder nodir does not exist"]),
        (&["render", "ok.toml", "-o", "sub/"], &["-o sub/", "names a folder"]),
        (&["render", "ok.toml", "-o", "sub"], &["-o sub", "names a folder"]),
        (&["render", "ok.toml", "-o", "."], &["-o .", "names a folder"]),
        (&["render", "ok.toml", "-o", "a.jpg"], &["-o a.jpg", "unknown extension", ".png or .exr, or have no extension"]),
        (&["render", "ok.toml", "-o", "ok.toml"], &["-o ok.toml", "unknown extension"]),
        (&["render", "ok.toml", "-o", "a.png", "--no-png", "--no-exr"], &["--no-png", "--no-exr", "nothing would be written"]),
        (&["render", "ok.toml", "-o", "nodir/a.png", "--frames", "0..2", "--no-png", "--no-exr"], &["nothing would be written"]),
        (&["render", "ok.toml", "-o", "sub/", "--frames", "0..2"], &["-o sub/", "names a folder"]),
        (&["compare", "a.exr", "a.exr", "-o", "a.exr"], &["-o a.exr", "would overwrite the input a.exr"]),
        (&["compare", "a.exr", "a.exr", "-o", "ok.toml"], &["-o ok.toml", "unknown extension"]),
        (&["compare", "a.exr", "a.exr", "-o", "nodir/e.png"], &["-o nodir/e.png", "does not exist"]),
        (&["compare", "f_1.png", "a.exr"], &["f_1.png is not an OpenEXR file"]),
        (&["compare", "ok.toml", "a.exr"], &["ok.toml is not an OpenEXR file"]),
        (&["compare", "a.exr", "a.exr", "--scale", "nan"], &["--scale NaN"]),
        (&["compare", "a.exr", "a.exr", "--scale", "inf"], &["--scale inf"]),
        (&["compare", "a.exr", "a.exr", "--scale", "0"], &["--scale 0"]),
        (&["animate", "f_1.png", "-o", "f_1.png"], &["-o f_1.png", "would overwrite the input"]),
        (&["animate", "f_1.png", "-o", "x.avi"], &["-o x.avi", ".gif or .mp4"]),
        (&["animate", "f_1.png", "-o", "sub/"], &["-o sub/", "names a folder"]),
        (&["noise", "--dims", "4,4,4", "-o", "nodir/a.npy"], &["-o nodir/a.npy", "the folder nodir does not exist"]),
        (&["noise", "--dims", "4,4,4", "-o", "a.txt"], &["-o a.txt", ".npy, .vol or .vdb"]),
        (&["terrain", "--size", "9", "-o", "nodir/t.obj"], &["-o nodir/t.obj", "does not exist"]),
        (&["terrain", "--size", "9", "-o", "sub"], &["-o sub", "names a folder"]),
        (&["simulate", "p.toml", "-o", "file"], &["-o file", "is a file"]),
        (&["simulate", "p.toml", "-o", "p.toml"], &["-o p.toml", "is the input"]),
        (&["particles", "p.toml", "-o", "file"], &["-o file", "is a file"]),
    ];
    for (args, expect) in cases {
        let t = Instant::now();
        let o = run_in(d, &[], args);
        assert_refused(d, &format!("{args:?}"), &o, 1, expect);
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "{args:?}: {:?}",
            t.elapsed()
        );
    }
    assert_eq!(std::fs::read(d.join("a.exr")).unwrap(), b"not an image");
    assert_eq!(std::fs::read(d.join("file")).unwrap(), b"a file");
    assert!(!d.join("nodir").exists() && !d.join("sub.png").exists());
    // simulate -o FILE: one message, not "File exists (os error 17)" twice
    let o = run_in(d, &[], &["simulate", "p.toml", "-o", "file"]);
    assert!(!err(&o).contains("os error 17"), "{}", err(&o));
    // noise -o nodir/a.npy: the path given, once, and no temporary path
    let o = run_in(d, &[], &["noise", "--dims", "4,4,4", "-o", "nodir/a.npy"]);
    assert_eq!(err(&o).matches("nodir/a.npy").count(), 1, "{}", err(&o));
}

/// Case 7 (thread bound) and 10 (messages): `--threads` beyond 4 x the cores (at most
/// 1024) and malformed `VOLTRACE_MAX_*` variables are refused at the start, status 2.
#[test]
fn thread_counts_and_limit_variables_are_checked_at_the_start() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d, "single_scatter", 4, 1);
    for n in ["0", "10000", "1025"] {
        let o = run_in(
            d,
            &[],
            &["--threads", n, "render", "ok.toml", "-o", "a.png"],
        );
        assert_refused(d, n, &o, 2, &["--threads"]);
    }
    let o = run_in(
        d,
        &[],
        &["--threads", "2", "render", "ok.toml", "-o", "a.png"],
    );
    assert!(o.status.success(), "{}", err(&o));
    for var in [
        "VOLTRACE_MAX_VOXELS",
        "VOLTRACE_MAX_PIXELS",
        "VOLTRACE_MAX_SPP",
        "VOLTRACE_MAX_DEPTH",
        "VOLTRACE_MAX_SPECULAR_DEPTH",
        "VOLTRACE_MAX_PARTICLES",
        "VOLTRACE_MAX_MEMORY",
    ] {
        for text in ["lots", "-1", "1e9", ""] {
            // The check runs whatever the command, even one that uses no limit
            for args in [
                &["render", "ok.toml", "-o", "b.png"][..],
                &["terrain", "--size", "5", "-o", "t.obj"][..],
            ] {
                let o = run_in(d, &[(var, text)], args);
                assert_refused(d, &format!("{var}={text:?}"), &o, 2, &[var]);
            }
        }
    }
    assert!(!d.join("b.png").exists() && !d.join("t.obj").exists());
}

/// Sends the signal `name` to `child`.
fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([format!("-{name}"), child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Starts `voltrace ARGS` in `dir`.
fn start(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Case 4 (partial images): an interrupted render beside a complete image keeps it and
/// writes OUT.partial.png / .exr.
#[test]
fn an_interrupted_render_never_replaces_a_complete_image() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d, "path", 96, 1600);
    let o = run_in(
        d,
        &[],
        &["render", "ok.toml", "-o", "img.png", "--spp", "1", "-q"],
    );
    assert!(o.status.success(), "{}", err(&o));
    let before = [
        std::fs::read(d.join("img.png")).unwrap(),
        std::fs::read(d.join("img.exr")).unwrap(),
    ];
    let child = start(d, &["render", "ok.toml", "-o", "img.png"]);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "INT");
    let o = wait_output(child, Duration::from_secs(120), "interrupted render");
    let e = err(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(
        e.contains("img.partial.png") && e.contains("img.partial.exr") && e.contains("kept"),
        "{e}"
    );
    assert_eq!(std::fs::read(d.join("img.png")).unwrap(), before[0]);
    assert_eq!(std::fs::read(d.join("img.exr")).unwrap(), before[1]);
    let (w, h, _) = voltrace_image::read_exr_rgba(&d.join("img.partial.exr")).unwrap();
    assert_eq!((w, h), (96, 96));
    assert_eq!(
        &std::fs::read(d.join("img.partial.png")).unwrap()[1..4],
        b"PNG"
    );
    assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));
}

/// Case 5 and 11 (temp files): temporary names carry the pid; a run removes those of
/// dead processes for its outputs, and keeps live ones and other files.
#[test]
fn stale_temporary_files_of_dead_runs_are_removed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    scene(d, "single_scatter", 4, 1);
    png(&d.join("f_1.png"), 4, 4);
    // A pid above the kernel's largest (2^22) is never alive
    let dead = "99999999";
    let live = std::process::id().to_string();
    let names = [
        (format!(".img.png.{dead}.a1b2.tmp"), true),
        (format!("..img.exr.{dead}.a1b2.tmp.Xy12Zq.tmp"), true),
        (format!(".img.partial.exr.{dead}.a1b2.tmp"), true),
        (format!(".l.gif.{dead}.a1b2.tmp"), true),
        (format!(".img.png.{live}.a1b2.tmp"), false),
        (format!(".other.png.{dead}.a1b2.tmp"), false),
        (".img.png.Xy12Zq.tmp".to_string(), false),
    ];
    for (n, _) in &names {
        std::fs::write(d.join(n), b"x").unwrap();
    }
    let o = run_in(d, &[], &["render", "ok.toml", "-o", "img.png", "-q"]);
    assert!(o.status.success(), "{}", err(&o));
    let o = run_in(d, &[], &["animate", "f_1.png", "-o", "l.gif"]);
    assert!(o.status.success(), "{}", err(&o));
    if Path::new("/proc/self").exists() {
        for (n, removed) in &names {
            assert_eq!(!d.join(n).exists(), *removed, "{n}");
        }
    }
}

/// Case 6 (bounded work, temp files): `voltrace particles` stops between frames on
/// Ctrl-C, says what it wrote, exits 130, and leaves whole frames and no temporaries.
#[test]
fn particles_stops_on_interrupt_with_whole_frames() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("p.toml"),
        r#"
seed = 5
dt = 0.05
frames = 100000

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
"#,
    )
    .unwrap();
    let child = start(d, &["particles", "p.toml", "-o", "out", "-q"]);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "INT");
    let o = wait_output(child, Duration::from_secs(60), "particles");
    let e = err(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(
        e.contains("interrupted") && e.contains("frames written"),
        "{e}"
    );
    assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));
    let out = d.join("out");
    let count = |p: &str| {
        std::fs::read_dir(&out)
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(p)
            })
            .count()
    };
    assert!(count("density_") > 0, "{e}");
    assert_eq!(count("density_"), count("temperature_"), "pairs: {e}");
}

/// Case 11 (temp files): Ctrl-C during `voltrace animate` leaves no GIF and no
/// temporary file.
#[test]
fn animate_interrupted_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for n in 0..400 {
        png(&d.join(format!("f_{n}.png")), 16, 16);
    }
    // Scaled to 1024 wide at the slowest quantisation: seconds of work
    let child = start(
        d,
        &[
            "animate",
            "f_*.png",
            "-o",
            "l.gif",
            "--width",
            "1024",
            "--quality",
            "1",
        ],
    );
    std::thread::sleep(Duration::from_millis(1000));
    signal(&child, "INT");
    let o = wait_output(child, Duration::from_secs(60), "animate");
    let e = err(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.contains("interrupted"), "{e}");
    assert!(!d.join("l.gif").exists());
    assert!(temporaries(d).is_empty(), "{:?}", temporaries(d));
}
