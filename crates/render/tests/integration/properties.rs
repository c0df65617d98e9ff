//! Property tests (proptest) over random small scenes, in every integrator.
//!
//! `robustness.rs` renders one family of random scenes (one grid medium) with a fixed
//! seed; here proptest generates richer ones and shrinks a failure to a minimal scene:
//! up to two grid media (empty, constant, smooth, lumpy or one-spike fills, sometimes
//! rotated) mixed with up to two analytic media (homogeneous or exponential fog),
//! sigma_t from 1e-8 to 1e6, albedo 0, 1 or random RGB, isotropic, Rayleigh or
//! Henyey-Greenstein phase with g in (-0.95, 0.95), the eye inside a medium, outside,
//! or on a box face looking along it, suns (some along the axes, grazing the faces) and
//! point lights inside the media (at centres, corners and grid nodes), tiny images.
//!
//! Asserted for every scene and integrator: finite, non-negative radiance, variance
//! and alpha, alpha in [0, 1]; P1 adds to single scattering (never below it, the same
//! alpha). For scenes lit only by suns, with no emission and a black background,
//! energy bounds that follow from the transfer equation (see [`energy_bounds`]).
//!
//! Cases: 256 random scenes for each of the two main properties, 64 for the albedo-0
//! check. The runs are deterministic (a fixed proptest seed); for a longer local search
//! set `VOLTRACE_PROPTEST_CASES` (cases per property) and `VOLTRACE_PROPTEST_SEED`.

use glam::{Affine3A, Vec3};
use proptest::array::uniform3;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use rand::Rng as _;
use voltrace_core::{rng, Bounds3, DenseGrid, PhaseFunction};
use voltrace_media::{
    AnalyticMedium, Camera, DirectionalLight, GridMedium, Light, Medium, PointLight, Profile,
    Projection,
};
use voltrace_render::{
    Film, FluxLimiter, Integrator, LightGridMethod, LightGridSettings, P1Options, P1Solver,
    PathTracer, RenderSettings, Scene, SingleScatter, P1,
};

/// Cases per property unless `VOLTRACE_PROPTEST_CASES` says otherwise.
const CASES: u32 = 256;

/// How a grid's voxels are filled.
#[derive(Clone, Debug)]
enum Fill {
    /// All zeros: a medium with nothing in it.
    Empty,
    /// One value everywhere.
    Constant(f32),
    /// Uniform random values in [0, 1).
    Smooth(u64),
    /// Cubed uniform values: mostly thin, a few dense voxels.
    Lumpy(u64),
    /// Zero but for one voxel of 1 (its extinction is capped at 1e3: a large majorant
    /// over empty space costs delta tracking one null collision per 1 / sigma).
    Spike([usize; 3]),
}

#[derive(Clone, Debug)]
struct BoxSpec {
    lo: [f32; 3],
    size: [f32; 3],
}

impl BoxSpec {
    fn bounds(&self) -> Bounds3 {
        let lo = Vec3::from_array(self.lo);
        Bounds3::new(lo, lo + Vec3::from_array(self.size))
    }
}

#[derive(Clone, Debug)]
struct GridSpec {
    bounds: BoxSpec,
    dims: [usize; 3],
    fill: Fill,
    /// log10 of kappa (the densities lie in [0, 1]).
    log_kappa: f32,
    albedo: Vec3,
    phase: PhaseFunction,
    /// A rotation about an axis through the origin (axis, radians).
    rotate: Option<([f32; 3], f32)>,
}

#[derive(Clone, Debug)]
struct FogSpec {
    bounds: BoxSpec,
    /// log10 of sigma0.
    log_sigma: f32,
    /// Exponential profile: base as a fraction of the box height from its floor, and
    /// the scale height as a fraction of the box height.
    exponential: Option<(f32, f32)>,
    albedo: Vec3,
    phase: PhaseFunction,
}

