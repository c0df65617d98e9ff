//! Bad scene files give `file:line: key: message` errors, never panics.

use std::path::Path;
use voltrace_scene::{load, load_str};

const GOOD: &str = r#"
[render]
width = 8
height = 8

[camera]
position = [0.5, -2.0, 0.5]
look_at = [0.5, 0.5, 0.5]
fov = 40.0

[[light]]
type = "directional"
direction = [0.0, 0.0, 1.0]
irradiance = 2.0

[[medium]]
kappa = 4.0
albedo = [0.9, 0.8, 0.7]
phase = { type = "hg", g = 0.5 }
density = { type = "constant", value = 1.0 }
"#;

fn err(text: &str) -> String {
    match load_str(text, Path::new("s.toml"), Path::new(".")) {
        Ok(_) => panic!("scene should fail:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_starts(got: &str, want: &str) {
    assert!(
        got.starts_with(want),
        "error\n  {got}\nshould start with\n  {want}"
    );
}

#[test]
fn good_scene_builds() {
    let s = load_str(GOOD, Path::new("s.toml"), Path::new(".")).unwrap();
    assert_eq!(
        (s.settings.width, s.scene.media.len(), s.scene.lights.len()),
        (8, 1, 1)
    );
}

#[test]
fn malformed_toml_names_the_line() {
    let e = err(&GOOD.replace("kappa = 4.0", "kappa = = 4.0"));
    assert_starts(&e, "s.toml:17:");
}

#[test]
fn unknown_keys_are_rejected_with_line_and_key() {
    assert_starts(
        &err(&GOOD.replace("fov = 40.0", "fovv = 40.0")),
        "s.toml:9: camera.fovv: unknown field `fovv`",
    );
    assert_starts(
        &err(&GOOD.replace("irradiance = 2.0", "irradiance = 2.0\ncolour = 1.0")),
        "s.toml:15: light[0].colour: unknown field",
    );
    assert_starts(
        &err(&GOOD.replace("g = 0.5 }", "g = 0.5, k = 1 }")),
        "s.toml:19: medium[0].phase.k: unknown field",
    );
    assert_starts(
        &err(&format!("{GOOD}\n[extra]\na = 1\n")),
        "s.toml:22: extra: unknown field",
    );
}

#[test]
fn wrong_types_name_key_and_line() {
    let e = err(&GOOD.replace("width = 8", "width = \"eight\""));
    assert_starts(&e, "s.toml:3: render.width: invalid type: string");
}

#[test]
fn bad_values_name_key_and_line() {
    assert_starts(
        &err(&GOOD.replace("albedo = [0.9, 0.8, 0.7]", "albedo = [0.9, 1.8, 0.7]")),
        "s.toml:18: medium[0].albedo:",
    );
    assert_starts(
        &err(&GOOD.replace("g = 0.5", "g = 1.5")),
        "s.toml:19: medium[0].phase.g: g = 1.5",
    );
    assert_starts(
        &err(&GOOD.replace("width = 8", "width = 0")),
        "s.toml:3: render.width: 0 pixels",
    );
    assert_starts(
        &err(&GOOD.replace("width = 8", "width = 1000000")),
        "s.toml:3: render.width: 1000000 pixels",
    );
    assert_starts(
        &err(&GOOD.replace("fov = 40.0", "fov = 190.0")),
        "s.toml:9: camera.fov:",
    );
    assert_starts(
        &err(&GOOD.replace("kappa = 4.0", "kappa = -1.0")),
        "s.toml:17: medium[0].kappa:",
    );
    assert_starts(
        &err(&GOOD.replace("direction = [0.0, 0.0, 1.0]", "direction = [0.0, 0.0, 0.0]")),
        "s.toml:13: light[0].direction: must not be zero",
    );
    assert_starts(
        &err(&GOOD.replace(
            "type = \"constant\", value = 1.0",
            "type = \"constant\", value = 1.0, beta = 2",
        )),
        "s.toml:20: medium[0].density.beta: unknown field `beta`, expected `value` or `layout`",
    );
    // Issue 20's unclear messages.
    assert_starts(
        &err(&GOOD.replace("albedo = [0.9, 0.8, 0.7]", "albedo = [0.9, 0.8, 0.7, 0.6]")),
        "s.toml:18: medium[0].albedo: 4 values: expected a number or three numbers [r, g, b]",
    );
    assert_starts(
        &err(&GOOD.replace(
            "position = [0.5, -2.0, 0.5]",
            "position = [1e38, 1e38, 1e38]",
        )),
        "s.toml:7: camera.position: [1e38, 1e38, 1e38]: farther than 1e12 from the origin",
    );
    assert_starts(
        &err(&GOOD.replace(
            "value = 1.0 }",
            "value = 1.0 }\nbounds = { min = [0, 0, 0], max = [1e-30, 1, 1] }",
        )),
        "s.toml:21: medium[0].bounds: min [0.0, 0.0, 0.0] max [1e-30, 1.0, 1.0]: need max > min on every axis, by at least 1e-9",
    );
    assert_starts(
        &err(&GOOD.replace("value = 1.0 }", "value = 1.0 }\ntransform = { scale = 1e-30 }")),
        "s.toml:21: medium[0].transform.scale: [1e-30, 1e-30, 1e-30]: each factor's magnitude must lie in [1e-9, 1e9]",
    );
    assert_starts(
        &err(&GOOD.replace("\"directional\"", "\"area\"")),
        "s.toml:12: light[0].type: unknown variant `area`, expected one of `directional`, `point`, `spot`, `sky`, `envmap`, `sun_sky`",
    );
}

#[test]
fn absurd_grid_sizes_are_refused_before_allocating() {
    let e = err(&GOOD.replace(
        "type = \"constant\", value = 1.0",
        "type = \"noise\", dims = [100000, 100000, 100000]",
    ));
    assert_starts(&e, "s.toml:20: medium[0].density.dims:");
    assert!(
        e.contains("exceed the limit") && e.contains("VOLTRACE_MAX_VOXELS"),
        "{e}"
    );
    let e = err(&GOOD.replace(
        "type = \"constant\", value = 1.0",
        "type = \"noise\", dims = [0, 4, 4]",
    ));
    assert!(e.contains("zero side"), "{e}");
}

fn write_npy(path: &Path, dims: [usize; 3], data: &[f32]) {
    voltrace_core::grid::npy::write(path, dims, data).unwrap();
}

fn file_scene(dir: &Path, name: &str) -> std::path::PathBuf {
    let text = GOOD.replace(
        "density = { type = \"constant\", value = 1.0 }",
        &format!("density = {{ type = \"npy\", file = \"{name}\" }}"),
    );
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    scene
}

#[test]
fn density_file_problems_name_the_scene_line_and_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = file_scene(dir.path(), "cloud.npy");
    let at = format!("{}:20: medium[0].density.file: ", scene.display());

    // Missing.
    let e = load(&scene).unwrap_err().to_string();
    assert_starts(&e, &at);
    assert!(e.contains("cloud.npy") && e.contains("No such file"), "{e}");

    // Good, then truncated.
    let npy = dir.path().join("cloud.npy");
    write_npy(&npy, [4, 4, 2], &[0.5; 32]);
    assert!(load(&scene).is_ok());
    let bytes = std::fs::read(&npy).unwrap();
    std::fs::write(&npy, &bytes[..bytes.len() - 10]).unwrap();
    let e = load(&scene).unwrap_err().to_string();
    assert_starts(&e, &at);
    assert!(e.contains("truncated"), "{e}");

    // NaN and negative densities.
    let mut data = vec![0.5f32; 32];
    data[5] = f32::NAN;
    write_npy(&npy, [4, 4, 2], &data);
    let e = load(&scene).unwrap_err().to_string();
    assert!(e.contains("voxel (x=1, y=1, z=0) is NaN"), "{e}");
    data[5] = -2.0;
    write_npy(&npy, [4, 4, 2], &data);
    let e = load(&scene).unwrap_err().to_string();
    assert!(e.contains("must be >= 0"), "{e}");

    // Wrong dtype: a complex array (integers, bool and float16 are read).
    let mut bytes = std::fs::read(&npy).unwrap();
    let at_descr = bytes.windows(3).position(|w| w == b"<f4").unwrap();
    bytes[at_descr + 1] = b'c';
    std::fs::write(&npy, bytes).unwrap();
    let e = load(&scene).unwrap_err().to_string();
    assert!(e.contains("dtype '<c4' is not supported"), "{e}");
}

#[test]
fn missing_scene_file_is_an_error() {
    let e = load(Path::new("/no/such/scene.toml"))
        .unwrap_err()
        .to_string();
    assert_starts(&e, "/no/such/scene.toml: cannot read scene file");
    let dir = tempfile::tempdir().unwrap();
    let latin1 = dir.path().join("latin1.toml");
    let mut bytes = GOOD.as_bytes().to_vec();
    bytes.extend_from_slice(b"# caf\xe9\n");
    std::fs::write(&latin1, bytes).unwrap();
    let e = load(&latin1).unwrap_err().to_string();
    assert!(
        e.ends_with(
            "latin1.toml:21: column 6: byte 0xE9 is not UTF-8 (the scene file must be UTF-8 text)"
        ),
        "{e}"
    );
}

#[test]
fn vol_density_takes_the_files_box_and_transforms_place_it() {
    let dir = tempfile::tempdir().unwrap();
    let vol = dir.path().join("g.vol");
    let b = voltrace_core::Bounds3::new(
        voltrace_core::Vec3::new(-1.0, 0.0, 2.0),
        voltrace_core::Vec3::new(1.0, 3.0, 2.5),
    );
    voltrace_core::grid::vol::write(&vol, [2, 3, 1], &[1.0; 6], b).unwrap();
    let text = GOOD.replace(
        "density = { type = \"constant\", value = 1.0 }",
        "density = { type = \"vol\", file = \"g.vol\" }\ntransform = { scale = 2.0, rotate = { axis = [0, 0, 1], degrees = 90 }, translate = [10, 0, 0] }",
    );
    let scene = dir.path().join("s.toml");
    std::fs::write(&scene, text).unwrap();
    let loaded = load(&scene).unwrap();
    let voltrace_media::Medium::Grid(m) = &loaded.scene.media[0] else {
        panic!("a grid medium")
    };
    // The scale goes into the box (the transform left is rigid).
    let d = m.density.bounds();
    assert!((d.min - b.min * 2.0).length() < 1e-5 && (d.max - b.max * 2.0).length() < 1e-5);
    assert!((m.world_from_medium().matrix3.determinant() - 1.0).abs() < 1e-5);
    // Scale 2, then 90 degrees about z, then +10 in x: (x, y, z) -> (10 - 2y, 2x, 2z).
    let w = m.world_bounds();
    let want_min = voltrace_core::Vec3::new(4.0, -2.0, 4.0);
    let want_max = voltrace_core::Vec3::new(10.0, 2.0, 5.0);
    assert!(
        (w.min - want_min).length() < 1e-5 && (w.max - want_max).length() < 1e-5,
        "{w:?}"
    );
    // Extinction per world unit: a world ray across the 6-unit-long side sees 6 * kappa.
    let ray = voltrace_core::Ray::new(
        voltrace_core::Vec3::new(0.0, 0.5, 4.5),
        voltrace_core::Vec3::X,
    );
    let tau = voltrace_render::optical_depth(
        &loaded.scene.media,
        voltrace_render::Media::All,
        &ray,
        0.0,
        100.0,
        0.01,
    );
    assert!((tau - 6.0 * 4.0).abs() < 1e-3, "tau {tau}");
}

#[test]
fn albedo_grid_loads_and_rejects_values_above_one() {
    let ok = GOOD.replace(
        "density = { type = \"constant\", value = 1.0 }",
        "density = { type = \"constant\", value = 1.0 }\nalbedo_grid = { type = \"noise\", dims = [8, 8, 8], seed = 2 }",
    );
    let s = load_str(&ok, Path::new("s.toml"), Path::new(".")).unwrap();
    let voltrace_media::Medium::Grid(m) = &s.scene.media[0] else {
        panic!("a grid medium")
    };
    assert!(m.albedo_grid.is_some());
    let bad = ok.replace("seed = 2 }", "seed = 2, gain = 3.0 }");
    assert_starts(
        &err(&bad),
        "s.toml:21: medium[0].albedo_grid: the albedo grid reaches 3",
    );
}

#[test]
fn emission_keys_build_and_reject_negative_values() {
    let ok = GOOD.replace("kappa = 4.0", "kappa = 4.0\nemission = [1.0, 0.5, 0.2]");
    let s = load_str(&ok, Path::new("s.toml"), Path::new(".")).unwrap();
    let voltrace_media::Medium::Grid(m) = &s.scene.media[0] else {
        panic!("a grid medium")
    };
    assert_eq!(m.emission, voltrace_core::Vec3::new(1.0, 0.5, 0.2));
    let bad = GOOD.replace("kappa = 4.0", "kappa = 4.0\nemission = -1.0");
    assert_starts(&err(&bad), "s.toml:18: medium[0].emission:");
}

#[test]
fn temperature_grid_builds_and_conflicts_are_errors() {
    let ok = GOOD.replace("kappa = 4.0", "kappa = 4.0\ntemperature_grid = { type = \"constant\", value = 1800.0 }\nblackbody_scale = 0.01");
    let s = load_str(&ok, Path::new("s.toml"), Path::new(".")).unwrap();
    let voltrace_media::Medium::Grid(m) = &s.scene.media[0] else {
        panic!("a grid medium")
    };
    assert!(m.emits() && m.le_at(voltrace_core::Vec3::splat(0.5)).x > 0.0);
    let both = ok.replace(
        "blackbody_scale = 0.01",
        "blackbody_scale = 0.01\nemission = 1.0",
    );
    assert_starts(
        &err(&both),
        "s.toml:18: medium[0].temperature_grid: replaces emission",
    );
}

#[test]
fn analytic_fog_builds_and_its_mistakes_are_located() {
    let fog = GOOD.replace(
        r#"density = { type = "constant", value = 1.0 }"#,
        "density = { type = \"height_fog\", scale_height = 0.5 }\nbounds = { min = [-4.0, -4.0, 0.0], max = [4.0, 4.0, 2.0] }",
    );
    let s = load_str(&fog, Path::new("s.toml"), Path::new(".")).unwrap();
    let voltrace_media::Medium::Analytic(m) = &s.scene.media[0] else {
        panic!("an analytic medium")
    };
    assert_eq!(
        m.profile,
        voltrace_media::Profile::Exponential {
            base: 0.0,
            scale_height: 0.5
        }
    );
    assert_eq!(
        m.sigma_t(glam::Vec3::new(0.0, 0.0, 0.5)),
        4.0 * (-1.0f32).exp()
    );
    assert_starts(
        &err(&fog.replace("scale_height = 0.5", "scale_height = -0.5")),
        "s.toml:20: medium[0].density: scale_height = -0.5: must be finite and > 0",
    );
    assert_starts(
        &err(&fog.replace("scale_height = 0.5", "scale_height = 0.01")),
        "s.toml:20: medium[0].density: the fog box spans 200.0 scale heights",
    );
    assert_starts(
        &err(&fog.replace(", scale_height = 0.5", "")),
        "s.toml:20: medium[0].density: missing field `scale_height`",
    );
    assert_starts(
        &err(&fog.replace("scale_height = 0.5", "scale_height = 0.5, file = \"x.npy\"")),
        "s.toml:20: medium[0].density.file: unknown field `file`, expected `scale_height` or `base`",
    );
    let no_box = fog.replace(
        "bounds = { min = [-4.0, -4.0, 0.0], max = [4.0, 4.0, 2.0] }",
        "",
    );
    assert!(err(&no_box).contains("medium[0].bounds: density type \"height_fog\" needs bounds"));
    assert_starts(
        &err(&fog.replace("max = [4.0, 4.0, 2.0]", "max = [4.0, 4.0, 0.0]")),
        "s.toml:21: medium[0].bounds: bounds min",
    );
    let moved = format!("{fog}transform = {{ translate = [1.0, 0.0, 0.0] }}\n");
    assert!(err(&moved).contains("medium[0].transform: does not apply to an analytic medium"));
    let homogeneous = fog.replace("\"height_fog\", scale_height = 0.5", "\"homogeneous\"");
    let s = load_str(&homogeneous, Path::new("s.toml"), Path::new(".")).unwrap();
    assert_eq!(
        s.scene.media[0].sigma_t(glam::Vec3::new(1.0, 1.0, 1.0)),
        4.0
    );
    assert!(
        err(&homogeneous.replace("\"homogeneous\"", "\"homogeneous\", base = 1.0"))
            .contains("medium[0].density.base: unknown field `base`, there are no fields")
    );
}

#[test]
fn p1_order_settings_name_their_key() {
    for (extra, key) in [
        ("p1_exact_orders = 4", "render.p1_exact_orders"),
        ("p1_directions = 2", "render.p1_directions"),
        (
            "p1_exact_orders = 1\np1_diffusion = false",
            "render.p1_diffusion",
        ),
    ] {
        let e = err(&GOOD.replace(
            "height = 8",
            &format!("height = 8\nintegrator = \"p1\"\n{extra}"),
        ));
        assert!(e.contains(key), "{extra}: {e}");
    }
}

#[test]
fn limits_name_the_limit_and_how_to_raise_it() {
    // Each limit is refused before anything is allocated, with its environment variable.
    for (from, to, key, var) in [
        (
            "width = 8\nheight = 8",
            "width = 30000\nheight = 30000",
            "render.width",
            "VOLTRACE_MAX_PIXELS",
        ),
        (
            "height = 8",
            "height = 8\nspp = 100000",
            "render.spp",
            "VOLTRACE_MAX_SPP",
        ),
        (
            "height = 8",
            "height = 8\nintegrator = \"path\"\nmax_depth = 200000",
            "render.max_depth",
            "VOLTRACE_MAX_DEPTH",
        ),
    ] {
        let e = err(&GOOD.replace(from, to));
        assert!(
            e.contains(key) && e.contains("exceed the limit of") && e.contains(var),
            "{e}"
        );
    }
    let e = err(&GOOD.replace(
        r#"{ type = "constant", value = 1.0 }"#,
        r#"{ type = "noise", dims = [4096, 4096, 1024] }"#,
    ));
    assert!(e.contains("VOLTRACE_MAX_VOXELS"), "{e}");
}

#[test]
fn surface_mistakes_name_the_key_and_obj_problems_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 1 nan 0\nf 1 2 3\n").unwrap();
    let scene = dir.path().join("s.toml");
    let with_surface = |surface: &str| format!("{GOOD}\n[[surface]]\n{surface}\n");
    let write_and_load = |text: String| {
        std::fs::write(&scene, text).unwrap();
        load(&scene).map(|_| ()).unwrap_err().to_string()
    };
    // A NaN vertex: the scene key, the OBJ file and its line.
    let e = write_and_load(with_surface("type = \"mesh\"\nfile = \"tri.obj\""));
    assert!(
        e.contains("surface[0].file") && e.contains("tri.obj: line 3: v 1 NaN 0 is not finite"),
        "{e}"
    );
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    let e = write_and_load(with_surface("type = \"mesh\"\nfile = \"tri.obj\""));
    assert!(e.contains("tri.obj: line 4: f: degenerate face"), "{e}");
    let e = write_and_load(with_surface("type = \"mesh\"\nfile = \"missing.obj\""));
    assert!(e.contains("missing.obj: cannot read"), "{e}");
    let e = write_and_load(with_surface(
        "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1",
    ));
    assert!(
        e.contains("surface[0].radius") && e.contains("radius > 0"),
        "{e}"
    );
    let e = write_and_load(with_surface(
        "type = \"sphere\"\ncenter = [0, 0, 0]\nnormal = [0, 0, 1]",
    ));
    assert!(
        e.contains("surface[0].normal: unknown field `normal`, expected one of `center`, `radius`, `material`"),
        "{e}"
    );
    let e = write_and_load(with_surface(
        "type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = { type = \"glass\", ior = 0.5 }",
    ));
    assert!(
        e.contains("surface[0].material.ior: 0.5: must lie in [1, 4]"),
        "{e}"
    );
    let e = write_and_load(with_surface("type = \"terrain\"\nroughness = 1.5"));
    assert!(e.contains("surface[0].roughness"), "{e}");
    // A good mesh builds.
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        &scene,
        with_surface("type = \"mesh\"\nfile = \"tri.obj\"\nmaterial = { type = \"mirror\" }"),
    )
    .unwrap();
    let s = load(&scene).unwrap();
    assert_eq!(s.scene.surfaces.geometry.primitives(), 1);
}

