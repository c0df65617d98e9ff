//! `voltrace render scene.xml -D name=value`: Mitsuba 3 scenes on the command line.

use crate::common::{stderr, voltrace};

const SCENE: &str = "crates/mitsuba/tests/data/homogeneous_box.xml";

#[test]
fn renders_a_mitsuba_scene_with_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.png");
    let o = voltrace(&[
        "render",
        SCENE,
        "-D",
        "spp=2",
        "-D",
        "res=12",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The summary line: the parameters reached the film and the sampler.
    assert!(stderr(&o).contains("path 12x12 at 2 spp"), "{}", stderr(&o));
    assert!(out.exists() && dir.path().join("m.exr").exists());
    // The command line's own overrides apply after the file's.
    let o = voltrace(&[
        "render",
        SCENE,
        "-D",
        "res=12",
        "--spp",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(stderr(&o).contains("path 12x12 at 1 spp"), "{}", stderr(&o));
}

#[test]
fn mitsuba_mistakes_are_errors_that_say_where() {
    let o = voltrace(&["render", SCENE, "-D", "sp=4", "-q"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("homogeneous_box.xml:4: <scene>: parameter `sp` was given"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&["render", SCENE, "-D", "spp", "-q"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("\"spp\": expected NAME=VALUE"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&["render", "scenes/demo.toml", "-D", "spp=4", "-q"]);
    assert!(
        stderr(&o).contains("-D sets parameters of Mitsuba scenes (.xml) only"),
        "{}",
        stderr(&o)
    );
}
