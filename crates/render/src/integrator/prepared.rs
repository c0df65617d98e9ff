//! Pass 1 kept between renders: the light grids of the two-pass method (paper §3.2) and,
//! for P1, the diffusion solution (§4). Both depend on the media, lights and surfaces
//! only, so a camera move, a new image size or sample count re-runs pass 2 alone. This
//! is what look development (Python's `Scene.set`, the viewer) renders with.

use super::{p1::P1Solution, single_scatter::timed_light_pass, Integrator, RenderStats};
use crate::{Film, LightPass, RenderError, RenderSettings, Scene};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// What [`Integrator::prepare`] built for a scene: valid for that scene's media, lights
/// and surfaces, with any camera, image size, sample count and seed.
#[derive(Debug)]
pub struct Prepared {
    /// The integrator, light grid settings and march step it was built for.
    fingerprint: String,
    work: Work,
    /// Seconds pass 1 took (the light pass, and P1's solve).
    pub light_pass_seconds: f64,
    /// P1: seconds building and solving the diffusion system.
    pub solve_seconds: f64,
}

#[derive(Debug)]
enum Work {
    /// The path tracer keeps nothing between renders.
    Nothing,
    SingleScatter(LightPass),
    P1 {
        /// The delta-scaled scene P1 transports light in, when it differs from the
        /// scene's own media (its camera is replaced at each render).
        transport: Option<Box<Scene>>,
        pass: LightPass,
        solution: Box<P1Solution>,
    },
}

impl Integrator {
    /// Pass 1 for `scene`: the light grids (`single_scatter`, `p1`) and the P1 solve,
    /// stopping once `cancel` is set ([`RenderError::Interrupted`]). Render it with
    /// [`Integrator::render_prepared`] as long as the media, lights and surfaces stay
    /// as they are; the caller builds a new one when they change.
    pub fn prepare(
        &self,
        scene: &Scene,
        settings: &RenderSettings,
        cancel: &AtomicBool,
    ) -> Result<Prepared, RenderError> {
        settings.validate()?;
        self.check_scene(scene, settings)?;
        let fingerprint = self.fingerprint(scene, settings);
        let (work, light_pass_seconds, solve_seconds) = match self {
            Integrator::Path(_) => (Work::Nothing, 0.0, 0.0),
            Integrator::SingleScatter(_) => {
                let (pass, seconds) = timed_light_pass(scene, settings, cancel)?;
                (Work::SingleScatter(pass), seconds, 0.0)
            }
            Integrator::P1(p1) => {
                let transport = p1.transport_scene(scene);
                let (pass, seconds) =
                    timed_light_pass(&p1.lit_scene(&transport), settings, cancel)?;
                let start = Instant::now();
                let solution = p1.solve_interruptible(&transport, &pass, cancel)?;
                let solve_seconds = start.elapsed().as_secs_f64();
                let transport = match transport {
                    std::borrow::Cow::Owned(s) => Some(Box::new(s)),
                    std::borrow::Cow::Borrowed(_) => None,
                };
                let work = Work::P1 {
                    transport,
                    pass,
                    solution: Box::new(solution),
                };
                (work, seconds, solve_seconds)
            }
        };
        Ok(Prepared {
            fingerprint,
            work,
            light_pass_seconds,
            solve_seconds,
        })
    }

    /// Whether `prepared` was built by this integrator for these light grid settings
    /// and march step (for the same media and lights, which the caller knows).
    pub fn fits(&self, prepared: &Prepared, scene: &Scene, settings: &RenderSettings) -> bool {
        prepared.fingerprint == self.fingerprint(scene, settings)
    }

    /// Pass 2 of `scene` with `prepared` from [`Integrator::prepare`] of the same media,
    /// lights and surfaces: the image [`Integrator::render_interruptible`] gives,
    /// without its pass 1. The returned stats carry the prepared pass 1's timings.
    pub fn render_prepared(
        &self,
        prepared: &Prepared,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
    ) -> Result<(Film, RenderStats), RenderError> {
        self.render_prepared_progressive(
            prepared,
            scene,
            settings,
            progress,
            cancel,
            &mut |_, _| {},
        )
    }

