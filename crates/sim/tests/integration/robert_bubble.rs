//! The rising warm bubble of Robert (1993), "Bubble convection experiments with a
//! semi-implicit formulation of the Euler equations" (J. Atmos. Sci. 50, 1865-1873),
//! as issue 5 sets it: a dry, neutral atmosphere (theta = 300 K everywhere), a box
//! 1000 m wide and 1500 m tall, a bubble 0.5 K warmer. Robert's experiment is
//! two-dimensional (x, z); here y is two cells thick and nothing varies along it, so
//! the run is the 2D flow. The bubble: a uniform 0.5 K excess in a disc of radius
//! 250 m centred 500 m across and 260 m up (the cell centres inside it), 20 m cells,
//! 5 s steps, no friction, no heating, free-slip walls all round.
//!
//! Robert's bubble rises and its top reaches about 1 km by about 18 minutes, as its
//! upper edge flattens and its sides roll up into a pair of counter-rotating rotors
//! (the mushroom cap). Asserted here (the measured values are in docs/CUMULUS.md):
//! - the top (highest cell centre above 0.1 K) never falls, minute by minute, and is
//!   900-1200 m at 18 minutes; the centroid of the excess climbs every minute for the
//!   first 10 minutes at a mean 0.4-0.8 m/s;
//! - at 9 minutes the mushroom: the warmest air above the centroid lies at least 100 m
//!   off the centre line (in the rotors); at the centroid's height the centre line is
//!   below 0.1 K while the rotors beside it exceed 0.3 K (the hollow between them);
//!   and the cap (the widest layer above the centroid) is wider than the initial 500 m;
//! - the flow stays mirror-symmetric about x = 500 m to 1e-6 K (the set-up is
//!   symmetric, so any asymmetry is the solver's).
//!
//! The same holds with MacCormack advection, mirror-symmetric to 2e-5 K (its own
//! test says why the bound differs).

use voltrace_sim::{Advection, Field, HeatSourceKind, SimConfig, Simulation};

const H: f64 = 20.0; // m
const NX: usize = 50; // 1000 m
const NZ: usize = 75; // 1500 m
const THETA: f64 = 300.0;
const DTHETA: f64 = 0.5;
/// theta excess that counts as the bubble, K (a fifth of the initial excess).
const EDGE: f64 = 0.1;

fn robert(advection: Advection) -> Simulation {
    let mut cfg = SimConfig::new([NX, 2, NZ], H);
    cfg.numerics.advection = advection;
    cfg.atmosphere.theta = vec![[0.0, THETA]];
    cfg.atmosphere.humidity = vec![[0.0, 0.0]];
    cfg.atmosphere.perturbation = 0.0;
    cfg.heat_source.kind = HeatSourceKind::None;
    cfg.physics.friction_time = f64::INFINITY;
    cfg.physics.water_loading = false;
    cfg.time.dt = 5.0;
    let mut sim = Simulation::new(&cfg).unwrap();
    let d = *sim.domain();
    sim.state_mut().theta = Field::from_fn(&d, None, |i, _, k| {
        let (x, z) = ((i as f64 + 0.5) * H, (k as f64 + 0.5) * H);
        let r2 = (x - 500.0).powi(2) + (z - 260.0).powi(2);
        THETA + if r2 <= 250.0 * 250.0 { DTHETA } else { 0.0 }
    });
    sim
}

/// theta - THETA at column `i`, layer `k` (y layer 0; both are the same).
fn excess(sim: &Simulation, i: usize, k: usize) -> f64 {
    sim.state().theta.get(i, 0, k) - THETA
}

fn z_of(k: usize) -> f64 {
    (k as f64 + 0.5) * H
}

/// (centroid height of the positive excess, highest cell centre above EDGE), m.
fn rise(sim: &Simulation) -> (f64, f64) {
    let (mut m, mut mz, mut top) = (0.0, 0.0, 0.0f64);
    for k in 0..NZ {
        for i in 0..NX {
            let e = excess(sim, i, k).max(0.0);
            m += e;
            mz += e * z_of(k);
            if e > EDGE {
                top = top.max(z_of(k));
            }
        }
    }
    (mz / m, top)
}

/// Width of the warm air (cells above EDGE) in layer `k`, m.
fn width(sim: &Simulation, k: usize) -> f64 {
    (0..NX).filter(|&i| excess(sim, i, k) > EDGE).count() as f64 * H
}