#[test]
fn phase_mistakes_name_the_key_and_table_problems_the_file_and_line() {
    let phase = |table: &str| err(&GOOD.replace("{ type = \"hg\", g = 0.5 }", table));
    assert_starts(
        &phase("{ type = \"henyey\" }"),
        "s.toml:19: medium[0].phase.type: unknown",
    );
    assert_starts(
        &phase("{ type = \"two_lobe_hg\", g1 = 1.0, g2 = 0.0, w = 0.5 }"),
        "s.toml:19: medium[0].phase.g1: g = 1: the asymmetry parameter must lie in (-1, 1)",
    );
    assert_starts(
        &phase("{ type = \"two_lobe_hg\", g1 = 0.5, g2 = -1.5, w = 0.5 }"),
        "s.toml:19: medium[0].phase.g2: g = -1.5",
    );
    assert_starts(
        &phase("{ type = \"two_lobe_hg\", g1 = 0.5, g2 = 0.0, w = 1.2 }"),
        "s.toml:19: medium[0].phase.w: w = 1.2: the weight of the first lobe must lie in [0, 1]",
    );
    assert_starts(
        &phase("{ type = \"two_lobe_hg\", g1 = 0.5, g2 = 0.0 }"),
        "s.toml:19: medium[0].phase",
    );
    assert!(phase("{ type = \"two_lobe_hg\", g1 = 0.5, g2 = 0.0 }").contains("w"));
    assert_starts(
        &phase("{ type = \"mie\", diameter = 2.0 }"),
        "s.toml:19: medium[0].phase.diameter: diameter = 2 um",
    );
    assert_starts(
        &phase("{ type = \"mie\", diameter = 60.0 }"),
        "s.toml:19: medium[0].phase.diameter: diameter = 60 um",
    );
    assert_starts(
        &phase("{ type = \"hg\", diameter = 20.0 }"),
        "s.toml:19: medium[0].phase.diameter: unknown field",
    );

    // Tables: relative to the scene file; bad ones name the table file and its line.
    let dir = tempfile::tempdir().unwrap();
    let text = GOOD.replace(
        "{ type = \"hg\", g = 0.5 }",
        "{ type = \"tabulated\", file = \"phase.txt\" }",
    );
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let table = dir.path().join("phase.txt");
    let at = format!(
        "{}:19: medium[0].phase.file: {}",
        scene.display(),
        table.display()
    );
    let e = load(&scene).unwrap_err().to_string();
    assert_starts(&e, &at);
    assert!(e.contains("No such file"), "{e}");
    std::fs::write(&table, "# mu p\n-1 1\n0 2\n1 4\n").unwrap();
    assert!(load(&scene).is_ok());
    std::fs::write(&table, "# mu p\n-1 1\n0 -2\n1 4\n").unwrap();
    assert_starts(
        &load(&scene).unwrap_err().to_string(),
        &format!("{at}:3: node 1 (cos theta = 0): value -2 must be positive and finite"),
    );
    std::fs::write(&table, "-1 1\n0 2 3\n").unwrap();
    assert_starts(&load(&scene).unwrap_err().to_string(), &format!("{at}:2: "));
    std::fs::write(&table, "-1 1\n0.5 1\n0.5 2\n").unwrap();
    let e = load(&scene).unwrap_err().to_string();
    assert_starts(&e, &format!("{at}:3: node 2"));
    assert!(e.contains("increase strictly"), "{e}");
}

