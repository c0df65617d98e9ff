//! Advection: a smooth blob in a uniform wind moves by `V t` under both schemes and
//! keeps its mass; the upwind scheme refuses a step past its CFL limit with an error
//! naming dt and the limit; in a closed box the semi-Lagrangian scheme's water drift
//! per step is small and measured, and the conservation fix removes it.

use voltrace_sim::advect::{cfl_limit, semi_lagrangian, upwind, Velocity};
use voltrace_sim::{Advection, Domain, Field, HeatSourceKind, SimConfig, SimError, Simulation};

fn blob(d: &Domain, centre: [f64; 3], sigma: f64) -> Field {
    let probe = Field::zeros(d, None);
    Field::from_fn(d, None, |i, j, k| {
        let p = probe.position(d.h, i, j, k);
        let r2: f64 = (0..3).map(|a| (p[a] - centre[a]).powi(2)).sum();
        (-r2 / (2.0 * sigma * sigma)).exp()
    })
}

/// Mass and centroid (m) of a cell-centred field.
fn moments(d: &Domain, f: &Field) -> (f64, [f64; 3]) {
    let mut m = 0.0;
    let mut c = [0.0; 3];
    for k in 0..f.dims[2] {
        for j in 0..f.dims[1] {
            for i in 0..f.dims[0] {
                let v = f.get(i, j, k);
                let p = f.position(d.h, i, j, k);
                m += v;
                for a in 0..3 {
                    c[a] += v * p[a];
                }
            }
        }
    }
    (m, c.map(|x| x / m))
}

fn uniform_wind(d: &Domain, vel: [f64; 3]) -> [Field; 3] {
    [0, 1, 2].map(|a| Field::from_fn(d, Some(a), |_, _, _| vel[a]))
}

#[test]
fn a_blob_moves_with_the_wind() {
    // Periodic sides, the blob well away from the top and bottom walls
    let d = Domain {
        n: [40, 32, 24],
        h: 10.0,
        periodic: true,
    };
    let vel = [4.0, -2.0, 1.0]; // m/s
    let [u, v, w] = uniform_wind(&d, vel);
    let wind = Velocity {
        u: &u,
        v: &v,
        w: &w,
    };
    let start = [150.0, 200.0, 100.0];
    let f0 = blob(&d, start, 20.0);
    let (m0, c0) = moments(&d, &f0);
    let (dt, steps) = (1.0, 30); // Courant 0.7 (upwind-stable), 30 s
    let t = dt * steps as f64;
    assert!(dt < cfl_limit(&d, &wind));
    for scheme in ["semi_lagrangian", "upwind"] {
        let mut f = f0.clone();
        for _ in 0..steps {
            f = match scheme {
                "upwind" => upwind(&d, &wind, &f, dt),
                _ => semi_lagrangian(&d, &wind, &[&f], dt).remove(0),
            };
        }
        let (m, c) = moments(&d, &f);
        for a in 0..3 {
            let moved = c[a] - c0[a];
            let want = vel[a] * t;
            // Within 1% of a cell
            assert!(
                (moved - want).abs() < 0.01 * d.h,
                "{scheme}: axis {a} moved {moved:.4} m, V t = {want} m"
            );
        }
        let dm = (m - m0).abs() / m0;
        assert!(dm < 1e-3, "{scheme}: mass changed by {dm:.2e}");
        eprintln!(
            "{scheme}: centroid moved {:?} m (V t = {:?} m), mass change {dm:.1e}",
            [0, 1, 2].map(|a| c[a] - c0[a]),
            vel.map(|v| v * t)
        );
    }
}

fn still_box(advection: Advection) -> SimConfig {
    let mut cfg = SimConfig::new([8, 8, 8], 10.0);
    cfg.numerics.advection = advection;
    cfg.heat_source.kind = HeatSourceKind::None;
    cfg.atmosphere.perturbation = 0.0;
    cfg.time.dt = 2.0;
    cfg
}

#[test]
fn upwind_past_its_cfl_limit_is_an_error_not_a_blow_up() {
    let mut sim = Simulation::new(&still_box(Advection::Upwind)).unwrap();
    // A 10 m/s jet through the middle of 10 m cells: the limit is 1 s
    let s = sim.state_mut();
    for k in 0..8 {
        for j in 0..8 {
            for i in 1..8 {
                let idx = s.u.idx(i, j, k);
                s.u.data[idx] = 10.0;
            }
        }
    }
    let before = sim.state().clone();
    let e = sim.step().unwrap_err();
    assert!(matches!(e, SimError::Cfl { step: 0, .. }), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("dt = 2 s")
            && msg.contains("CFL limit 1.0000 s")
            && msg.contains("semi_lagrangian"),
        "{msg}"
    );
    // Nothing changed
    assert_eq!(sim.state(), &before);

    // The same wind is fine for the semi-Lagrangian scheme
    let mut sl = Simulation::new(&still_box(Advection::SemiLagrangian)).unwrap();
    sl.state_mut().u = before.u.clone();
    let st = sl.step().unwrap();
    assert!(st.courant > 1.9, "{st:?}");
}

#[test]
fn water_in_a_closed_box_is_kept() {
    // A swirl in a closed box (walls all round), humid air with a vertical gradient
    let mut cfg = still_box(Advection::SemiLagrangian);
    cfg.grid.dims = [16, 16, 16];
    cfg.atmosphere.humidity = vec![[0.0, 0.9], [160.0, 0.2]];
    cfg.physics.gravity = 0.0; // keep the wind as set
    cfg.physics.friction_time = f64::INFINITY;
    cfg.time.dt = 3.0;
    for conserve in [false, true] {
        cfg.numerics.conserve_water = conserve;
        let mut sim = Simulation::new(&cfg).unwrap();
        let d = *sim.domain();
        let s = sim.state_mut();
        // Rotation about the y axis through the box centre, then made divergence-free
        s.u = Field::from_fn(&d, Some(0), |i, _, k| match i {
            0 | 16 => 0.0,
            _ => ((k as f64 + 0.5) * d.h - 80.0) * 0.05,
        });
        s.w = Field::from_fn(&d, Some(2), |i, _, k| match k {
            0 | 16 => 0.0,
            _ => -((i as f64 + 0.5) * d.h - 80.0) * 0.05,
        });
        sim.project();
        let q0 = sim.state().q.sum();
        let mut worst: f64 = 0.0;
        for _ in 0..10 {
            let st = sim.step().unwrap();
            worst = worst.max(st.water_drift.abs());
        }
        let q1 = sim.state().q.sum();
        let change = (q1 - q0) / q0;
        eprintln!(
            "conserve_water = {conserve}: advection drift per step at most {worst:.2e}, total change over 10 steps {change:.2e}"
        );
        // The scheme's own drift: a stated bound per step
        assert!(worst < 5e-3, "drift per step {worst:.2e}");
        if conserve {
            assert!(change.abs() < 1e-12, "{change:.2e}");
        } else {
            assert!(change.abs() > 0.0);
        }
    }
}