#[derive(Clone, Debug)]
enum EyeSpec {
    /// Inside medium `medium` (modulo the count) at fractions of its box, looking along
    /// `dir`.
    Inside {
        medium: usize,
        at: [f32; 3],
        dir: [f32; 3],
    },
    /// Outside every box, `dist` box diagonals from their centre along `dir`, looking
    /// at the centre.
    Outside { dir: [f32; 3], dist: f32 },
    /// In the plane of one face of a medium's box (`axis`, low or high side), looking
    /// along the face from outside it; `at` places the view across the face.
    Grazing {
        medium: usize,
        axis: usize,
        high: bool,
        along: usize,
        at: f32,
    },
}

#[derive(Clone, Debug)]
enum PointAt {
    /// A medium's box centre.
    Centre(usize),
    /// A corner of a medium's box.
    Corner(usize, usize),
    /// A cell centre (grid node) of a grid medium, or a fraction of an analytic box.
    Node(usize, [usize; 3]),
    /// Anywhere near the media.
    Free([f32; 3]),
}

#[derive(Clone, Debug)]
enum LightSpec {
    Sun { dir: [f32; 3], irradiance: [f32; 3] },
    Point { at: PointAt, intensity: [f32; 3] },
}

#[derive(Clone, Debug)]
struct SceneSpec {
    grids: Vec<GridSpec>,
    fogs: Vec<FogSpec>,
    eye: EyeSpec,
    ortho: Option<f32>,
    fov: f32,
    lights: Vec<LightSpec>,
    background: f32,
    settings: SettingsSpec,
}

#[derive(Clone, Debug)]
struct SettingsSpec {
    width: usize,
    height: usize,
    spp: usize,
    seed: u64,
    step: f32,
    min_transmittance: f32,
    march: bool,
    light_grid_resolution: Option<[usize; 3]>,
    max_depth: Option<u32>,
    rr_depth: u32,
    p1_variant: usize,
}

// ---------------------------------------------------------------------------------
// Strategies

fn box_spec() -> impl Strategy<Value = BoxSpec> {
    (uniform3(-1.0f32..0.5), uniform3(0.05f32..2.0)).prop_map(|(lo, size)| BoxSpec { lo, size })
}

fn albedo() -> impl Strategy<Value = Vec3> {
    prop_oneof![
        Just(Vec3::ZERO),
        Just(Vec3::ONE),
        uniform3(0.0f32..=1.0).prop_map(Vec3::from_array),
    ]
}

fn phase() -> impl Strategy<Value = PhaseFunction> {
    prop_oneof![
        Just(PhaseFunction::Isotropic),
        Just(PhaseFunction::Rayleigh),
        (-0.95f32..0.95).prop_map(|g| PhaseFunction::HenyeyGreenstein { g }),
    ]
}

fn fill() -> impl Strategy<Value = Fill> {
    prop_oneof![
        1 => Just(Fill::Empty),
        1 => (0.0f32..=1.0).prop_map(Fill::Constant),
        2 => any::<u64>().prop_map(Fill::Smooth),
        2 => any::<u64>().prop_map(Fill::Lumpy),
        1 => uniform3(0usize..10).prop_map(Fill::Spike),
    ]
}

fn grid_spec() -> impl Strategy<Value = GridSpec> {
    (
        box_spec(),
        uniform3(1usize..10),
        fill(),
        -8.0f32..6.0,
        albedo(),
        phase(),
        prop::option::weighted(0.2, (uniform3(-1.0f32..1.0), -3.2f32..3.2)),
    )
        .prop_map(
            |(bounds, dims, fill, log_kappa, albedo, phase, rotate)| GridSpec {
                bounds,
                dims,
                fill,
                log_kappa,
                albedo,
                phase,
                rotate,
            },
        )
}

fn fog_spec() -> impl Strategy<Value = FogSpec> {
    (
        box_spec(),
        -8.0f32..4.0,
        prop::option::of((0.0f32..=1.0, 0.25f32..2.0)),
        albedo(),
        phase(),
    )
        .prop_map(|(bounds, log_sigma, exponential, albedo, phase)| FogSpec {
            bounds,
            log_sigma,
            exponential,
            albedo,
            phase,
        })
}