/// A scene whose one light is `table`.
fn with_light(table: &str) -> String {
    let i = GOOD.find("[[light]]").unwrap();
    let j = GOOD.find("[[medium]]").unwrap();
    format!("{}[[light]]\n{table}\n\n{}", &GOOD[..i], &GOOD[j..])
}

fn err_in(text: &str, dir: &Path) -> String {
    match load_str(text, Path::new("s.toml"), dir) {
        Ok(_) => panic!("scene should fail:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_lights_name_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, w: usize, h: usize, texel: Option<f32>| {
        let mut rgba = vec![0.5f32; w * h * 4];
        if let Some(v) = texel {
            rgba[4 * (w + 1) + 1] = v;
        }
        voltrace_image::write_exr(&dir.path().join(name), w, h, &rgba).unwrap();
    };
    write("square.exr", 8, 8, None);
    write("nan.exr", 8, 4, Some(f32::NAN));
    write("negative.exr", 8, 4, Some(-1.0));
    write("infinite.exr", 8, 4, Some(f32::INFINITY));
    write("good.exr", 8, 4, None);
    let map = |file: &str| with_light(&format!("type = \"envmap\"\nfile = \"{file}\""));
    let e = err_in(&map("none.exr"), dir.path());
    assert_starts(&e, "s.toml:13: light[0].file: ");
    assert!(e.contains("none.exr: no such file"), "{e}");
    let e = err_in(&map("square.exr"), dir.path());
    assert!(
        e.starts_with("s.toml:13: light[0].file: ")
            && e.ends_with("8 x 8: a lat-long map must be twice as wide as high"),
        "{e}"
    );
    for (file, value) in [
        ("nan.exr", "NaN"),
        ("negative.exr", "-1.0"),
        ("infinite.exr", "inf"),
    ] {
        let e = err_in(&map(file), dir.path());
        assert!(
            e.starts_with("s.toml:13: light[0].file: ")
                && e.contains(file)
                && e.contains(&format!(
                    "texel (1, 1) is [0.5, {value}, 0.5]: texels must be finite and >= 0"
                )),
            "{e}"
        );
    }
    let e = err_in(
        &with_light("type = \"envmap\"\nfile = \"good.exr\"\nscale = -1"),
        dir.path(),
    );
    assert!(
        e.starts_with("s.toml:14: light[0].scale: ")
            && e.ends_with("scale -1: must be finite and >= 0"),
        "{e}"
    );
    assert!(load_str(&map("good.exr"), Path::new("s.toml"), dir.path()).is_ok());

    let spot = |angle: &str| {
        with_light(&format!(
            "type = \"spot\"\nposition = [0, 0, 2]\nto = [0, 0, 0]\nangle = {angle}"
        ))
    };
    for angle in ["0", "-5", "180.5", "nan"] {
        assert_starts(
            &err(&spot(angle)),
            &format!("s.toml:15: light[0].angle: {angle}: must be in (0, 180] degrees")
                .replace("nan:", "NaN:"),
        );
    }
    assert!(load_str(&spot("180"), Path::new("s.toml"), Path::new(".")).is_ok());
    assert_starts(
        &err(&with_light(
            "type = \"spot\"\nposition = [0, 0, 2]\nto = [0, 0, 0]\nangle = 10\nfalloff = 20",
        )),
        "s.toml:16: light[0].falloff: 20: must be in [0, angle = 10] degrees",
    );
    assert_starts(
        &err(&with_light(
            "type = \"spot\"\nposition = [0, 0, 2]\nto = [0, 0, 2]",
        )),
        "s.toml:14: light[0].to: must differ from position",
    );
    assert_starts(
        &err(&with_light("type = \"sun_sky\"\ndirection = [1, 0, -0.2]")),
        "s.toml:13: light[0].direction: the sun is 11.31 degrees below the horizon",
    );
    assert_starts(
        &err(&with_light(
            "type = \"sun_sky\"\ndirection = [1, 0, 1]\nturbidity = 20",
        )),
        "s.toml:14: light[0].turbidity: turbidity 20: the model holds for 1.7 to 10",
    );
    assert_starts(
        &err(&with_light(
            "type = \"directional\"\ndirection = [0, 0, 1]\nangle = 180",
        )),
        "s.toml:14: light[0].angle: 180: must be in [0, 180) degrees",
    );
    assert_starts(
        &err(&with_light("type = \"sky\"\ntemperature = 100")),
        "s.toml:13: light[0].temperature: 100: must be in [1000, 40000] kelvin",
    );
}