    /// As [`Integrator::render_prepared`], calling `on_pass` after each pass of samples
    /// but the last (up to 16 passes, each a share of `spp` for every pixel) with the
    /// image of the samples done and their number: a progressive render whose last
    /// image is the whole render's. An intermediate image is unbiased but not the image
    /// a render of that many samples gives (its sub-pixel strata are spread over
    /// `spp`).
    pub fn render_prepared_progressive(
        &self,
        prepared: &Prepared,
        scene: &Scene,
        settings: &RenderSettings,
        progress: &(dyn Fn(usize) + Sync),
        cancel: &AtomicBool,
        on_pass: &mut dyn FnMut(&Film, usize),
    ) -> Result<(Film, RenderStats), RenderError> {
        settings.validate()?;
        if crate::motion::slice_count(scene, settings).is_some() {
            // Moving media: pass 1 changes from slice to slice of the shutter.
            return self.render_interruptible(scene, settings, progress, cancel);
        }
        if !self.fits(prepared, scene, settings) {
            return Err(RenderError::Settings {
                key: "render.integrator",
                message: "pass 1 was prepared for another integrator, light grid or step; \
                          prepare it again"
                    .into(),
            });
        }
        let (film, stats) = match (&prepared.work, self) {
            (Work::Nothing, Integrator::Path(i)) => {
                i.render(scene, settings, progress, cancel, on_pass)
            }
            (Work::SingleScatter(pass), Integrator::SingleScatter(i)) => {
                i.eye_pass_with(scene, settings, pass, None, progress, cancel, on_pass)
            }
            (
                Work::P1 {
                    transport,
                    pass,
                    solution,
                },
                Integrator::P1(_),
            ) => {
                let moved;
                let eye_scene = match transport {
                    Some(t) => {
                        moved = Scene {
                            camera: scene.camera,
                            ..(**t).clone()
                        };
                        &moved
                    }
                    None => scene,
                };
                let (film, stats) = super::SingleScatter.eye_pass_with(
                    eye_scene,
                    settings,
                    pass,
                    Some(solution),
                    progress,
                    cancel,
                    on_pass,
                );
                let stats = RenderStats {
                    p1_dims: Some(solution.dims()),
                    solver: Some((solution.iterations, solution.residual)),
                    ..stats
                };
                (film, stats)
            }
            _ => unreachable!("the fingerprint names the integrator"),
        };
        let coarsened = match &prepared.work {
            Work::Nothing => 0.0,
            Work::SingleScatter(pass) | Work::P1 { pass, .. } => pass.coarsened,
        };
        Ok((
            film,
            RenderStats {
                light_pass_seconds: prepared.light_pass_seconds,
                solve_seconds: prepared.solve_seconds,
                light_grid_coarsened: coarsened,
                ..stats
            },
        ))
    }