fn eye_spec() -> impl Strategy<Value = EyeSpec> {
    prop_oneof![
        (0usize..4, uniform3(0.05f32..0.95), uniform3(-1.0f32..1.0))
            .prop_map(|(medium, at, dir)| EyeSpec::Inside { medium, at, dir }),
        (uniform3(-1.0f32..1.0), 0.8f32..3.0)
            .prop_map(|(dir, dist)| EyeSpec::Outside { dir, dist }),
        (0usize..4, 0usize..3, any::<bool>(), 0usize..2, 0.0f32..=1.0).prop_map(
            |(medium, axis, high, along, at)| EyeSpec::Grazing {
                medium,
                axis,
                high,
                along,
                at,
            }
        ),
    ]
}

fn sun() -> impl Strategy<Value = LightSpec> {
    let axis = (0usize..3, any::<bool>()).prop_map(|(a, up)| {
        let mut d = [0.0; 3];
        d[a] = if up { 1.0 } else { -1.0 };
        d
    });
    (
        prop_oneof![uniform3(-1.0f32..1.0), axis],
        uniform3(0.0f32..3.0),
    )
        .prop_map(|(dir, irradiance)| LightSpec::Sun { dir, irradiance })
}

fn light() -> impl Strategy<Value = LightSpec> {
    let at = prop_oneof![
        (0usize..4).prop_map(PointAt::Centre),
        (0usize..4, 0usize..8).prop_map(|(m, c)| PointAt::Corner(m, c)),
        (0usize..4, uniform3(0usize..10)).prop_map(|(m, n)| PointAt::Node(m, n)),
        uniform3(-2.0f32..2.5).prop_map(PointAt::Free),
    ];
    prop_oneof![
        sun(),
        (at, uniform3(0.0f32..1.0)).prop_map(|(at, intensity)| LightSpec::Point { at, intensity }),
    ]
}

fn settings_spec() -> impl Strategy<Value = SettingsSpec> {
    (
        (1usize..=6, 1usize..=6, 1usize..=4, any::<u64>()),
        (
            0.1f32..2.0,
            prop_oneof![Just(0.0f32), Just(1e-4), Just(0.3)],
            any::<bool>(),
            prop::option::weighted(0.3, uniform3(2usize..12)),
        ),
        (prop::option::of(1u32..=4), 0u32..=6, 0usize..3),
    )
        .prop_map(
            |(
                (width, height, spp, seed),
                (step, min_transmittance, march, light_grid_resolution),
                (max_depth, rr_depth, p1_variant),
            )| SettingsSpec {
                width,
                height,
                spp,
                seed,
                step,
                min_transmittance,
                march,
                light_grid_resolution,
                max_depth,
                rr_depth,
                p1_variant,
            },
        )
}

/// Media: up to two grids and two fogs, at least one medium; one lone grid (the P1
/// case) a third of the time.
fn media() -> impl Strategy<Value = (Vec<GridSpec>, Vec<FogSpec>)> {
    prop_oneof![
        1 => grid_spec().prop_map(|g| (vec![g], vec![])),
        2 => (
            prop::collection::vec(grid_spec(), 0..=2),
            prop::collection::vec(fog_spec(), 0..=2),
        )
            .prop_filter("at least one medium", |(g, f)| !g.is_empty() || !f.is_empty()),
    ]
}

/// Any scene: suns and point lights, any background.
fn any_scene() -> impl Strategy<Value = SceneSpec> {
    (
        media(),
        eye_spec(),
        prop::option::weighted(0.3, 0.01f32..2.0),
        0.2f32..2.5,
        prop::collection::vec(light(), 0..=3),
        prop_oneof![Just(0.0f32), 0.0f32..1.0],
        settings_spec(),
    )
        .prop_map(
            |((grids, fogs), eye, ortho, fov, lights, background, settings)| SceneSpec {
                grids,
                fogs,
                eye,
                ortho,
                fov,
                lights,
                background,
                settings,
            },
        )
}

