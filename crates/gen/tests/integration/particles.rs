//! Particle systems against closed forms: emission counts, ballistic flight, drag,
//! buoyancy with cooling, emitter trails, determinism and the particle limit.

use voltrace_core::{Bounds3, Vec3};
use voltrace_gen::particles::{
    CurlNoise, Emitter, EmitterShape, Particle, ParticleSystem, SplatGrid, VelocitySpread,
};
use voltrace_gen::GenError;

fn grid() -> SplatGrid {
    SplatGrid {
        bounds: Bounds3::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, 1.0, 2.0)),
        dims: [16, 16, 16],
    }
}

/// A system whose only emitter makes exactly one particle, at `birth` seconds, at `x0`
/// with velocity `v0` and temperature `t0`, living 100 s.
fn one_particle(x0: Vec3, v0: Vec3, t0: f32, birth: f64) -> ParticleSystem {
    let mut e = Emitter::new(EmitterShape::Point { center: x0 }, 100.0);
    // Particle 0 is born at start + 1 / (2 rate); stop before particle 1.
    e.start = birth - 0.005;
    e.stop = birth + 0.005;
    e.velocity = v0;
    e.temperature = [t0; 2];
    e.lifetime = [100.0; 2];
    let mut s = ParticleSystem::new(grid());
    s.emitters.push(e);
    s.dt = 0.05;
    s.substeps = 3;
    s
}

/// The single particle at each of frames `0..frames`, with the time.
fn trajectory(s: &ParticleSystem, frames: usize) -> Vec<(f64, Particle)> {
    let mut out = Vec::new();
    let mut sim = s.simulation().unwrap();
    for frame in 0..frames {
        sim.advance_to(frame).unwrap();
        if let [p] = sim.particles() {
            out.push((sim.time(), *p));
        }
    }
    out
}

#[test]
fn emission_count_is_rate_times_time() {
    let mut s = ParticleSystem::new(grid());
    let mut e = Emitter::new(
        EmitterShape::Disk {
            center: Vec3::new(0.0, 0.0, 0.2),
            normal: Vec3::Z,
            radius: 0.3,
        },
        123.4,
    );
    e.lifetime = [50.0; 2];
    e.start = 0.1;
    s.emitters.push(e);
    s.dt = 1.0 / 30.0;
    s.substeps = 2;
    let mut sim = s.simulation().unwrap();
    for frame in 1..=45 {
        sim.step_frame().unwrap();
        let t = frame as f64 / 30.0;
        let expected = 123.4 * (t - 0.1).max(0.0);
        let live = sim.particles().len() as f64;
        assert!(
            (live - expected).abs() <= 1.0,
            "frame {frame}: {live} particles, expected {expected:.2}"
        );
        assert_eq!(sim.emitted() as f64, live, "none has died yet");
    }
}

#[test]
fn particles_die_after_their_lifetime() {
    let mut s = ParticleSystem::new(grid());
    let mut e = Emitter::new(
        EmitterShape::Point {
            center: Vec3::ONE * 0.5,
        },
        200.0,
    );
    e.lifetime = [0.5, 0.5];
    s.emitters.push(e);
    s.substeps = 4;
    let particles = s.particles_at(48).unwrap();
    // Steady state: those born in the last lifetime, give or take one substep's worth.
    let n = particles.len() as f64;
    let h = s.substep_length();
    assert!((n - 100.0).abs() <= 200.0 * h + 1.0, "{n} live");
    assert!(particles.iter().all(|p| p.age <= p.lifetime));
}

#[test]
fn ballistic_flight_matches_the_closed_form() {
    let g = Vec3::new(0.3, 0.0, -9.81);
    let (x0, v0) = (Vec3::new(-0.5, 0.2, 0.1), Vec3::new(1.0, -0.5, 6.0));
    let birth = 0.1234;
    let mut s = one_particle(x0, v0, 300.0, birth);
    s.forces.gravity = g;
    let traj = trajectory(&s, 24);
    assert_eq!(traj.len(), 21, "alive from frame 3 on");
    for (t, p) in traj {
        // The integrator is exact for constant forces: only f32 rounding remains.
        let tau = (t - birth) as f32;
        let x = x0 + v0 * tau + 0.5 * g * tau * tau;
        let v = v0 + g * tau;
        assert!(
            (p.position - x).length() < 2e-5,
            "t = {t}: {:?} vs {x:?}",
            p.position
        );
        assert!(
            (p.velocity - v).length() < 2e-5,
            "t = {t}: {:?} vs {v:?}",
            p.velocity
        );
        assert!((p.age - tau).abs() < 1e-5);
    }
}

