//! The camera's thin lens and shutter in rendered images, through the scene file: an
//! object off the plane of focus blurs over the circle of confusion of the thin-lens
//! formula in every integrator while one on it stays sharp; a moving camera streaks a
//! small object over its speed times the shutter; and a pinhole (aperture 0) or a
//! closed shutter (0) gives the image without these keys bit for bit.
//!
//! The blur is measured by the image's second moments: an image blurred by a kernel
//! is the sharp image convolved with it, and under convolution the variances of the
//! intensity distributions add. So the blur kernel's variance along an axis is the
//! blurred image's minus the sharp image's (pixel area and the object's own size cancel),
//! and it gives the kernel's extent: r^2 / 4 for a disk of radius r (either axis), L^2
//! / 12 for a streak of length L (along it).

use glam::DVec2;
use std::path::Path;
use voltrace_render::Film;
use voltrace_scene::{job::show_frame, load_str, LoadedScene};

/// Image size (square) and the vertical field of view, degrees.
const SIZE: usize = 48;
const FOV: f64 = 30.0;

/// Samples a pixel: lens points and shutter times are drawn independently (not
/// stratified), so the blur measures carry their noise, about 0.5 / sqrt(SPP) relative.
const SPP: usize = 512;

/// Pixels per unit of the film's tangent plane: `SIZE / (2 tan(fov / 2))`.
fn pixels_per_tangent() -> f64 {
    SIZE as f64 / (2.0 * (FOV.to_radians() / 2.0).tan())
}

/// A glowing opaque tile (a pure absorber of optical depth 20 emitting Le = 1; its
/// glowing front face at y = 2, 0.1 wide) centred at x = `x`, seen from the origin
/// along +y on a black background, and `camera` (more `[camera]` keys).
fn tile(integrator: &str, x: f32, camera: &str) -> LoadedScene {
    tile_with(integrator, x, camera, "")
}