/// A scene for the energy bounds: one to three suns, a black background.
fn sunlit_scene() -> impl Strategy<Value = SceneSpec> {
    (any_scene(), prop::collection::vec(sun(), 1..=3)).prop_map(|(mut s, suns)| {
        s.lights = suns;
        s.background = 0.0;
        s
    })
}

// ---------------------------------------------------------------------------------
// Building the scene

fn grid_medium(g: &GridSpec) -> Medium {
    let bounds = g.bounds.bounds();
    let n = g.dims.iter().product::<usize>();
    let mut kappa = 10f32.powf(g.log_kappa);
    let values: Vec<f32> = match g.fill {
        Fill::Empty => vec![0.0; n],
        Fill::Constant(v) => vec![v; n],
        Fill::Smooth(seed) => {
            let mut r = rng::stream(seed, &[]);
            (0..n).map(|_| r.gen_range(0.0..1.0f32)).collect()
        }
        Fill::Lumpy(seed) => {
            let mut r = rng::stream(seed, &[]);
            (0..n).map(|_| r.gen_range(0.0..1.0f32).powi(3)).collect()
        }
        Fill::Spike(at) => {
            kappa = kappa.min(1e3);
            let [i, j, k] = [0, 1, 2].map(|a| at[a] % g.dims[a]);
            let mut v = vec![0.0; n];
            v[i + g.dims[0] * (j + g.dims[1] * k)] = 1.0;
            v
        }
    };
    let grid = DenseGrid::new(g.dims, values, bounds).unwrap();
    let transform = g.rotate.and_then(|(axis, angle)| {
        let axis = Vec3::from_array(axis).try_normalize()?;
        Some(Affine3A::from_axis_angle(axis, angle))
    });
    Medium::Grid(GridMedium::new(grid.into(), kappa, g.albedo, g.phase.clone(), transform).unwrap())
}

fn fog_medium(f: &FogSpec) -> Medium {
    let bounds = f.bounds.bounds();
    let profile = match f.exponential {
        None => Profile::Constant,
        Some((base, h)) => Profile::Exponential {
            base: bounds.min.z + base * f.bounds.size[2],
            scale_height: h * f.bounds.size[2],
        },
    };
    let sigma0 = 10f32.powf(f.log_sigma);
    Medium::Analytic(
        AnalyticMedium::new(bounds, sigma0, profile, f.albedo, f.phase.clone()).unwrap(),
    )
}

/// An up vector not parallel to `forward`.
fn up_for(forward: Vec3) -> Vec3 {
    if forward.normalize().z.abs() > 0.9 {
        Vec3::Y
    } else {
        Vec3::Z
    }
}