#[test]
fn drag_relaxes_velocity_to_the_wind_exponentially() {
    let (k, wind, g) = (2.5f32, Vec3::new(1.0, -0.5, 0.0), Vec3::new(0.0, 0.0, -1.0));
    let (x0, v0) = (Vec3::new(0.0, 0.0, 1.0), Vec3::new(-2.0, 0.0, 3.0));
    let birth = 0.07;
    let mut s = one_particle(x0, v0, 300.0, birth);
    s.forces.drag = k;
    s.forces.wind = wind;
    s.forces.gravity = g;
    // Terminal velocity: the wind plus the gravity balanced by the drag.
    let vt = wind + g / k;
    let traj = trajectory(&s, 30);
    for (t, p) in &traj {
        let tau = (t - birth) as f32;
        let e = (-k * tau).exp();
        let v = vt + (v0 - vt) * e;
        let x = x0 + vt * tau + (v0 - vt) * (1.0 - e) / k;
        assert!(
            (p.velocity - v).length() < 2e-5,
            "t = {t}: {:?} vs {v:?}",
            p.velocity
        );
        assert!(
            (p.position - x).length() < 2e-5,
            "t = {t}: {:?} vs {x:?}",
            p.position
        );
    }
    // The rate itself: the velocity excess falls by e^-k per second.
    let (ta, a) = traj[5];
    let (tb, b) = traj[25];
    let rate = ((a.velocity - vt).length() / (b.velocity - vt).length()).ln() / (tb - ta) as f32;
    assert!(
        (rate - k).abs() < 1e-3,
        "relaxation rate {rate} vs drag {k}"
    );
}

#[test]
fn buoyancy_lifts_hot_gas_as_it_cools() {
    // No drag: dv/dt = B (T - Ta) / Ta with T - Ta = dT0 e^(-c t), so
    // v_z = B dT0 / (Ta c) (1 - e^(-c t)) and z = z0 + B dT0 / (Ta c) (t - (1 - e^(-c t)) / c).
    let (b, ta, t0, c) = (2.0f64, 300.0f64, 1500.0f64, 1.5f64);
    let birth = 0.0101;
    let run = |temperature: f32, substeps: u32| {
        let mut s = one_particle(Vec3::new(0.0, 0.0, 0.2), Vec3::ZERO, temperature, birth);
        s.forces.buoyancy = b as f32;
        s.emitters[0].cooling = c as f32;
        s.substeps = substeps;
        s.dt = 0.1;
        trajectory(&s, 11).pop().unwrap()
    };
    let (t, hot) = run(t0 as f32, 4);
    let tau = t - birth;
    let amp = b * (t0 - ta) / (ta * c);
    let vz = amp * (1.0 - (-c * tau).exp());
    let z = 0.2 + amp * (tau - (1.0 - (-c * tau).exp()) / c);
    assert!(
        hot.velocity.z > 1.0,
        "hot gas rises: v_z = {}",
        hot.velocity.z
    );
    assert!(
        (hot.velocity.z as f64 / vz - 1.0).abs() < 1e-3,
        "{} vs {vz}",
        hot.velocity.z
    );
    assert!(
        (hot.position.z as f64 / z - 1.0).abs() < 1e-3,
        "{} vs {z}",
        hot.position.z
    );
    assert!((hot.temperature as f64 - (ta + (t0 - ta) * (-c * tau).exp())).abs() < 1e-2);
    // Second order in the substep: halving it divides the velocity error by about 4.
    let err = |substeps| (run(t0 as f32, substeps).1.velocity.z as f64 - vz).abs();
    let (e1, e2) = (err(1), err(2));
    assert!(e1 / e2 > 3.0 && e1 / e2 < 5.0, "errors {e1:.3e} {e2:.3e}");
    // Cold gas sinks, gas at ambient stays.
    assert!(run(200.0, 4).1.velocity.z < -0.1);
    assert_eq!(run(300.0, 4).1.velocity.z, 0.0);
}

#[test]
fn a_moving_emitter_leaves_an_even_trail() {
    // Still particles from a point moving at 2 units/s, 50 per second: one every
    // 0.04 units, wherever the substep boundaries fall.
    let mut s = ParticleSystem::new(grid());
    let mut e = Emitter::new(
        EmitterShape::Point {
            center: Vec3::new(-0.9, 0.0, 0.5),
        },
        50.0,
    );
    e.motion = Vec3::new(2.0, 0.0, 0.0);
    e.lifetime = [10.0; 2];
    s.emitters.push(e);
    s.dt = 1.0 / 7.0;
    let ps = s.particles_at(5).unwrap();
    assert_eq!(ps.len(), 36); // 50 * 5/7 = 35.7
    for (k, p) in ps.iter().enumerate() {
        let x = -0.9 + 2.0 * (k as f32 + 0.5) / 50.0;
        assert!(
            (p.position.x - x).abs() < 1e-5,
            "particle {k}: {} vs {x}",
            p.position.x
        );
        assert_eq!(p.id, k as u64);
    }
}

