//! `voltrace render --tile I/N` and `--window`: tiles rendered on their own and stacked
//! equal the whole frame bit for bit (per-pixel random streams depend only on the
//! pixel, the frame and the seed), in the two-pass renderer and the path tracer.

use std::path::Path;
use std::process::Command;

use crate::common;
use common::repo;

fn render(out: &Path, integrator: &str, extra: &[&str]) {
    let mut args = vec![
        "render",
        "scenes/paper/fig1.toml",
        "--width",
        "24",
        "--height",
        "20",
        "--spp",
        "6",
        "--integrator",
        integrator,
        "--no-png",
        "-q",
        "-o",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(&args)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn read(path: &Path) -> (usize, usize, Vec<u32>) {
    let (w, h, rgba) = voltrace_image::read_exr_rgba(path).unwrap();
    (w, h, rgba.iter().map(|v| v.to_bits()).collect())
}

#[test]
fn stacked_tiles_equal_the_whole_frame() {
    let dir = tempfile::tempdir().unwrap();
    for integrator in ["single_scatter", "path"] {
        let whole = dir.path().join(format!("{integrator}.exr"));
        render(&whole, integrator, &[]);
        let (w, h, want) = read(&whole);
        assert_eq!((w, h), (24, 20));
        let mut stacked = Vec::new();
        for i in 0..3 {
            let tile = dir.path().join(format!("{integrator}_{i}.exr"));
            render(&tile, integrator, &["--tile", &format!("{i}/3")]);
            let (tw, th, px) = read(&tile);
            assert_eq!((tw, th), (24, 20 * (i + 1) / 3 - 20 * i / 3));
            stacked.extend(px);
        }
        assert!(
            stacked == want,
            "{integrator}: stacked tiles differ from the frame"
        );
        // A window in the middle is the same pixels too.
        let win = dir.path().join(format!("{integrator}_win.exr"));
        render(&win, integrator, &["--window", "5,3,17,11"]);
        let (ww, wh, px) = read(&win);
        assert_eq!((ww, wh), (12, 8));
        for y in 0..8 {
            for x in 0..12 {
                for c in 0..4 {
                    assert_eq!(
                        px[(y * 12 + x) * 4 + c],
                        want[((y + 3) * 24 + x + 5) * 4 + c]
                    );
                }
            }
        }
    }
}

#[test]
fn bad_tiles_are_errors() {
    let o = Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(["render", "scenes/paper/fig1.toml", "--tile", "3/3"])
        .current_dir(repo())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tile 3/3: expected I/N"));
    let o = Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args([
            "render",
            "scenes/paper/fig1.toml",
            "--width",
            "16",
            "--window",
            "0,0,17,4",
        ])
        .current_dir(repo())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("render.window"));
}