fn build(spec: &SceneSpec) -> (Scene, RenderSettings) {
    let mut media: Vec<Medium> = spec.grids.iter().map(grid_medium).collect();
    media.extend(spec.fogs.iter().map(fog_medium));
    let boxes: Vec<Bounds3> = media.iter().map(|m| m.world_bounds()).collect();
    let all = boxes.iter().skip(1).fold(boxes[0], |a, b| a.union(b));
    let pick = |i: usize| boxes[i % boxes.len()];

    // The eye.
    let (eye, target, up) = match spec.eye {
        EyeSpec::Inside { medium, at, dir } => {
            let b = pick(medium);
            let eye = b.min + b.extent() * Vec3::from_array(at);
            let dir = Vec3::from_array(dir).try_normalize().unwrap_or(Vec3::Y);
            (eye, eye + dir, up_for(dir))
        }
        EyeSpec::Outside { dir, dist } => {
            let dir = Vec3::from_array(dir).try_normalize().unwrap_or(-Vec3::Y);
            let c = all.center();
            let eye = c + dir * (0.5 + dist) * all.extent().length();
            (eye, c, up_for(-dir))
        }
        EyeSpec::Grazing {
            medium,
            axis,
            high,
            along,
            at,
        } => {
            // The face plane x[axis] = const; look along axis `b` from outside the box,
            // with `c` the third axis placed at `at` across the face.
            let bx = pick(medium);
            let b = (axis + 1 + along) % 3;
            let c = 3 - axis - b;
            let mut eye = Vec3::ZERO;
            eye[axis] = if high { bx.max[axis] } else { bx.min[axis] };
            eye[b] = bx.min[b] - 0.5 * bx.extent()[b];
            eye[c] = bx.min[c] + at * bx.extent()[c];
            let mut view = Vec3::ZERO;
            view[b] = 1.0;
            let mut up = Vec3::ZERO;
            up[axis] = 1.0;
            (eye, eye + view, up)
        }
    };
    let s = &spec.settings;
    let aspect = s.width as f32 / s.height as f32;
    let projection = match spec.ortho {
        Some(height) => Projection::Orthographic {
            height: height * all.extent().max_element(),
        },
        None => Projection::Perspective { fov_y: spec.fov },
    };
    let camera = Camera::new(eye, target, up, projection, aspect).unwrap();

    // Lights.
    let node = |m: usize, n: [usize; 3]| -> Vec3 {
        let b = pick(m);
        let dims = spec
            .grids
            .get(m % media.len())
            .map_or([4, 4, 4], |g| g.dims);
        let f = Vec3::new(
            ((n[0] % dims[0]) as f32 + 0.5) / dims[0] as f32,
            ((n[1] % dims[1]) as f32 + 0.5) / dims[1] as f32,
            ((n[2] % dims[2]) as f32 + 0.5) / dims[2] as f32,
        );
        b.min + b.extent() * f
    };
    let lights = spec
        .lights
        .iter()
        .map(|l| match l {
            LightSpec::Sun { dir, irradiance } => Light::Directional(DirectionalLight {
                direction: Vec3::from_array(*dir).try_normalize().unwrap_or(Vec3::Z),
                irradiance: Vec3::from_array(*irradiance),
                cos_half_angle: 1.0,
            }),
            LightSpec::Point { at, intensity } => {
                let position = match *at {
                    PointAt::Centre(m) => pick(m).center(),
                    PointAt::Corner(m, c) => {
                        let b = pick(m);
                        Vec3::new(
                            if c & 1 == 0 { b.min.x } else { b.max.x },
                            if c & 2 == 0 { b.min.y } else { b.max.y },
                            if c & 4 == 0 { b.min.z } else { b.max.z },
                        )
                    }
                    PointAt::Node(m, n) => node(m, n),
                    PointAt::Free(p) => Vec3::from_array(p),
                };
                Light::Point(PointLight {
                    position,
                    intensity: Vec3::from_array(*intensity),
                })
            }
        })
        .collect();

    let settings = RenderSettings {
        width: s.width,
        height: s.height,
        spp: s.spp,
        seed: s.seed,
        step: s.step,
        min_transmittance: s.min_transmittance,
        light_grid: LightGridSettings {
            method: if s.march {
                LightGridMethod::March
            } else {
                LightGridMethod::Columns
            },
            // At least 16 cells per axis either way; keeps analytic boxes (128 cells
            // along their longest side at scale 1) small.
            scale: Some(0.125),
            resolution: s.light_grid_resolution,
            ..LightGridSettings::default()
        },
        ..RenderSettings::default()
    };
    let scene = Scene {
        media,
        lights,
        camera,
        background: Vec3::splat(spec.background),
        surfaces: Default::default(),
    };
    (scene, settings)
}

/// The P1 integrator, where the scene has exactly one medium and it is a grid.
fn p1_for(spec: &SceneSpec) -> Option<Integrator> {
    (spec.grids.len() == 1 && spec.fogs.is_empty()).then(|| {
        let (solver, flux_limiter) = match spec.settings.p1_variant {
            0 => (P1Solver::ConjugateGradient, FluxLimiter::LevermorePomraning),
            1 => (P1Solver::ConjugateGradient, FluxLimiter::None),
            _ => (P1Solver::Sor, FluxLimiter::LevermorePomraning),
        };
        Integrator::P1(
            P1::new(P1Options {
                solver,
                flux_limiter,
                max_iterations: 20_000,
                ..P1Options::default()
            })
            .unwrap(),
        )
    })
}

