//! Advection: a smooth blob in a uniform wind moves by `V t` under both schemes and
//! keeps its mass; the upwind scheme refuses a step past its CFL limit with an error
//! naming dt and the limit; in a closed box the semi-Lagrangian scheme's water drift
//! per step is small and measured, and the conservation fix removes it. Dissipation:
//! carried once round a solid-body rotation, a blob keeps most of its peak under
//! MacCormack and loses most of it under upwind and semi-Lagrangian advection; the
//! MacCormack limiter makes no new extrema.

use voltrace_sim::advect::{cfl_limit, maccormack, semi_lagrangian, upwind, Velocity};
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

/// A solid-body rotation about the vertical line through `centre` (x, y m) at `omega`
/// rad/s on the faces of `d`: `u = -omega (y - cy)`, `v = omega (x - cx)`, `w = 0`.
/// Each component is constant along its own axis, so the discrete divergence is zero.
fn rotation(d: &Domain, centre: [f64; 2], omega: f64) -> [Field; 3] {
    let u = Field::from_fn(d, Some(0), |_, j, _| {
        -omega * ((j as f64 + 0.5) * d.h - centre[1])
    });
    let v = Field::from_fn(d, Some(1), |i, _, _| {
        omega * ((i as f64 + 0.5) * d.h - centre[0])
    });
    [u, v, Field::zeros(d, Some(2))]
}

/// `f` carried `steps` steps of `dt` by `wind` with `scheme`.
fn carry(
    scheme: Advection,
    d: &Domain,
    wind: &Velocity,
    f: &Field,
    dt: f64,
    steps: usize,
) -> Field {
    let mut f = f.clone();
    for _ in 0..steps {
        f = match scheme {
            Advection::Upwind => upwind(d, wind, &f, dt),
            Advection::SemiLagrangian => semi_lagrangian(d, wind, &[&f], dt).remove(0),
            Advection::MacCormack => maccormack(d, wind, &[&f], dt).remove(0),
        };
    }
    f
}

/// The smallest and largest sample.
fn min_max(f: &Field) -> (f64, f64) {
    f.data
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
}

fn sum_of_squares(f: &Field) -> f64 {
    f.data.iter().map(|x| x * x).sum()
}

/// The turning test's grid: 64 x 64 cells of 1 m, two layers (nothing varies along
/// z), walls; and its wind, a solid-body rotation about the middle once round in
/// `steps` steps of `dt`.
fn turntable(dt: f64, steps: usize) -> (Domain, [Field; 3]) {
    let d = Domain {
        n: [64, 64, 2],
        h: 1.0,
        periodic: false,
    };
    let omega = 2.0 * std::f64::consts::PI / (dt * steps as f64);
    let wind = rotation(&d, [32.0, 32.0], omega);
    (d, wind)
}

#[test]
fn maccormack_keeps_a_blob_through_a_turn_that_the_others_smear() {
    // A Gaussian blob (sigma 4 cells) 16 cells from the axis, once round in 480 steps
    // of 1 s: 100 cells of travel, Courant 0.21 at the blob, 0.83 by the upwind limit's
    // sum over the whole grid, so all three schemes run at the same dt
    let (dt, steps) = (1.0, 480);
    let (d, [u, v, w]) = turntable(dt, steps);
    let wind = Velocity {
        u: &u,
        v: &v,
        w: &w,
    };
    assert!(dt <= cfl_limit(&d, &wind));
    let sigma = 4.0;
    let f0 = blob(&d, [48.0, 32.0, 1.0], sigma);
    let (_, peak0) = min_max(&f0);
    let (m0, l0) = (f0.sum(), sum_of_squares(&f0));
    let mut kept = Vec::new();
    for scheme in [
        Advection::Upwind,
        Advection::SemiLagrangian,
        Advection::MacCormack,
    ] {
        let f = carry(scheme, &d, &wind, &f0, dt, steps);
        let (lo, hi) = min_max(&f);
        let (peak, integral, squares) = (hi / peak0, f.sum() / m0, sum_of_squares(&f) / l0);
        eprintln!(
            "{scheme:?}: peak {peak:.4}, integral {integral:.4}, sum of squares {squares:.4}, min {lo:.1e}"
        );
        kept.push((scheme, peak, integral, squares));
    }
    // Measured (peak, integral, sum of squares, each over its start): upwind 0.2374,
    // 1.0102, 0.2299; semi-Lagrangian 0.2428, 1.0157, 0.2368; MacCormack 0.8643,
    // 1.0502, 0.9477 (docs/CUMULUS.md). The bounds on peak and sum of squares leave
    // 0.06-0.07 beside what was measured (changing the trace or the interpolation
    // moves these by about 0.01) and lie far from where the schemes are apart: a
    // MacCormack without its correction (plain semi-Lagrangian) fails them
    for (scheme, peak, integral, squares) in kept {
        match scheme {
            Advection::MacCormack => {
                assert!(peak > 0.80, "{scheme:?}: peak kept {peak:.4}");
                assert!(
                    squares > 0.88,
                    "{scheme:?}: sum of squares kept {squares:.4}"
                );
                // The limiter lifts the correction's undershoots around the blob to
                // the stencil's minimum, which adds a little: the integral is not
                // better than the others' (measured +5.0%); bounded at 8%
                assert!(
                    (integral - 1.0).abs() < 0.08,
                    "{scheme:?}: integral {integral:.4}"
                );
            }
            _ => {
                // Both smear the blob to less than a third of its peak; they keep the
                // integral to 1.6% (measured), bounded at 2.5%
                assert!(peak < 0.30, "{scheme:?}: peak kept {peak:.4}");
                assert!(
                    squares < 0.30,
                    "{scheme:?}: sum of squares kept {squares:.4}"
                );
                assert!(
                    (integral - 1.0).abs() < 0.025,
                    "{scheme:?}: integral {integral:.4}"
                );
            }
        }
    }
}

#[test]
fn maccormack_makes_no_new_extrema() {
    // A square of 1 in 0 (12 x 12 cells, sharp edges) a quarter turn round
    let (dt, steps) = (1.0, 480);
    let (d, [u, v, w]) = turntable(dt, steps);
    let wind = Velocity {
        u: &u,
        v: &v,
        w: &w,
    };
    let f0 = Field::from_fn(&d, None, |i, j, _| {
        let inside = (42..54).contains(&i) && (26..38).contains(&j);
        if inside {
            1.0
        } else {
            0.0
        }
    });
    let quarter = steps / 4;
    let f = carry(Advection::MacCormack, &d, &wind, &f0, dt, quarter);
    let (lo, hi) = min_max(&f);
    eprintln!("limited: min {lo:.3e}, max {hi:.6}");
    assert!(lo >= 0.0 && hi <= 1.0, "new extrema: [{lo}, {hi}]");
    // ... where the correction without its limiter leaves [0, 1] (measured -0.314 and
    // 1.360)
    let mut g = f0.clone();
    for _ in 0..quarter {
        let forward = semi_lagrangian(&d, &wind, &[&g], dt).remove(0);
        let back = semi_lagrangian(&d, &wind, &[&forward], -dt).remove(0);
        g = Field {
            data: (0..g.data.len())
                .map(|i| forward.data[i] + 0.5 * (g.data[i] - back.data[i]))
                .collect(),
            ..forward
        };
    }
    let (glo, ghi) = min_max(&g);
    eprintln!("unlimited: min {glo:.3e}, max {ghi:.6}");
    assert!(glo < -0.1 && ghi > 1.1, "[{glo}, {ghi}]");
}