/// [`tile`] with more `[[medium]]` keys.
fn tile_with(integrator: &str, x: f32, camera: &str, medium: &str) -> LoadedScene {
    let text = format!(
        r#"
[render]
integrator = "{integrator}"
width = {SIZE}
height = {SIZE}
spp = {SPP}
p1_resolution = [8, 8, 8]

[camera]
position = [0, 0, 0]
look_at = [0, 1, 0]
fov = {FOV}
{camera}

[[medium]]
kappa = 2000.0
albedo = 0.0
emission = 1.0
density = {{ type = "constant" }}
bounds = {{ min = [{x0}, 2.0, -0.05], max = [{x1}, 2.01, 0.05] }}
{medium}
"#,
        x0 = x - 0.05,
        x1 = x + 0.05,
    );
    load_str(&text, Path::new("tile.toml"), Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn render(s: &LoadedScene) -> Film {
    s.integrator.render(&s.scene, &s.settings, &|_| {}).unwrap()
}

/// The image's intensity (red) distribution over pixel centres: its mean and its
/// variance along x and y, pixels.
fn moments(f: &Film) -> (DVec2, DVec2) {
    let (mut w, mut m1, mut m2) = (0.0, DVec2::ZERO, DVec2::ZERO);
    for y in 0..f.height {
        for x in 0..f.width {
            let i = f.pixel(x, y)[0] as f64;
            let p = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            w += i;
            m1 += i * p;
            m2 += i * p * p;
        }
    }
    assert!(w > 0.0, "the image is black");
    let mean = m1 / w;
    (mean, m2 / w - mean * mean)
}

/// The radius (pixels) of the disk whose blur turns `sharp` into `blurred`, from each
/// axis: 2 sqrt(variance added).
fn disk_radius(sharp: &Film, blurred: &Film) -> DVec2 {
    let added = moments(blurred).1 - moments(sharp).1;
    DVec2::from_array(added.max(DVec2::ZERO).to_array().map(f64::sqrt)) * 2.0
}

/// The thin lens images a point at depth `z` on a disk of radius aperture |1/z - 1/F|
/// in tangent units (the film at unit distance), for a lens focused at F.
fn circle_of_confusion(aperture: f64, focus: f64, z: f64) -> f64 {
    aperture * (1.0 / z - 1.0 / focus).abs() * pixels_per_tangent()
}

/// Off the plane of focus, in front of it and behind it, the tile blurs over the
/// circle of confusion in every integrator (the eye passes of single_scatter and p1 and
/// the path tracer all take their rays from the pixel loop); on it, it stays sharp.
///
/// Tolerances: the disk's variance is estimated from SPP = 512 independent lens samples
/// a pixel over the ~150 pixels of the blur; between the axes and the focus distances
/// the measured radius scatters by up to 1.1% (the same lens samples in every
/// integrator, hence the same scatter), and the image's total by 1%. The tile glows
/// from a layer 1/2000 deep behind its face and its 0.01-deep sides add a sliver of
/// light at its edges (the in-focus image measures a blur of 0.17 px, of an
/// expected 0). 3% of the radius (0.13 to 0.18 px) covers these, while a lens of the
/// wrong size (a diameter taken for a radius: 100% off) or a plane of focus 2% off
/// its depth (5% in the radius at F = 1.2) misses it; a tile 0.05 deep (its sides
/// 5 times larger) already measured 3 to 4% too wide.
#[test]
fn off_focus_blur_matches_the_thin_lens_circle_of_confusion_in_every_integrator() {
    let aperture = 0.2;
    for integrator in ["single_scatter", "p1", "path"] {
        let sharp = render(&tile(integrator, 0.0, ""));
        // Focused in front of the tile (r = 6.0 px) and behind it (r = 4.5 px).
        for focus in [1.2, 4.0] {
            let lens = format!("aperture = {aperture}\nfocus_distance = {focus}");
            let blurred = render(&tile(integrator, 0.0, &lens));
            let want = circle_of_confusion(aperture, focus, 2.0);
            let got = disk_radius(&sharp, &blurred);
            for r in got.to_array() {
                assert!(
                    (r - want).abs() < 0.03 * want,
                    "{integrator}, focus {focus}: blur radius {got} px, thin lens {want:.3} px"
                );
            }
            // The blur spreads the light without losing any (the tile is wholly in
            // view): the image's total stays within the sampling noise.
            let total = |f: &Film| f.rgb.iter().map(|c| c.x as f64).sum::<f64>();
            let ratio = total(&blurred) / total(&sharp);
            assert!((ratio - 1.0).abs() < 0.02, "{integrator}: total x {ratio}");
        }
        // Focused on the tile's face: sharp (0.3 px covers the sliver of its sides; an
        // unfocused lens would measure 4.5 px and more here).
        let focused = render(&tile(
            integrator,
            0.0,
            "aperture = 0.2\nfocus_distance = 2.0",
        ));
        let got = disk_radius(&sharp, &focused);
        assert!(
            got.max_element() < 0.3,
            "{integrator}: in focus, blur radius {got} px"
        );
        let peak = |f: &Film| f.rgb.iter().map(|c| c.x).fold(0.0, f32::max);
        assert!(
            (peak(&focused) / peak(&sharp) - 1.0).abs() < 0.05,
            "{integrator}: in focus, peak {} vs {}",
            peak(&focused),
            peak(&sharp)
        );
    }
}

/// Camera keyframes moving along +x at 0.5 units a frame (frame 0 at x = 0, frame 10 at
/// x = 5: two keys, a straight constant-speed path) and `shutter`, looking along +y.
fn moving(integrator: &str, shutter: &str) -> LoadedScene {
    let keys = "keyframes = [{ frame = 0, position = [0, 0, 0], look_at = [0, 1, 0] }, \
                { frame = 10, position = [5, 0, 0], look_at = [5, 1, 0] }]";
    tile(integrator, 2.5, &format!("{keys}\n{shutter}"))
}

/// Frame 5 of `s` (the camera at x = 2.5, facing the tile).
fn frame_5(mut s: LoadedScene) -> Film {
    let seed = s.settings.seed;
    show_frame(&mut s, Path::new("tile.toml"), 5, seed).unwrap();
    render(&s)
}

/// While the shutter is open the camera moves by speed x shutter = 0.5 x 0.5 = 0.25
/// units, so the tile (at depth 2) sweeps 0.25 / 2 of the tangent plane: a streak of
/// 11.2 pixels along x, none along y. A centred shutter (`0.5`) keeps the streak's
/// centre on the frame's image; `[0, 0.5]` (opening at the frame) moves it half the
/// streak against the camera's motion.
///
/// Tolerances: the streak's variance is estimated from SPP = 512 independent shutter
/// times a pixel, about 1% in its length (the path tracer's noise is the same: the
/// opaque glowing tile makes its estimate nearly deterministic per ray); 3% of the
/// length (0.34 px) and a quarter pixel for its centre cover that, while a shutter off
/// by a factor (a fraction taken for frames at another frame rate, a full frame for
/// half) or open over the wrong part of the frame (centred for `[0, 0.5]`: 2.8 px off)
/// misses.
#[test]
fn a_moving_camera_streaks_over_its_speed_times_the_shutter() {
    let want = 0.25 / 2.0 * pixels_per_tangent();
    for integrator in ["single_scatter", "path"] {
        let sharp = frame_5(moving(integrator, ""));
        for (shutter, shift) in [("shutter = 0.5", 0.0), ("shutter = [0, 0.5]", -want / 2.0)] {
            let streaked = frame_5(moving(integrator, shutter));
            let (m0, v0) = moments(&sharp);
            let (m1, v1) = moments(&streaked);
            let length = (12.0 * (v1.x - v0.x)).max(0.0).sqrt();
            assert!(
                (length - want).abs() < 0.03 * want,
                "{integrator}, {shutter}: streak {length:.3} px, speed x shutter {want:.3} px"
            );
            // Across the motion: no blur.
            assert!(
                (v1.y - v0.y).abs() < 0.05 * v0.y,
                "{integrator}, {shutter}: y variance {} vs {}",
                v1.y,
                v0.y
            );
            let moved = m1 - m0;
            assert!(
                (moved.x - shift).abs() < 0.25 && moved.y.abs() < 0.1,
                "{integrator}, {shutter}: centre moved {moved}, expected ({shift:.3}, 0)"
            );
        }
    }
}

/// A tile moving at 0.25 units a frame along +x (at x = -1.25 at frame 0, so at the
/// image centre at frame 5) under a still camera and a shutter of half a frame sweeps
/// 0.125 units at depth 2: a streak of 5.6 pixels along x centred on the frame's image,
/// none along y, in every integrator (each renders the shutter's slices,
/// `voltrace_render::SHUTTER_SLICES`). The tolerances are the camera streak's; the 16
/// stratified times add about 0.3% to the length's scatter.
#[test]
fn a_moving_medium_streaks_over_its_speed_times_the_shutter_in_every_integrator() {
    let want = 0.125 / 2.0 * pixels_per_tangent();
    for integrator in ["single_scatter", "p1", "path"] {
        let sharp = frame_5(tile(integrator, 0.0, ""));
        let streaked = frame_5(tile_with(
            integrator,
            -1.25,
            "shutter = 0.5",
            "velocity = [0.25, 0, 0]",
        ));
        let (m0, v0) = moments(&sharp);
        let (m1, v1) = moments(&streaked);
        let length = (12.0 * (v1.x - v0.x)).max(0.0).sqrt();
        assert!(
            (length - want).abs() < 0.03 * want,
            "{integrator}: streak {length:.3} px, speed x shutter {want:.3} px"
        );
        assert!(
            (v1.y - v0.y).abs() < 0.05 * v0.y,
            "{integrator}: y variance {} vs {}",
            v1.y,
            v0.y
        );
        let moved = m1 - m0;
        assert!(
            moved.x.abs() < 0.25 && moved.y.abs() < 0.1,
            "{integrator}: centre moved {moved}, expected none"
        );
    }
    // Without a shutter the frame shows the tile where it is then, sharp.
    let still = moments(&frame_5(tile_with(
        "path",
        -1.25,
        "",
        "velocity = [0.25, 0, 0]",
    )));
    let sharp = moments(&frame_5(tile("path", 0.0, "")));
    assert!(
        (still.0 - sharp.0).length() < 0.05 && (still.1.x - sharp.1.x).abs() < 0.02 * sharp.1.x
    );
}

/// Bit for bit: a pinhole (aperture 0, any focus distance) and a closed shutter
/// (shutter 0, or open == close) render what the scene without these keys renders, in
/// the path tracer (whose every random number would move were the camera to draw
/// any); and so does a shutter over keyframes that do not move.
#[test]
fn a_pinhole_and_a_closed_shutter_give_the_image_without_them() {
    let bits = |f: &Film| {
        f.rgb
            .iter()
            .map(|c| c.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    let plain = bits(&render(&tile("path", 0.0, "")));
    let pinhole = bits(&render(&tile(
        "path",
        0.0,
        "aperture = 0\nfocus_distance = 1.3",
    )));
    assert!(plain == pinhole, "aperture 0 changed the image");
    let lens = bits(&render(&tile(
        "path",
        0.0,
        "aperture = 0.2\nfocus_distance = 1.2",
    )));
    assert!(plain != lens, "the test cannot tell a lens");

    let moving_plain = bits(&frame_5(moving("path", "")));
    for closed in [
        "shutter = 0",
        "shutter = [0.3, 0.3]",
        "shutter = 0\naperture = 0",
    ] {
        assert!(
            bits(&frame_5(moving("path", closed))) == moving_plain,
            "{closed} changed the image"
        );
    }
    assert!(bits(&frame_5(moving("path", "shutter = 0.5"))) != moving_plain);

    let still = "keyframes = [{ frame = 0, position = [0, 0, 0], look_at = [0, 1, 0] }, \
                 { frame = 10, position = [0, 0, 0], look_at = [0, 1, 0] }]";
    // Frame 5 of the scene without keyframes (the frame's seed, the same camera).
    let plain = bits(&frame_5(tile("path", 0.0, "")));
    let held = bits(&frame_5(tile("path", 0.0, still)));
    assert!(held == plain);
    let shuttered = bits(&frame_5(tile(
        "path",
        0.0,
        &format!("{still}\nshutter = 0.5"),
    )));
    assert!(
        shuttered == plain,
        "a shutter on a still camera changed the image"
    );
}