    /// The integrator with its options, the light grid settings, pass 1's step and the
    /// times moving media are shown at (pass 1 holds them where they were).
    fn fingerprint(&self, scene: &Scene, settings: &RenderSettings) -> String {
        match self {
            Integrator::Path(_) => format!("{self:?}"),
            _ => {
                let times: Vec<u32> = scene
                    .media
                    .iter()
                    .filter_map(|m| m.as_grid())
                    .filter(|m| m.velocity() != glam::Vec3::ZERO)
                    .map(|m| m.time().to_bits())
                    .collect();
                format!(
                    "{self:?} {:?} {} {times:?}",
                    settings.light_grid,
                    super::step_length(scene, settings).to_bits()
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{P1Options, PathTracer, SingleScatter, P1};
    use glam::Vec3;
    use voltrace_core::{Bounds3, DenseGrid, PhaseFunction};
    use voltrace_media::{Camera, DirectionalLight, GridMedium, Light, Medium, Projection};

    fn camera(eye: Vec3) -> Camera {
        let fov_y = 0.7;
        Camera::new(
            eye,
            Vec3::splat(0.5),
            Vec3::Z,
            Projection::Perspective { fov_y },
            1.2,
        )
        .unwrap()
    }

    /// A lumpy cloud in the unit box under a low sun.
    fn scene(phase: PhaseFunction) -> Scene {
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let grid = DenseGrid::from_fn([6, 6, 6], bounds, |p| {
            (1.0 - 2.0 * (p - Vec3::splat(0.5)).length()).max(0.0)
        })
        .unwrap();
        let m = GridMedium::new(grid.into(), 8.0, Vec3::splat(0.95), phase, None).unwrap();
        let sun = DirectionalLight {
            direction: Vec3::new(1.0, 0.3, 0.8).normalize(),
            irradiance: Vec3::splat(3.0),
            cos_half_angle: 1.0,
        };
        Scene {
            media: vec![Medium::Grid(m)],
            lights: vec![Light::Directional(sun)],
            camera: camera(Vec3::new(0.5, -1.5, 0.6)),
            background: Vec3::ZERO,
            surfaces: Default::default(),
        }
    }

    fn settings() -> RenderSettings {
        RenderSettings {
            width: 12,
            height: 10,
            spp: 2,
            ..RenderSettings::default()
        }
    }

    /// A prepared render equals the whole render, bit for bit, also after the camera
    /// moved (prepared before the move).
    fn same_as_whole_render(integrator: Integrator, phase: PhaseFunction) {
        let never = AtomicBool::new(false);
        let mut s = scene(phase);
        let prepared = integrator.prepare(&s, &settings(), &never).unwrap();
        s.camera = camera(Vec3::new(1.8, -1.0, 0.9));
        let (whole, _) = integrator
            .render_interruptible(&s, &settings(), &|_| {}, &never)
            .unwrap();
        let (again, stats) = integrator
            .render_prepared(&prepared, &s, &settings(), &|_| {}, &never)
            .unwrap();
        let mean = whole.rgb.iter().map(|c| c.x).sum::<f32>() / whole.rgb.len() as f32;
        assert!(mean > 0.003, "{}: mean {mean}", integrator.name());
        assert_eq!(whole.rgb, again.rgb, "{}", integrator.name());
        assert_eq!(stats.light_pass_seconds, prepared.light_pass_seconds);
    }

    #[test]
    fn single_scatter_prepared_equals_whole_render() {
        same_as_whole_render(
            Integrator::SingleScatter(SingleScatter),
            PhaseFunction::Isotropic,
        );
    }

    #[test]
    fn p1_prepared_equals_whole_render_with_delta_scaling() {
        // HG 0.8 is delta-scaled: the transport scene differs from the scene.
        let p1 = P1::new(P1Options::default()).unwrap();
        same_as_whole_render(
            Integrator::P1(p1),
            PhaseFunction::HenyeyGreenstein { g: 0.8 },
        );
    }

    #[test]
    fn path_prepared_equals_whole_render() {
        same_as_whole_render(
            Integrator::Path(PathTracer::default()),
            PhaseFunction::Isotropic,
        );
    }

    #[test]
    fn another_light_grid_or_integrator_is_refused() {
        let never = AtomicBool::new(false);
        let s = scene(PhaseFunction::Isotropic);
        let single = Integrator::SingleScatter(SingleScatter);
        let prepared = single.prepare(&s, &settings(), &never).unwrap();
        let mut finer = settings();
        finer.step = settings().step * 0.5;
        assert!(!single.fits(&prepared, &s, &finer));
        assert!(single.fits(&prepared, &s, &settings()));
        let path = Integrator::Path(PathTracer::default());
        let err = path
            .render_prepared(&prepared, &s, &settings(), &|_| {}, &never)
            .unwrap_err();
        assert!(err.to_string().contains("prepare it again"), "{err}");
    }
}
