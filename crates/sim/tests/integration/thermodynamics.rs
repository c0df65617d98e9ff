//! Moist thermodynamics and buoyancy: `q_s(z)` has the paper's end values; condensing
//! `dq` of water raises theta by `(L / c_p) dq` exactly, evaporation cools, and the
//! heat budget of a step balances; no cloud where `q < q_s`; a dry warm bubble rises;
//! cloud forms only above the level where rising air first saturates.

use voltrace_sim::{
    cloud_water, saturation_adjust, Domain, Field, HeatSourceKind, Saturation, SimConfig,
    Simulation,
};

#[test]
fn saturation_has_the_papers_end_values() {
    let cfg = SimConfig::new([4, 4, 20], 200.0);
    let sim = Simulation::new(&cfg).unwrap();
    let s = sim.saturation();
    let top = sim.domain().height();
    assert!((s.q_s(0.0) - 0.02).abs() <= 1e-15, "{}", s.q_s(0.0));
    assert!((s.q_s(top) - 0.002).abs() <= 1e-15, "{}", s.q_s(top));
    // A exp(-a z): A = 0.02, a = ln(10) / H
    assert!((s.rate - 10f64.ln() / 4000.0).abs() < 1e-18);
    assert!((s.q_s(2000.0) - 0.02 / 10f64.sqrt()).abs() < 1e-15);
    let other = Saturation::new(0.03, 0.001, 1000.0);
    assert!((other.q_s(1000.0) - 0.001).abs() < 1e-15);
}

#[test]
fn condensation_heats_by_l_over_cp_and_evaporation_cools() {
    let d = Domain {
        n: [3, 2, 4],
        h: 100.0,
        periodic: false,
    };
    let sat = Saturation::new(0.02, 0.002, d.height());
    let q_s: Vec<f64> = (0..4).map(|k| sat.q_s(d.z_centre(k))).collect();
    // Some cells supersaturated, some not; some with old cloud that must evaporate
    let q = Field::from_fn(&d, None, |i, j, k| {
        q_s[k] * (0.7 + 0.2 * i as f64 + 0.05 * j as f64)
    });
    let q_l_before = Field::from_fn(&d, None, |i, _, _| if i == 0 { 0.003 } else { 0.0 });
    let theta0 = Field::from_fn(&d, None, |_, _, k| 300.0 + k as f64);
    let mut theta = theta0.clone();
    let (l, c_p) = (2.5e6, 1005.0);
    let adj = saturation_adjust(&q_s, l / c_p, &mut theta, &q, &q_l_before);
    let mut condensed = 0.0;
    let mut evaporated = 0.0;
    for (k, &qs) in q_s.iter().enumerate() {
        for j in 0..2 {
            for i in 0..3 {
                let qv = q.get(i, j, k);
                let q_l = cloud_water(qv, qs);
                // No cloud below saturation, the excess above it
                if qv <= qs {
                    assert_eq!(q_l, 0.0);
                } else {
                    assert_eq!(q_l, qv - qs);
                }
                let dq = q_l - q_l_before.get(i, j, k);
                let dtheta = theta.get(i, j, k) - theta0.get(i, j, k);
                assert!(
                    (dtheta - l / c_p * dq).abs() <= 1e-12 * (l / c_p * dq.abs()).max(1e-9),
                    "cell {i},{j},{k}: dtheta {dtheta} vs (L/c_p) dq {}",
                    l / c_p * dq
                );
                if dq > 0.0 {
                    condensed += dq;
                } else {
                    evaporated -= dq;
                }
            }
        }
    }
    assert!(condensed > 0.0 && evaporated > 0.0);
    assert!((adj.condensed - condensed).abs() < 1e-15);
    assert!((adj.evaporated - evaporated).abs() < 1e-15);
    // c_p theta - L q_l is unchanged: energy bookkeeping
    let e = |t: &Field, ql: &dyn Fn(usize) -> f64| -> f64 {
        t.data
            .iter()
            .enumerate()
            .map(|(c, &t)| c_p * t - l * ql(c))
            .sum()
    };
    let before = e(&theta0, &|c| q_l_before.data[c]);
    let after = e(&theta, &|c| cloud_water(q.data[c], q_s[c / 6]));
    assert!(
        ((after - before) / before).abs() < 1e-12,
        "{before} -> {after}"
    );
}

#[test]
fn a_step_balances_its_heat_budget() {
    // Still, saturated air; the source heats and moistens the bottom layer, so water
    // condenses there at once: the theta added is Q dt plus (L / c_p) dq_l
    let mut cfg = SimConfig::new([6, 6, 6], 100.0);
    cfg.atmosphere.humidity = vec![[0.0, 1.0]];
    cfg.atmosphere.perturbation = 0.0;
    cfg.heat_source.rate = 0.01;
    cfg.heat_source.moisture = 1e-5;
    cfg.time.dt = 5.0;
    let mut sim = Simulation::new(&cfg).unwrap();
    let theta0 = sim.state().theta.sum();
    let st = sim.step().unwrap();
    let s = sim.state();
    let gained = s.theta.sum() - theta0;
    let l_cp = 2.5e6 / 1005.0;
    let b = s.budget;
    let cells = 36.0;
    assert!((b.heat_added - 0.01 * 5.0 * cells).abs() < 1e-12);
    assert!((b.water_added - 1e-5 * 5.0 * cells).abs() < 1e-15);
    // All the water added condensed
    assert!(
        (st.condensed - b.water_added).abs() < 1e-6 * b.water_added,
        "{st:?}"
    );
    let expected = b.heat_added + b.latent_heat;
    assert!((b.latent_heat - l_cp * st.condensed).abs() < 1e-9);
    assert!(
        ((gained - expected) / expected).abs() < 1e-6,
        "theta gained {gained} K cells, budget {expected}"
    );
}