// ---------------------------------------------------------------------------------
// Properties

fn render(i: &Integrator, scene: &Scene, s: &RenderSettings) -> Result<Film, TestCaseError> {
    i.render(scene, s, &|_| {})
        .map_err(|e| TestCaseError::fail(format!("{}: {e}", i.name())))
}

/// Finite, non-negative radiance and variance; alpha in [0, 1]; the film's size.
fn check_film(name: &str, f: &Film, s: &RenderSettings) -> Result<(), TestCaseError> {
    let n = s.width * s.height;
    prop_assert!(f.width == s.width && f.height == s.height);
    prop_assert!(f.rgb.len() == n && f.alpha.len() == n);
    for (i, (c, a)) in f.rgb.iter().zip(&f.alpha).enumerate() {
        prop_assert!(
            c.is_finite() && c.cmpge(Vec3::ZERO).all(),
            "{name}: pixel {i} radiance {c}"
        );
        prop_assert!(
            a.is_finite() && (0.0..=1.0).contains(a),
            "{name}: pixel {i} alpha {a}"
        );
    }
    if let Some(v) = &f.variance {
        prop_assert!(v.len() == n);
        for (i, v) in v.iter().enumerate() {
            prop_assert!(
                v.is_finite() && v.cmpge(Vec3::ZERO).all(),
                "{name}: pixel {i} variance {v}"
            );
        }
    }
    Ok(())
}

fn config(cases: u32) -> Config {
    let cases = std::env::var("VOLTRACE_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        // Shrinking re-renders; a failing case is reported after at most this many.
        max_shrink_iters: 256,
        failure_persistence: None,
        ..Config::default()
    }
}

/// A runner for `cases` cases with a fixed seed, or `VOLTRACE_PROPTEST_SEED` (an
/// integer) for a different search.
fn runner(cases: u32) -> TestRunner {
    let rng = match std::env::var("VOLTRACE_PROPTEST_SEED") {
        Ok(seed) => {
            let seed: u64 = seed.parse().expect("VOLTRACE_PROPTEST_SEED: an integer");
            let mut bytes = [0u8; 32];
            bytes[..8].copy_from_slice(&seed.to_le_bytes());
            TestRng::from_seed(RngAlgorithm::ChaCha, &bytes)
        }
        Err(_) => TestRng::deterministic_rng(RngAlgorithm::ChaCha),
    };
    TestRunner::new_with_rng(config(cases), rng)
}

/// Runs `property` on `cases` scenes from `strategy`.
fn run(
    cases: u32,
    strategy: impl Strategy<Value = SceneSpec>,
    property: impl Fn(&SceneSpec) -> Result<(), TestCaseError>,
) {
    if let Err(e) = runner(cases).run(&strategy, |spec| property(&spec)) {
        panic!("{e}");
    }
}

#[test]
fn random_scenes_give_sane_images_in_every_integrator() {
    run(CASES, any_scene(), |spec| {
        let (scene, s) = build(spec);
        let ss = render(&Integrator::SingleScatter(SingleScatter), &scene, &s)?;
        check_film("single_scatter", &ss, &s)?;
        prop_assert!(ss.variance.is_none());

        let path = Integrator::Path(PathTracer {
            max_depth: spec.settings.max_depth,
            rr_depth: spec.settings.rr_depth,
            ..PathTracer::default()
        });
        let pt = render(&path, &scene, &s)?;
        check_film("path", &pt, &s)?;
        prop_assert!(pt.variance.is_some());
        // The path tracer's alpha counts camera rays that collide: k / spp.
        for a in &pt.alpha {
            let k = a * s.spp as f32;
            prop_assert!(
                (k - k.round()).abs() < 1e-4,
                "path alpha {a} at {} spp",
                s.spp
            );
        }

        if let Some(p1) = p1_for(spec) {
            let f = render(&p1, &scene, &s)?;
            check_film("p1", &f, &s)?;
            // P1 = the same eye march with a non-negative multiple-scattering term
            // added to the source: the same alpha, and never less light. A forward-peaked
            // medium is marched delta-scaled (docs/THEORY.md §5.9): its transmittance is
            // the same up to rounding and where the unscaled march stopped.
            let scaled = match (&p1, &scene.media[..]) {
                (Integrator::P1(p1), [_]) => {
                    matches!(p1.transport_scene(&scene), std::borrow::Cow::Owned(_))
                }
                _ => false,
            };
            if scaled {
                let slack = 1e-5 + 2.0 * s.min_transmittance;
                for (a, b) in f.alpha.iter().zip(&ss.alpha) {
                    prop_assert!((a - b).abs() <= slack, "p1 alpha {a}, single_scatter {b}");
                }
            } else {
                prop_assert!(f.alpha == ss.alpha, "p1 alpha differs from single_scatter");
            }
            for (i, (a, b)) in f.rgb.iter().zip(&ss.rgb).enumerate() {
                prop_assert!(
                    a.cmpge(*b * (1.0 - 1e-5) - Vec3::splat(1e-30)).all(),
                    "pixel {i}: p1 {a} < single_scatter {b}"
                );
            }
        }
        Ok(())
    });
}

