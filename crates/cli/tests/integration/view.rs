//! `voltrace view`: the viewer's image for given settings is `voltrace render` of the
//! scene it saves, bit for bit (the EXR's floats and the PNG's bytes of pixels), for
//! each integrator; the saved scene keeps the file's comments.

use crate::common::{stderr, voltrace};
use serde_json::json;
use std::path::Path;
use std::time::Duration;
use voltrace_view::client::Client;
use voltrace_view::protocol::Reply;
use voltrace_view::{ServeOptions, ViewSize};

/// Changes the look through the socket, saves it as `name`, renders the saved scene
/// with the command line, and compares the two images.
fn saved_look_renders_the_same(ops: &[serde_json::Value], name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("cloud.toml");
    let original = Path::new(env!("CARGO_MANIFEST_DIR")).join("../view/tests/data/cloud.toml");
    std::fs::copy(&original, &scene).unwrap();
    let server = voltrace_view::start(ServeOptions {
        scene: scene.clone(),
        bind: "127.0.0.1".parse().unwrap(),
        port: 0,
        size: ViewSize::default(),
    })
    .unwrap();
    let mut c = Client::connect(&server.ws_url(), None, Duration::from_secs(120)).unwrap();
    c.state().unwrap();
    c.until_done(0, |_| {}).unwrap();
    let mut last = 0;
    for (i, op) in ops.iter().enumerate() {
        last = i as u64 + 1;
        c.send(last, op.clone()).unwrap();
    }
    let (_, shown) = c.until_done(last, |_| {}).unwrap();
    c.send(99, json!({"type": "save", "name": name})).unwrap();
    match c.reply().unwrap() {
        Reply::Saved { files, command, .. } => {
            assert_eq!(files.len(), 3);
            assert!(command.starts_with("voltrace render "), "{command}");
        }
        other => panic!("{other:?}"),
    }
    c.close();
    server.stop();
    let saved = dir.path().join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&saved).unwrap();
    assert!(text.starts_with("# The viewer tests' scene"), "{text}");
    assert!(text.contains("# in front of the cloud"), "{text}");
    let out = dir.path().join("cli.png");
    let o = voltrace(&[
        "render",
        saved.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |p: &Path| voltrace_image::read_exr_rgba(p).unwrap();
    let (view_exr, cli_exr) = (
        read(&dir.path().join(format!("{name}.exr"))),
        read(&out.with_extension("exr")),
    );
    assert_eq!((view_exr.0, view_exr.1), (cli_exr.0, cli_exr.1));
    // Bit for bit: the same passes, settings and seed
    let differing = view_exr
        .2
        .iter()
        .zip(&cli_exr.2)
        .filter(|(a, b)| a.to_bits() != b.to_bits())
        .count();
    assert_eq!(differing, 0, "{name}: {differing} EXR values differ");
    let pixels = |p: &Path| image::open(p).unwrap().to_rgba8().into_raw();
    assert_eq!(
        pixels(&dir.path().join(format!("{name}.png"))),
        pixels(&out),
        "{name}: PNG pixels differ"
    );
    // The image the page showed last is the saved one (no alpha on the page)
    let page = image::load_from_memory(&shown)
        .unwrap()
        .to_rgb8()
        .into_raw();
    let file = image::open(&out).unwrap().to_rgb8().into_raw();
    assert_eq!(page, file, "{name}: the page's image differs");
}

/// A camera orbit, a sun move, thinner denser stuff, another phase, a brighter display.
fn look() -> Vec<serde_json::Value> {
    vec![
        json!({"type": "camera", "position": [0.9, -1.3, 0.45], "look_at": [0.5, 0.5, 0.2]}),
        json!({"type": "sun", "light": 0, "azimuth": 40.0, "elevation": 25.0, "irradiance": 8.0, "color": [1.0, 0.8, 0.6]}),
        json!({"type": "medium", "medium": 0, "kappa": 55.0, "albedo": 0.8, "g": 0.5}),
        json!({"type": "display", "exposure": 0.5, "tonemap": "filmic"}),
    ]
}

#[test]
fn single_scatter_look_saved_renders_the_same_on_the_command_line() {
    saved_look_renders_the_same(&look(), "ss_look");
}

#[test]
fn p1_look_saved_renders_the_same_on_the_command_line() {
    let mut ops = look();
    ops.push(json!({"type": "integrator", "name": "p1", "spp": 1}));
    saved_look_renders_the_same(&ops, "p1_look");
}

#[test]
fn path_look_saved_renders_the_same_on_the_command_line() {
    let mut ops = look();
    ops.push(json!({"type": "integrator", "name": "path", "spp": 8}));
    saved_look_renders_the_same(&ops, "path_look");
}

/// Albedo, phase and the sun's power keep single scattering's pass 1 (built for the
/// first image): the image is still the command line's, bit for bit.
#[test]
fn single_scatter_with_pass_one_kept_renders_the_same_on_the_command_line() {
    let ops = vec![
        json!({"type": "medium", "medium": 0, "albedo": 0.6, "g": 0.7}),
        json!({"type": "display", "exposure": 1.0}),
    ];
    saved_look_renders_the_same(&ops, "ss_kept");
}
