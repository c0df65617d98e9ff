//! Tone mapping and output formats from the command line: `--exposure`, `--tonemap`,
//! `[output]` keys, `voltrace tonemap`, PNG alpha and 16 bits, EXR data windows, half
//! floats and compression, and the warnings for black images and unseen media.

use std::path::Path;

use crate::common::{cube_scene, stderr, voltrace};

/// `voltrace ARGS`, which must succeed; returns its stderr.
fn ok(args: &[&str]) -> String {
    let o = voltrace(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stderr(&o)
}

/// The tests' cube scene (single scattering, `size` pixels, 2 spp) with `extra` TOML.
fn scene(dir: &Path, name: &str, size: usize, extra: &str) -> String {
    let p = dir.join(name);
    cube_scene(&p, "single_scatter", size, 2);
    let text = std::fs::read_to_string(&p).unwrap();
    std::fs::write(&p, format!("{text}\n{extra}")).unwrap();
    p.to_str().unwrap().to_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn tonemap_of_the_exr_is_the_png_and_flags_agree_with_scene_keys() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let keys = scene(
        d,
        "keys.toml",
        12,
        "[output]\nexposure = 1.5\ntonemap = \"filmic\"\n",
    );
    let plain = scene(d, "plain.toml", 12, "");
    // The scene's keys and the same flags make the same PNG
    ok(&["render", &keys, "-q", "-o", s(&d.join("keys.png"))]);
    let flagged = d.join("flags.png");
    ok(&[
        "render",
        &plain,
        "-q",
        "-o",
        s(&flagged),
        "--exposure",
        "1.5",
        "--tonemap",
        "filmic",
    ]);
    let keys_png = std::fs::read(d.join("keys.png")).unwrap();
    assert_eq!(keys_png, std::fs::read(&flagged).unwrap());
    // The flags override the scene's keys
    let over = d.join("over.png");
    ok(&[
        "render",
        &keys,
        "-q",
        "-o",
        s(&over),
        "--exposure",
        "0",
        "--tonemap",
        "agx",
    ]);
    let default_png = d.join("default.png");
    ok(&["render", &plain, "-q", "-o", s(&default_png)]);
    assert_eq!(
        std::fs::read(&over).unwrap(),
        std::fs::read(&default_png).unwrap()
    );
    assert_ne!(keys_png, std::fs::read(&default_png).unwrap());
    // Re-tone-mapping the linear EXR gives the render's PNG, byte for byte
    let again = d.join("again.png");
    ok(&[
        "tonemap",
        s(&d.join("flags.exr")),
        "-o",
        s(&again),
        "--exposure",
        "1.5",
        "--tonemap",
        "filmic",
        "-q",
    ]);
    assert_eq!(std::fs::read(&again).unwrap(), keys_png);
    // ... and the scene's [output] keys can be the defaults of `tonemap`
    let from_scene = d.join("from_scene.png");
    ok(&[
        "tonemap",
        s(&d.join("flags.exr")),
        "-o",
        s(&from_scene),
        "--scene",
        &keys,
        "-q",
    ]);
    assert_eq!(std::fs::read(&from_scene).unwrap(), keys_png);
}

#[test]
fn exposure_round_trips_through_tonemap() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A smooth ramp, and the same ramp at a quarter of the radiance
    let (w, h) = (32, 4);
    let ramp: Vec<f32> = (0..w * h)
        .flat_map(|i| {
            let v = 0.02 + 2.0 * (i % w) as f32 / w as f32;
            [v, 0.6 * v, 0.3 * v, 1.0]
        })
        .collect();
    let quarter: Vec<f32> = ramp
        .chunks(4)
        .flat_map(|p| [p[0] / 4.0, p[1] / 4.0, p[2] / 4.0, 1.0])
        .collect();
    voltrace_image::write_exr(&d.join("full.exr"), w, h, &ramp).unwrap();
    voltrace_image::write_exr(&d.join("quarter.exr"), w, h, &quarter).unwrap();
    for curve in ["agx", "filmic", "linear"] {
        let a = d.join(format!("a_{curve}.png"));
        let b = d.join(format!("b_{curve}.png"));
        ok(&[
            "tonemap",
            s(&d.join("full.exr")),
            "-o",
            s(&a),
            "--tonemap",
            curve,
            "-q",
        ]);
        ok(&[
            "tonemap",
            s(&d.join("quarter.exr")),
            "-o",
            s(&b),
            "--tonemap",
            curve,
            "--exposure",
            "2",
            "-q",
        ]);
        assert_eq!(
            std::fs::read(&a).unwrap(),
            std::fs::read(&b).unwrap(),
            "{curve}"
        );
    }
    // Automatic exposure does not depend on the radiance's scale, and says what it did
    let a = d.join("auto_a.png");
    let b = d.join("auto_b.png");
    let said = ok(&[
        "tonemap",
        s(&d.join("full.exr")),
        "-o",
        s(&a),
        "--exposure",
        "auto",
    ]);
    assert!(said.contains("exposure auto ("), "{said}");
    ok(&[
        "tonemap",
        s(&d.join("quarter.exr")),
        "-o",
        s(&b),
        "--exposure",
        "auto",
        "-q",
    ]);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // Bad values are errors naming what is expected
    let o = voltrace(&[
        "tonemap",
        s(&d.join("full.exr")),
        "-o",
        s(&a),
        "--exposure",
        "bright",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("auto+STOPS"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&[
        "tonemap",
        s(&d.join("full.exr")),
        "-o",
        s(&a),
        "--tonemap",
        "reinhard",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("expected linear, filmic, agx or agx_punchy")
    );
    let o = voltrace(&["tonemap", s(&d.join("full.exr")), "-o", s(&d.join("x.jpg"))]);
    assert!(
        !o.status.success()
            && stderr(&o).contains("unknown extension \"jpg\"; the output must end in .png"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&[
        "tonemap",
        s(&d.join("a_agx.png")),
        "-o",
        s(&d.join("y.png")),
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("cannot read as OpenEXR"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn png_alpha_and_16_bits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = scene(
        d,
        "plain.toml",
        10,
        "[background]\ncolor = [0.2, 0.3, 0.5]\n",
    );
    let out = d.join("a.png");
    ok(&[
        "render",
        &plain,
        "-q",
        "-o",
        s(&out),
        "--png-alpha",
        "--png-bits",
        "16",
    ]);
    let png = image::open(&out).unwrap();
    assert_eq!(png.color(), image::ColorType::Rgba16);
    let (_, _, rgba) = voltrace_image::read_exr_rgba(&out.with_extension("exr")).unwrap();
    let px = png.to_rgba16();
    for (i, p) in px.pixels().enumerate() {
        // PNG alpha is the film's alpha (1 - transmittance)
        let a = rgba[i * 4 + 3];
        assert!(
            (p.0[3] as f32 / 65535.0 - a).abs() < 1e-4,
            "pixel {i}: {} vs {a}",
            p.0[3]
        );
    }
    // The backdrop is taken out: a corner that sees only it is transparent black
    let corner = px.get_pixel(0, 0).0;
    assert_eq!(corner, [0, 0, 0, 0], "the corner sees the backdrop only");
    assert!(rgba[3] == 0.0 && rgba[0] > 0.1);
    // 8-bit RGBA, and a bad bit depth
    ok(&[
        "render",
        &plain,
        "-q",
        "-o",
        s(&out),
        "--png-alpha",
        "--no-exr",
    ]);
    assert_eq!(image::open(&out).unwrap().color(), image::ColorType::Rgba8);
    let o = voltrace(&["render", &plain, "-q", "-o", s(&out), "--png-bits", "12"]);
    assert!(!o.status.success() && stderr(&o).contains("expected 8 or 16"));
    // Format flags without their file are errors
    let o = voltrace(&[
        "render",
        &plain,
        "-q",
        "-o",
        s(&out),
        "--png-alpha",
        "--no-png",
    ]);
    assert!(
        stderr(&o).contains("--png-alpha applies to the PNG: it needs the PNG (drop --no-png)"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&[
        "render",
        &plain,
        "-q",
        "-o",
        s(&out),
        "--exr-half",
        "--no-exr",
    ]);
    assert!(
        stderr(&o).contains("--exr-half applies to the EXR"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn window_and_tile_exrs_keep_their_place_and_format_flags_apply() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plain = scene(d, "plain.toml", 24, "");
    let win = d.join("win.exr");
    ok(&[
        "render",
        &plain,
        "-q",
        "--no-png",
        "-o",
        s(&win),
        "--window",
        "5,3,17,11",
    ]);
    let w = voltrace_image::read_exr_windows(&win).unwrap();
    assert_eq!((w.data, w.display), ([5, 3, 17, 11], [0, 0, 24, 24]));
    let tile = d.join("tile.exr");
    ok(&[
        "render",
        &plain,
        "-q",
        "--no-png",
        "-o",
        s(&tile),
        "--tile",
        "1/3",
        "--exr-half",
        "--exr-compression",
        "piz",
    ]);
    let w = voltrace_image::read_exr_windows(&tile).unwrap();
    assert_eq!((w.data, w.display), ([0, 8, 24, 16], [0, 0, 24, 24]));
    let meta = exr::meta::MetaData::read_from_file(&tile, false).unwrap();
    let header = &meta.headers[0];
    assert_eq!(header.compression, exr::compression::Compression::PIZ);
    assert!(header
        .channels
        .list
        .iter()
        .all(|c| c.sample_type == exr::meta::attribute::SampleType::F16));
    // The default: 32-bit, zip
    let whole = d.join("whole.exr");
    ok(&["render", &plain, "-q", "--no-png", "-o", s(&whole)]);
    let meta = exr::meta::MetaData::read_from_file(&whole, false).unwrap();
    assert_eq!(
        meta.headers[0].compression,
        exr::compression::Compression::ZIP16
    );
    assert!(meta.headers[0]
        .channels
        .list
        .iter()
        .all(|c| c.sample_type == exr::meta::attribute::SampleType::F32));
    // A window's PNG is the same pixels as the whole image's (the dither follows the
    // pixel's place in the whole image)
    let (whole_png, win_png) = (d.join("whole.png"), d.join("win.png"));
    ok(&["render", &plain, "-q", "--no-exr", "-o", s(&whole_png)]);
    ok(&[
        "render",
        &plain,
        "-q",
        "--no-exr",
        "-o",
        s(&win_png),
        "--window",
        "5,3,17,11",
    ]);
    let (a, b) = (
        image::open(&whole_png).unwrap().to_rgb8(),
        image::open(&win_png).unwrap().to_rgb8(),
    );
    for y in 0..8 {
        for x in 0..12 {
            assert_eq!(b.get_pixel(x, y), a.get_pixel(x + 5, y + 3), "{x},{y}");
        }
    }
    let o = voltrace(&[
        "render",
        &plain,
        "-q",
        "-o",
        s(&whole),
        "--exr-compression",
        "b44",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("expected zip, piz, rle, none"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn black_images_and_unseen_media_are_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("x.png");
    // A lit cube in view: no warning
    let good = scene(d, "good.toml", 8, "");
    let said = ok(&["render", &good, "-q", "-o", s(&out)]);
    assert!(!said.contains("warning"), "{said}");
    // Looking away from the medium
    let text = std::fs::read_to_string(&good).unwrap();
    let away = d.join("away.toml");
    std::fs::write(
        &away,
        text.replace("look_at = [0.5, 0.5, 0.5]", "look_at = [0.5, -5.0, 0.5]"),
    )
    .unwrap();
    let said = ok(&["render", s(&away), "-q", "-o", s(&out)]);
    assert!(
        said.contains("warning: the camera sees no medium"),
        "{said}"
    );
    assert!(said.contains("warning: the image is black"), "{said}");
    // No light: the medium is seen, the image is black
    let dark = d.join("dark.toml");
    std::fs::write(&dark, text.replace("irradiance = 3.0", "irradiance = 0.0")).unwrap();
    let said = ok(&["render", s(&dark), "-q", "-o", s(&out)]);
    assert!(
        said.contains("warning: the image is black: no light reaches the camera"),
        "{said}"
    );
    assert!(!said.contains("sees no medium"), "{said}");
}
