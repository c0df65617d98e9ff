//! Optional film layers (`voltrace_render::add_layers`, written as EXR layers by the CLI): the
//! depth of the first collision against its closed form in a homogeneous slab and at a
//! surface, transmittance, and the split of the image into single and multiple
//! scattering for every integrator.

use std::path::Path;
use voltrace_render::{add_layers, Film, Integrator, PathTracer, SingleScatter};
use voltrace_scene::{load_str, LoadedScene};

/// A slab z in [0, 1] of sigma_t = 2 seen straight down from z = 3, an orthographic
/// camera, and a diffuse floor at z = -1 under part of it.
fn slab(integrator: &str, extra: &str) -> LoadedScene {
    let text = format!(
        r#"
[render]
integrator = "{integrator}"
width = 12
height = 12
spp = 16
step = 0.25
p1_resolution = [16, 16, 16]

[camera]
type = "orthographic"
position = [0.5, 0.5, 3.0]
look_at = [0.5, 0.5, 0.0]
up = [0.0, 1.0, 0.0]
height = 1.2

[[light]]
type = "directional"
direction = [0.3, 0.2, 1.0]
irradiance = 2.0

[[medium]]
kappa = 2.0
albedo = 0.95
phase = {{ type = "hg", g = 0.2 }}
density = {{ type = "constant" }}
bounds = {{ min = [0, 0, 0], max = [1, 1, 1] }}
{extra}
"#
    );
    load_str(&text, Path::new("slab.toml"), Path::new(".")).unwrap()
}

fn render(s: &LoadedScene) -> Film {
    s.integrator.render(&s.scene, &s.settings, &|_| {}).unwrap()
}

/// E[t | a collision in the slab] for sigma over [d0, d0 + l].
fn slab_depth(d0: f64, l: f64, sigma: f64) -> f64 {
    let e = (-sigma * l).exp();
    d0 + 1.0 / sigma - l * e / (1.0 - e)
}

#[test]
fn depth_is_the_expected_distance_to_the_first_collision() {
    let s = slab("single_scatter", "");
    let mut film = render(&s);
    add_layers(
        &mut film,
        &["depth", "transmittance"],
        &s.integrator,
        &s.scene,
        &s.settings,
    )
    .unwrap();
    let z = film.layer("Z").unwrap();
    let t = film.layer("transmittance.Y").unwrap();
    let want = slab_depth(2.0, 1.0, 2.0);
    // Pixels over the slab (the view is 1.2 wide, the slab 1)
    let centre = 6 * 12 + 6;
    assert!(
        (z[centre] as f64 - want).abs() < 1e-3 * want,
        "depth {} vs {want}",
        z[centre]
    );
    assert!(
        (t[centre] - (-2.0f32).exp()).abs() < 1e-3,
        "T {}",
        t[centre]
    );
    for (a, tr) in film.alpha.iter().zip(t) {
        assert_eq!(*tr, 1.0 - a);
    }
    // A corner pixel misses the slab: nothing there
    assert_eq!(z[0], f32::INFINITY);
    assert_eq!(t[0], 1.0);
}

#[test]
fn depth_weighs_the_surface_behind_by_the_transmittance() {
    let s = slab(
        "single_scatter",
        r#"
[[surface]]
type = "plane"
point = [0, 0, -1]
normal = [0, 0, 1]"#,
    );
    let mut film = render(&s);
    add_layers(&mut film, &["depth"], &s.integrator, &s.scene, &s.settings).unwrap();
    let z = film.layer("Z").unwrap();
    // Outside the slab the floor is 4 away; through it, a collision with probability
    // 1 - exp(-2) at the slab's conditional mean, else the floor.
    assert!((z[0] - 4.0).abs() < 1e-5, "{}", z[0]);
    let p = 1.0 - (-2.0f64).exp();
    let want = p * slab_depth(2.0, 1.0, 2.0) + (1.0 - p) * 4.0;
    let got = z[6 * 12 + 6] as f64;
    assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
}

#[test]
fn scattering_splits_the_image_in_every_integrator() {
    for integrator in ["single_scatter", "path", "p1"] {
        let s = slab(integrator, "");
        let mut film = render(&s);
        add_layers(
            &mut film,
            &["scattering"],
            &s.integrator,
            &s.scene,
            &s.settings,
        )
        .unwrap();
        let single: Vec<&[f32]> = ["single.R", "single.G", "single.B"]
            .iter()
            .map(|c| film.layer(c).unwrap())
            .collect();
        let multiple: Vec<&[f32]> = ["multiple.R", "multiple.G", "multiple.B"]
            .iter()
            .map(|c| film.layer(c).unwrap())
            .collect();
        // RGB = single + multiple, and multiple >= 0 (up to rounding)
        let mut ms = 0.0f64;
        for (i, rgb) in film.rgb.iter().enumerate() {
            for c in 0..3 {
                let sum = single[c][i] + multiple[c][i];
                assert!(
                    (sum - rgb[c]).abs() <= 1e-6 * rgb[c].max(1.0),
                    "{integrator}"
                );
                assert!(multiple[c][i] >= -1e-6 * rgb[c].max(1.0), "{integrator}");
                ms += multiple[c][i] as f64;
            }
        }
        // The single part is the single-scattering render of the same scene
        let once = match &s.integrator {
            Integrator::Path(p) => Integrator::Path(PathTracer {
                max_depth: Some(1),
                ..*p
            }),
            _ => Integrator::SingleScatter(SingleScatter),
        };
        let reference = once.render(&s.scene, &s.settings, &|_| {}).unwrap();
        for (i, rgb) in reference.rgb.iter().enumerate() {
            assert_eq!(
                single[0][i], rgb.x,
                "{integrator}: single = the one-bounce render"
            );
        }
        if integrator == "single_scatter" {
            assert_eq!(ms, 0.0);
        } else {
            // Albedo 0.95, optical depth 2: much light scatters more than once
            let total: f64 = film.rgb.iter().map(|c| (c.x + c.y + c.z) as f64).sum();
            assert!(ms > 0.2 * total, "{integrator}: multiple {ms} of {total}");
        }
    }
}

#[test]
fn unknown_layers_are_errors() {
    let s = slab("single_scatter", "");
    let mut film = render(&s);
    let e = add_layers(
        &mut film,
        &["depth", "normals"],
        &s.integrator,
        &s.scene,
        &s.settings,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "layers: \"normals\": expected \"depth\", \"transmittance\", \"scattering\", \
         \"albedo\", \"normal\""
    );
    assert!(film.layers.is_empty(), "nothing added");
}