/// What the mushroom looks like now: (cap width m, height of the warmest cell above
/// the centroid m, its x m, its excess K, the centre line's excess at the centroid's
/// height K, the largest excess at that height K).
fn mushroom(sim: &Simulation) -> (f64, f64, f64, f64, f64, f64) {
    let (z, top) = rise(sim);
    let (k_c, k_top) = ((z / H) as usize, (top / H) as usize);
    let cap = (k_c..=k_top).map(|k| width(sim, k)).fold(0.0, f64::max);
    // The rotors: the warmest cell above the centroid
    let (mut hot, mut hi, mut hk) = (f64::MIN, 0, 0);
    for k in k_c..=k_top {
        for i in 0..NX {
            if excess(sim, i, k) > hot {
                (hot, hi, hk) = (excess(sim, i, k), i, k);
            }
        }
    }
    // The hollow between the rotors: the centre line at the centroid's height
    let centre = 0.5 * (excess(sim, NX / 2 - 1, k_c) + excess(sim, NX / 2, k_c));
    let layer_max = (0..NX)
        .map(|i| excess(sim, i, k_c))
        .fold(f64::MIN, f64::max);
    (cap, z_of(hk), (hi as f64 + 0.5) * H, hot, centre, layer_max)
}

#[test]
fn robert_1993_warm_bubble_rises_into_a_mushroom() {
    rises_into_a_mushroom(Advection::SemiLagrangian, 1e-6);
}

#[test]
fn robert_1993_warm_bubble_rises_into_a_mushroom_with_maccormack() {
    // The asymmetry starts at about 1e-9 K under both schemes (the pressure solve's
    // tolerance) and grows with the shear round the rotors, which MacCormack damps
    // far less: measured 3.4e-8 K at 9 minutes, 8.1e-6 K at 18 (semi-Lagrangian
    // 3.8e-9 and 1.1e-7), 1.6e-5 of the bubble's excess; bounded at 2e-5 K
    rises_into_a_mushroom(Advection::MacCormack, 2e-5);
}

/// The whole check with one advection scheme, the flow mirror-symmetric to
/// `asymmetry` K.
fn rises_into_a_mushroom(advection: Advection, asymmetry: f64) {
    let mut sim = robert(advection);
    let steps_per_minute = (60.0 / sim.config().time.dt) as usize;
    let (z0, top0) = rise(&sim);
    let mut last = (z0, top0);
    let mut history = vec![(0usize, z0.round(), top0)];
    let mut asym = 0.0f64;
    let mut at_9 = None;
    for minute in 1..=18 {
        for _ in 0..steps_per_minute {
            sim.step().unwrap();
        }
        let (z, top) = rise(&sim);
        assert!(
            top >= last.1,
            "minute {minute}: top {top} m after {} m",
            last.1
        );
        if minute <= 10 {
            assert!(
                z > last.0,
                "minute {minute}: centroid {z:.1} m after {:.1} m",
                last.0
            );
        }
        for k in 0..NZ {
            for i in 0..NX / 2 {
                asym = asym.max((excess(&sim, i, k) - excess(&sim, NX - 1 - i, k)).abs());
            }
        }
        if minute == 9 {
            at_9 = Some(mushroom(&sim));
        }
        if minute == 10 {
            let speed = (z - z0) / 600.0;
            eprintln!("{advection:?}: centroid {z0:.0} -> {z:.0} m in 10 min: {speed:.2} m/s");
            assert!(
                (0.4..=0.8).contains(&speed),
                "centroid speed {speed:.2} m/s"
            );
        }
        last = (z, top);
        history.push((minute, z.round(), top));
    }
    let (cap, z_rotor, x_hot, hot, centre, ring) = at_9.expect("minute 9");
    eprintln!("{advection:?}: Robert bubble (minute, centroid m, top m): {history:?}");
    eprintln!(
        "{advection:?} at 9 min: cap {cap:.0} m wide; rotors at {z_rotor:.0} m, warmest {hot:.3} K at \
         x = {x_hot:.0} m; at the centroid's height the centre line {centre:.3} K, the \
         warmest {ring:.3} K; largest mirror asymmetry in 18 min \
         {asym:.1e} K"
    );
    let top = last.1;
    assert!((900.0..=1200.0).contains(&top), "top {top} m at 18 min");
    assert!(
        (x_hot - 500.0).abs() >= 100.0,
        "warmest air at x = {x_hot} m: no rotors"
    );
    assert!(
        ring > 0.3 && centre < EDGE,
        "at the centroid's height: warmest {ring:.3} K, centre line {centre:.3} K"
    );
    assert!(cap > 500.0, "cap {cap} m wide");
    assert!(asym < asymmetry, "mirror asymmetry {asym:.2e} K");
}
