//! `voltrace animate`: numbered PNG frames to a looping GIF (frame count, size, order,
//! scaling), clear errors (frames of different sizes, no match, MP4 without ffmpeg).

use image::codecs::gif::GifDecoder;
use image::{AnimationDecoder, Rgb, RgbImage};
use std::path::Path;
use std::process::{Command, Output};

fn voltrace(args: &[&str], path_env: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_voltrace"));
    c.args(args);
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    c.output().expect("run voltrace")
}

/// A 40 x 30 frame of one grey level.
fn frame(path: &Path, level: u8, size: (u32, u32)) {
    RgbImage::from_pixel(size.0, size.1, Rgb([level, level, level]))
        .save(path)
        .unwrap();
}

fn gif_frames(path: &Path) -> Vec<image::RgbaImage> {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap()
        .into_iter()
        .map(|f| f.into_buffer())
        .collect()
}

#[test]
fn frames_become_a_looping_gif() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // f_1 ... f_5 and f_10: natural order puts f_10 last
    let levels = [(1, 0u8), (2, 50), (3, 100), (4, 150), (5, 200), (10, 250)];
    for (n, level) in levels {
        frame(&d.join(format!("f_{n}.png")), level, (40, 30));
    }
    frame(&d.join("other.png"), 0, (8, 8));
    let pattern = d.join("f_*.png");
    let gif = d.join("anim/a.gif");
    let out = voltrace(
        &[
            "animate",
            pattern.to_str().unwrap(),
            "-o",
            gif.to_str().unwrap(),
            "--fps",
            "5",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = gif_frames(&gif);
    assert_eq!(frames.len(), 6);
    for (f, (_, level)) in frames.iter().zip(levels) {
        assert_eq!(f.dimensions(), (40, 30));
        // The palette keeps a flat grey within a few levels
        let p = f.get_pixel(20, 15).0;
        assert!((p[0] as i32 - level as i32).abs() <= 4, "{p:?} for {level}");
    }
    assert!(!d.join("anim/a.gif.tmp").exists());

    // Scaled to a width, the aspect ratio kept
    let small = d.join("small.gif");
    let out = voltrace(
        &[
            "animate",
            pattern.to_str().unwrap(),
            "-o",
            small.to_str().unwrap(),
            "--width",
            "20",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = gif_frames(&small);
    assert_eq!(frames.len(), 6);
    assert!(frames.iter().all(|f| f.dimensions() == (20, 15)));
}

#[test]
fn animate_errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    frame(&d.join("f_1.png"), 10, (40, 30));
    frame(&d.join("f_2.png"), 20, (41, 30));
    let pattern = d.join("f_*.png");
    let gif = d.join("a.gif");
    let err = |out: Output| {
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let msg = err(voltrace(
        &[
            "animate",
            pattern.to_str().unwrap(),
            "-o",
            gif.to_str().unwrap(),
        ],
        None,
    ));
    assert!(
        msg.contains("f_2.png") && msg.contains("41 x 30") && msg.contains("40 x 30"),
        "{msg}"
    );
    assert!(!gif.exists() && !d.join("a.gif.tmp").exists());

    let none = d.join("g_*.png");
    let msg = err(voltrace(
        &[
            "animate",
            none.to_str().unwrap(),
            "-o",
            gif.to_str().unwrap(),
        ],
        None,
    ));
    assert!(msg.contains("no file matches"), "{msg}");

    // MP4 needs ffmpeg: with a PATH that has none, a clear error
    let empty = tempfile::tempdir().unwrap();
    let one = d.join("f_1.png");
    let mp4 = d.join("a.mp4");
    let msg = err(voltrace(
        &[
            "animate",
            one.to_str().unwrap(),
            "-o",
            mp4.to_str().unwrap(),
        ],
        Some(empty.path()),
    ));
    assert!(
        msg.contains("ffmpeg") && msg.contains("not on PATH"),
        "{msg}"
    );
    assert!(!mp4.exists());

    let msg = err(voltrace(
        &[
            "animate",
            one.to_str().unwrap(),
            "-o",
            d.join("a.avi").to_str().unwrap(),
        ],
        None,
    ));
    assert!(msg.contains(".gif or .mp4"), "{msg}");
}