/// The centroid height of theta's excess over `theta_ref`, and the highest cell where
/// it exceeds `top_level` K.
fn excess(sim: &Simulation, theta_ref: f64, top_level: f64) -> (f64, f64) {
    let d = sim.domain();
    let t = &sim.state().theta;
    let (mut m, mut mz, mut top) = (0.0, 0.0, 0.0f64);
    for k in 0..d.n[2] {
        for j in 0..d.n[1] {
            for i in 0..d.n[0] {
                let e = (t.get(i, j, k) - theta_ref).max(0.0);
                m += e;
                mz += e * d.z_centre(k);
                if e > top_level {
                    top = top.max(d.z_centre(k));
                }
            }
        }
    }
    (mz / m, top)
}

#[test]
fn a_dry_warm_bubble_rises() {
    // Neutral, dry air; a 2 K bubble of radius 100 m at 250 m
    let mut cfg = SimConfig::new([16, 16, 24], 25.0);
    cfg.atmosphere.theta = vec![[0.0, 300.0]];
    cfg.atmosphere.humidity = vec![[0.0, 0.0]];
    cfg.atmosphere.perturbation = 0.0;
    cfg.heat_source.kind = HeatSourceKind::None;
    cfg.physics.friction_time = f64::INFINITY;
    cfg.time.dt = 2.0;
    let mut sim = Simulation::new(&cfg).unwrap();
    let d = *sim.domain();
    let probe = Field::zeros(&d, None);
    sim.state_mut().theta = Field::from_fn(&d, None, |i, j, k| {
        let p = probe.position(d.h, i, j, k);
        let r2 = (p[0] - 200.0).powi(2) + (p[1] - 200.0).powi(2) + (p[2] - 250.0).powi(2);
        300.0 + 2.0 * (-r2 / (100.0f64 * 100.0)).exp()
    });
    let (z0, top0) = excess(&sim, 300.0, 0.2);
    let mut last = (z0, top0);
    let mut w_max = 0.0f64;
    for step in 1..=60 {
        let st = sim.step().unwrap();
        w_max = w_max.max(st.max_speed[2]);
        let (z, top) = excess(&sim, 300.0, 0.2);
        // The centroid climbs every step (the first only gives the bubble its speed);
        // the top never falls
        assert!(
            z > last.0 || step == 1,
            "step {step}: centroid {z:.2} m after {:.2} m",
            last.0
        );
        assert!(top >= last.1, "step {step}: top {top} m after {} m", last.1);
        last = (z, top);
    }
    let (z, top) = last;
    eprintln!(
        "warm bubble: centroid {z0:.1} -> {z:.1} m, top {top0} -> {top} m in 120 s, max w {w_max:.2} m/s"
    );
    assert!(z - z0 > 30.0, "rose only {:.1} m", z - z0);
    assert!(top > top0);
    // Buoyancy g dtheta / theta = 0.065 m/s^2 bounds the speed reached in 120 s
    assert!(w_max < 0.065 * 120.0, "{w_max}");
}

#[test]
fn cloud_forms_only_above_the_lifting_condensation_level() {
    // Humid, unstable air over a hot spot: surface air (q0) saturates where
    // q_s(z) = q0; nothing below may hold cloud
    let mut cfg = SimConfig::new([12, 12, 20], 100.0);
    cfg.atmosphere.theta = vec![[0.0, 300.0], [400.0, 299.6], [2000.0, 303.0]];
    cfg.atmosphere.humidity = vec![[0.0, 0.9], [2000.0, 0.5]];
    cfg.atmosphere.seed = 4;
    cfg.heat_source.kind = HeatSourceKind::HotSpot;
    cfg.heat_source.rate = 0.1;
    cfg.heat_source.radius = Some(250.0);
    cfg.time.dt = 3.0;
    let mut sim = Simulation::new(&cfg).unwrap();
    let q_max = sim.state().q.data.iter().copied().fold(0.0, f64::max);
    let sat = *sim.saturation();
    let z_lcl = (sat.amplitude / q_max).ln() / sat.rate;
    let mut first_cloud = None;
    for _ in 0..80 {
        let st = sim.step().unwrap();
        if st.cloud_cells > 0 {
            first_cloud.get_or_insert(st.time);
            assert!(
                st.cloud_base > z_lcl,
                "cloud at {} m below the condensation level {z_lcl:.0} m",
                st.cloud_base
            );
        }
    }
    let t = first_cloud.expect("a cloud formed");
    // And it is really cloud: liquid water where q > q_s, and nothing elsewhere
    let ql = sim.cloud_water();
    let d = *sim.domain();
    let mut cloudy = 0;
    for k in 0..d.n[2] {
        let qs = sat.q_s(d.z_centre(k));
        for c in 0..d.n[0] * d.n[1] {
            let idx = k * d.n[0] * d.n[1] + c;
            let q = sim.state().q.data[idx];
            assert_eq!(ql.data[idx], (q - qs).max(0.0));
            if ql.data[idx] > 0.0 {
                cloudy += 1;
                assert!(d.z_centre(k) > z_lcl);
            }
        }
    }
    eprintln!("condensation level {z_lcl:.0} m; first cloud at t = {t} s; {cloudy} cloudy cells at the end");
    assert!(cloudy > 0);
}