/// The most a phase function takes over all angles: isotropic 1/(4 pi), Rayleigh
/// 3/(8 pi) (at cos = +-1), Henyey-Greenstein (1 + |g|) / ((1 - |g|)^2 4 pi) (at
/// cos = sign g); evaluated by the implementation at both ends, plus 1e-4 for rounding.
fn phase_max(p: &PhaseFunction) -> f32 {
    p.eval_cos(1.0).max(p.eval_cos(-1.0)) * (1.0 + 1e-4)
}

/// Energy bounds for a scene lit only by suns of total irradiance E (per channel), with
/// no emission and a black background. Let p_max be the largest phase value of any
/// medium and `a` the largest albedo (per channel). Write the radiance along an eye
/// ray as a sum of scattering orders, L = sum_n L_n, with
///
/// ```text
/// L_1(x, w)     = int_0^s T(t) sigma_s(t) sum_i p(w, d_i) E_i T_i(t) dt
/// L_{n+1}(x, w) = int_0^s T(t) sigma_s(t) int p(w, w') L_n(x_t, w') dw' dt
/// ```
///
/// Since sigma_s <= a sigma_t, T_i <= 1, int p dw' = 1 and int T sigma_t dt = 1 - T(s):
///
/// ```text
/// L_1 <= a p_max E (1 - T),   L_{n+1} <= a sup L_n (1 - T)
/// ```
///
/// so sup L_n <= a^n p_max E, the first k orders give at most
/// p_max E (a + ... + a^k) (1 - T), and all orders at most p_max E a / (1 - a) for
/// a < 1. (For a = 1 no bound holds without the geometry: a thick conservative
/// cloud stores light, e.g. about 5 E / (4 pi) deep in an isotropic half-space.)
///
/// The estimators obey these sample by sample, which makes the checks exact:
/// - the two-pass renderer's step `T0 [J0 (1 - e^-a) + (J1 - J0) w1]`, 0 <= w1 <= 1 - e^-a,
///   is at most max J (T0 - T1) with J <= a p_max E: a pixel is at most
///   a p_max E alpha (plus f32 rounding of 1 - T near 1);
/// - the path tracer without Russian roulette keeps throughput <= a^n after n
///   collisions and ratio tracking <= 1, and a camera ray that escapes unscattered adds
///   nothing: with max_depth k a pixel is at most p_max E (a + ... + a^k) alpha;
/// - unlimited depth with Russian roulette is unbiased for L, so the film's mean must
///   lie below p_max E a / (1 - a) up to its standard error.
fn energy_bounds(spec: &SceneSpec, k: u32) -> Result<(), TestCaseError> {
    let (scene, s) = build(spec);
    let e: Vec3 = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Directional(d) => d.irradiance,
            _ => unreachable!("suns only"),
        })
        .sum();
    let p_max = scene
        .media
        .iter()
        .map(|m| phase_max(m.phase()))
        .fold(0.0f32, f32::max);
    let a = spec
        .grids
        .iter()
        .map(|g| g.albedo)
        .chain(spec.fogs.iter().map(|f| f.albedo))
        .fold(Vec3::ZERO, Vec3::max);
    let orders = |k: u32| (1..=k).map(|n| a.powf(n as f32)).sum::<Vec3>();

    // Single scattering: L <= a p_max E alpha.
    let ss = render(&Integrator::SingleScatter(SingleScatter), &scene, &s)?;
    check_film("single_scatter", &ss, &s)?;
    let bound = a * e * p_max;
    for (i, (c, al)) in ss.rgb.iter().zip(&ss.alpha).enumerate() {
        let b = bound * ((al * (1.0 + 1e-4)) + 1e-4);
        prop_assert!(
            c.cmple(b).all(),
            "single_scatter pixel {i}: {c} > a p_max E (alpha + 1e-4) = {b} (alpha {al})"
        );
    }

    // The first k orders, without Russian roulette: L <= p_max E (a + .. + a^k) alpha.
    let pt = render(
        &Integrator::Path(PathTracer {
            max_depth: Some(k),
            rr_depth: 1000,
            ..PathTracer::default()
        }),
        &scene,
        &s,
    )?;
    check_film("path", &pt, &s)?;
    let bound = orders(k) * e * p_max;
    for (i, (c, al)) in pt.rgb.iter().zip(&pt.alpha).enumerate() {
        let b = bound * al * (1.0 + 1e-4);
        prop_assert!(
            c.cmple(b).all(),
            "path (max_depth {k}) pixel {i}: {c} > p_max E (a + .. + a^k) alpha = {b}"
        );
    }

    // All orders: the film mean within 5 standard errors of p_max E a / (1 - a).
    let pt = render(&Integrator::Path(PathTracer::default()), &scene, &s)?;
    check_film("path", &pt, &s)?;
    let n = pt.rgb.len() as f64;
    let var = pt.variance.as_ref().unwrap();
    for c in 0..3 {
        if a[c] >= 1.0 {
            continue;
        }
        let mean = pt.rgb.iter().map(|p| p[c] as f64).sum::<f64>() / n;
        let se = var.iter().map(|v| v[c] as f64).sum::<f64>().sqrt() / n;
        let b = (p_max * e[c]) as f64 * a[c] as f64 / (1.0 - a[c] as f64);
        prop_assert!(
            mean <= b * (1.0 + 1e-4) + 5.0 * se + 1e-12,
            "path channel {c}: film mean {mean} +- {se} > p_max E a / (1 - a) = {b}"
        );
    }

    // P1 has no such bound (it approximates every order at once); it is only sane.
    if let Some(p1) = p1_for(spec) {
        check_film("p1", &render(&p1, &scene, &s)?, &s)?;
    }
    Ok(())
}

#[test]
fn sunlit_media_obey_energy_bounds() {
    let strategy = (sunlit_scene(), 1u32..=3);
    if let Err(e) = runner(CASES).run(&strategy, |(spec, k)| energy_bounds(&spec, k)) {
        panic!("{e}");
    }
}

#[test]
fn zero_albedo_scatters_nothing() {
    // The bound above at a = 0, in every integrator: a black image under any lights.
    run(CASES / 4, any_scene(), |spec| {
        let mut spec = spec.clone();
        spec.background = 0.0;
        spec.grids.iter_mut().for_each(|g| g.albedo = Vec3::ZERO);
        spec.fogs.iter_mut().for_each(|f| f.albedo = Vec3::ZERO);
        let (scene, s) = build(&spec);
        let mut integrators = vec![
            Integrator::SingleScatter(SingleScatter),
            Integrator::Path(PathTracer::default()),
        ];
        integrators.extend(p1_for(&spec));
        for i in &integrators {
            let f = render(i, &scene, &s)?;
            prop_assert!(
                f.rgb.iter().all(|c| *c == Vec3::ZERO),
                "{}: light from a medium that scatters nothing",
                i.name()
            );
        }
        Ok(())
    });
}