#[test]
fn size_grows_and_mass_fades_with_age() {
    let mut s = one_particle(Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, 300.0, 0.03);
    let e = &mut s.emitters[0];
    e.size = 0.05;
    e.size_growth = 0.2;
    e.mass = 2.0;
    e.fade = 0.5;
    e.lifetime = [4.0; 2];
    for (_, p) in trajectory(&s, 20) {
        assert!((p.size - (0.05 + 0.2 * p.age)).abs() < 1e-6);
        assert!((p.mass - 2.0 * (1.0 - 0.5 * p.age / 4.0)).abs() < 1e-6);
    }
}

/// A busy system: two emitters, every force, turbulence.
fn busy(seed: u64) -> ParticleSystem {
    let mut s = ParticleSystem::new(grid());
    s.seed = seed;
    s.substeps = 2;
    let mut fire = Emitter::new(
        EmitterShape::Disk {
            center: Vec3::new(0.0, 0.0, 0.1),
            normal: Vec3::Z,
            radius: 0.3,
        },
        800.0,
    );
    fire.velocity = Vec3::new(0.0, 0.0, 0.5);
    fire.velocity_spread = VelocitySpread::Cone { angle: 30.0 };
    fire.temperature = [1500.0, 1900.0];
    fire.cooling = 1.0;
    fire.lifetime = [0.5, 1.0];
    fire.size_growth = 0.1;
    fire.fade = 1.0;
    let mut dust = Emitter::new(
        EmitterShape::Sphere {
            center: Vec3::new(-0.8, 0.0, 0.2),
            radius: 0.1,
        },
        300.0,
    );
    dust.motion = Vec3::new(1.5, 0.0, 0.0);
    dust.velocity_spread = VelocitySpread::Gaussian {
        sigma: Vec3::splat(0.3),
    };
    s.emitters = vec![fire, dust];
    s.forces.gravity = Vec3::new(0.0, 0.0, -1.0);
    s.forces.buoyancy = 3.0;
    s.forces.drag = 2.0;
    s.forces.wind = Vec3::new(0.2, 0.0, 0.0);
    s.forces.ground = Some(0.0);
    s.forces.turbulence = Some(CurlNoise {
        amplitude: 0.5,
        scale: 0.3,
        seed: 4,
        speed: 1.0,
    });
    s
}

#[test]
fn same_seed_same_frames_any_thread_count() {
    let run = |seed: u64, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let s = busy(seed);
            let particles = s.particles_at(20).unwrap();
            let splat = s.splat(&particles).unwrap();
            (particles, splat)
        })
    };
    let (pa, a) = run(1, 1);
    let (pb, b) = run(1, 3);
    assert!(pa.len() > 500, "{} particles", pa.len());
    assert_eq!(pa, pb);
    assert_eq!(a.density.data(), b.density.data());
    assert_eq!(a.temperature.data(), b.temperature.data());
    assert!(a.stats.mass > 0.0 && a.density.max_value() > 0.0);
    let (pc, c) = run(2, 2);
    assert_ne!(pa, pc);
    assert_ne!(a.density.data(), c.density.data());
}

#[test]
fn turbulence_stirs_but_stays_deterministic() {
    let mut calm = busy(1);
    calm.forces.turbulence = None;
    let still = calm.particles_at(10).unwrap();
    let stirred = busy(1).particles_at(10).unwrap();
    assert_eq!(
        still.len(),
        stirred.len(),
        "turbulence does not change births"
    );
    let moved = still
        .iter()
        .zip(&stirred)
        .map(|(a, b)| (a.position - b.position).length())
        .sum::<f32>()
        / still.len() as f32;
    assert!(moved > 0.01, "mean displacement by turbulence {moved}");
}

#[test]
fn particle_limit_is_checked_before_allocating() {
    let mut s = ParticleSystem::new(grid());
    let mut e = Emitter::new(
        EmitterShape::Point {
            center: Vec3::ONE * 0.5,
        },
        2e7,
    );
    e.lifetime = [1.0, 2.0];
    s.emitters.push(e);
    match s.simulation() {
        Err(GenError::Param { key, message }) => {
            assert_eq!(key, "max_particles");
            assert!(
                message.contains("up to 40833335 live") && message.contains("raise max_particles"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Raising the limit passes validation; beyond the hard cap does not.
    s.max_particles = 50_000_000;
    s.validate().unwrap();
    s.max_particles = voltrace_gen::particles::HARD_MAX_PARTICLES + 1;
    assert!(s.validate().is_err());
    // A stop time bounds the count too.
    s.max_particles = 1000;
    s.emitters[0].stop = 1e-5;
    s.validate().unwrap();
}
