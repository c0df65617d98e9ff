//! The cumulus model of Kajiya & Von Herzen (1984, section 5.1; docs/THEORY.md §8.3),
//! one time step at a time.
//!
//! State on the MAC grid: the wind `V = (u, v, w)` (m/s, on faces), the potential
//! temperature `theta` (K) and the total water mixing ratio `q` (kg/kg, vapour plus
//! cloud) at cell centres, and the pressure potential `phi` (m^2/s, kept to start the
//! next solve). The cloud is diagnosed, `q_l = max(q - q_s(z), 0)`. A step of `dt`:
//!
//! 1. (upwind only) check `dt` against the CFL limit of the current wind;
//! 2. advect `u, v, w, theta, q` and the old `q_l` by `V` (`-V . grad`; semi-Lagrangian,
//!    MacCormack or upwind, `numerics.advection`); optionally rescale `q` to the total
//!    it had (the Lagrangian schemes are not conservative);
//! 3. heat the base layer, `theta += Q dt` (and moisten it, `q += M dt`, if asked);
//! 4. condense: `q_l' = max(q - q_s, 0)`, and `theta += (L / c_p) (q_l' - q_l)` where
//!    `q_l` is the advected old cloud water: the water condensed along the way heats,
//!    cloud that evaporated cools;
//! 5. buoyancy on `w`: `dw/dt = g ((theta - theta_env) / theta_env - q_l)` (the `q_l`
//!    term, the weight of the condensed water, only with `water_loading`), averaged
//!    from the two cells to the face;
//! 6. (optionally) vorticity confinement ([`crate::vorticity`]), not in the paper;
//! 7. friction `dV/dt = -V / t_f`, integrated exactly: `V *= exp(-dt / t_f)`;
//! 8. project `V` to `div V = 0` ([`Projection`]).
//!
//! Everything uses the same per-layer work split and ordered reductions, so a step
//! gives the same bits on any number of threads; randomness is only in the initial
//! state and the heat pattern, drawn from streams keyed by seed and cell, so the step
//! count is the whole of the random state.

use crate::advect::{cfl_limit, maccormack_mac, semi_lagrangian_mac, upwind};
use crate::advect::{MacCormackWork, Velocity};
use crate::atmosphere::{cloud_water, initial_theta, HeatPattern, Profile, Saturation};
use crate::config::{Advection, Lateral, SimConfig};
use crate::error::SimError;
use crate::field::{min_layers, MIN_LEN};
use crate::field::{Domain, Field};
use crate::pressure::{Projection, ProjectionStats};
use rayon::prelude::*;

/// Cloud water above which a cell counts as cloud in the statistics, kg/kg
/// (0.01 g/kg).
pub const CLOUD_THRESHOLD: f64 = 1e-5;

/// Running totals over the run, summed over cells (every cell holds the same mass of
/// air, so these are budgets per cell of air).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Budget {
    /// Heat from the source, as potential temperature: `sum Q dt`, K cells.
    pub heat_added: f64,
    /// Latent heat released (negative: taken up by evaporation), as potential
    /// temperature: `sum (L / c_p) dq_l`, K cells.
    pub latent_heat: f64,
    /// Water from the moisture source, kg/kg cells.
    pub water_added: f64,
    /// Water added by the conservation fix (the advection's error), kg/kg cells.
    pub water_fix: f64,
}

/// The whole state of a run: what a checkpoint stores.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// Steps taken.
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Wind x component on x faces, m/s.
    pub u: Field,
    /// Wind y component on y faces, m/s.
    pub v: Field,
    /// Wind z component on z faces, m/s.
    pub w: Field,
    /// Potential temperature at cell centres, K.
    pub theta: Field,
    /// Total water mixing ratio at cell centres, kg/kg.
    pub q: Field,
    /// Pressure potential of the last projection, m^2/s.
    pub phi: Field,
    /// Running heat and water totals.
    pub budget: Budget,
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepStats {
    /// Steps taken, this one included.
    pub step: u64,
    /// Simulated time after it, s.
    pub time: f64,
    /// The pressure solve.
    pub projection: ProjectionStats,
    /// Courant number `dt (max|u| + max|v| + max|w|) / h` of the wind it advected with.
    pub courant: f64,
    /// Largest |u|, |v|, |w| after it, m/s.
    pub max_speed: [f64; 3],
    /// Water condensed (sum of positive `dq_l`), kg/kg cells.
    pub condensed: f64,
    /// Cloud evaporated (sum of negative `dq_l`, as a positive number), kg/kg cells.
    pub evaporated: f64,
    /// Relative change of the domain's total water by the advection, before the
    /// conservation fix.
    pub water_drift: f64,
    /// Cells holding cloud (`q_l > CLOUD_THRESHOLD`).
    pub cloud_cells: usize,
    /// Highest cloud, m (cell centre; 0 without cloud).
    pub cloud_top: f64,
    /// Lowest cloud, m (cell centre; 0 without cloud).
    pub cloud_base: f64,
    /// Largest `q_l`, kg/kg.
    pub max_q_l: f64,
    /// Wall-clock seconds: advection, pressure projection, the whole step.
    pub seconds: [f64; 3],
}

/// A cumulus simulation: set-up, derived profiles, solver and state.
#[derive(Clone, Debug)]
pub struct Simulation {
    cfg: SimConfig,
    domain: Domain,
    saturation: Saturation,
    theta_env: Profile,
    /// `q_s` at each layer's cell centres.
    q_s_layer: Vec<f64>,
    /// `theta_env` at each layer's cell centres.
    theta_env_layer: Vec<f64>,
    heat: HeatPattern,
    projection: Projection,
    state: State,
    /// Buffers reused from step to step (their values mean nothing between steps).
    scratch: Scratch,
    /// The vorticity confinement's work fields, made at its first use.
    confinement: Option<crate::vorticity::Confinement>,
    /// MacCormack advection's work fields, made at its first use.
    maccormack: Option<MacCormackWork>,
}

/// Work fields of a step, kept to avoid allocating them every step: the advected
/// fields (swapped into the state when a step succeeds), the old and the advected
/// cloud water, and the buoyancy.
#[derive(Clone, Debug)]
struct Scratch {
    u: Field,
    v: Field,
    w: Field,
    theta: Field,
    q: Field,
    q_l_old: Field,
    q_l_adv: Field,
    buoyancy: Field,
    /// The semi-Lagrangian displacement of every cell, m.
    disp: [Field; 3],
}

impl Scratch {
    /// Placeholders without storage.
    fn empty() -> Self {
        Self {
            u: Field::empty(),
            v: Field::empty(),
            w: Field::empty(),
            theta: Field::empty(),
            q: Field::empty(),
            q_l_old: Field::empty(),
            q_l_adv: Field::empty(),
            buoyancy: Field::empty(),
            disp: [Field::empty(), Field::empty(), Field::empty()],
        }
    }

    fn new(d: &Domain) -> Self {
        Self {
            u: Field::zeros(d, Some(0)),
            v: Field::zeros(d, Some(1)),
            w: Field::zeros(d, Some(2)),
            theta: Field::zeros(d, None),
            q: Field::zeros(d, None),
            q_l_old: Field::zeros(d, None),
            q_l_adv: Field::zeros(d, None),
            buoyancy: Field::zeros(d, None),
            disp: [0, 1, 2].map(|_| Field::zeros(d, None)),
        }
    }
}

impl Simulation {
    /// The initial state of `cfg`: still air, `theta = theta_env(z)` plus the seeded
    /// perturbation, `q = humidity(z) q_s(z)`.
    pub fn new(cfg: &SimConfig) -> Result<Self, SimError> {
        let mut sim = Self::setup(cfg)?;
        let d = sim.domain;
        let a = &cfg.atmosphere;
        let humidity = Profile::new(&a.humidity);
        let env = &sim.theta_env;
        sim.state.theta = Field::from_fn(&d, None, |i, j, k| initial_theta(&d, a, env, i, j, k));
        let q_s = &sim.q_s_layer;
        sim.state.q = Field::from_fn(&d, None, |_, _, k| humidity.at(d.z_centre(k)) * q_s[k]);
        Ok(sim)
    }

    /// A simulation of `cfg` continuing from `state` (a checkpoint's), whose fields
    /// must fit the grid.
    pub fn from_state(cfg: &SimConfig, state: State) -> Result<Self, SimError> {
        let mut sim = Self::setup(cfg)?;
        let d = sim.domain;
        let check = |field: &'static str, f: &Field, face: Option<usize>| {
            if f.face != face
                || f.dims != d.dims(face)
                || f.data.len() != f.dims.iter().product::<usize>()
            {
                Err(SimError::StateShape {
                    field,
                    dims: f.dims,
                    expected: d.dims(face),
                })
            } else {
                Ok(())
            }
        };
        check("u", &state.u, Some(0))?;
        check("v", &state.v, Some(1))?;
        check("w", &state.w, Some(2))?;
        check("theta", &state.theta, None)?;
        check("q", &state.q, None)?;
        check("phi", &state.phi, None)?;
        sim.state = state;
        Ok(sim)
    }

    fn setup(cfg: &SimConfig) -> Result<Self, SimError> {
        cfg.validate().map_err(|(key, message)| SimError::Config {
            file: None,
            line: None,
            key: Some(key),
            message,
        })?;
        let domain = Domain {
            n: cfg.grid.dims,
            h: cfg.grid.cell_size,
            periodic: cfg.grid.lateral == Lateral::Periodic,
        };
        let a = &cfg.atmosphere;
        let saturation = Saturation::new(a.q_s_bottom, a.q_s_top, domain.height());
        let theta_env = Profile::new(&a.theta);
        let nz = domain.n[2];
        let q_s_layer = (0..nz)
            .map(|k| saturation.q_s(domain.z_centre(k)))
            .collect();
        let theta_env_layer: Vec<f64> = (0..nz).map(|k| theta_env.at(domain.z_centre(k))).collect();
        if let Some(k) = theta_env_layer.iter().position(|&t| t.is_nan() || t <= 0.0) {
            return Err(SimError::Config {
                file: None,
                line: None,
                key: Some("atmosphere.theta".into()),
                message: format!(
                    "the profile extrapolates to {} K at z = {} m, inside the domain",
                    theta_env_layer[k],
                    domain.z_centre(k)
                ),
            });
        }
        let heat = HeatPattern::new(&domain, &cfg.heat_source, a.seed);
        let n = &cfg.numerics;
        let projection = Projection::new(&domain, n.pressure_solver, n.tolerance, n.max_iterations);
        let state = State {
            step: 0,
            time: 0.0,
            u: Field::zeros(&domain, Some(0)),
            v: Field::zeros(&domain, Some(1)),
            w: Field::zeros(&domain, Some(2)),
            theta: Field::zeros(&domain, None),
            q: Field::zeros(&domain, None),
            phi: Field::zeros(&domain, None),
            budget: Budget::default(),
        };
        Ok(Self {
            cfg: cfg.clone(),
            domain,
            saturation,
            theta_env,
            q_s_layer,
            theta_env_layer,
            heat,
            projection,
            state,
            scratch: Scratch::new(&domain),
            confinement: None,
            maccormack: None,
        })
    }

    /// The set-up.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// The grid.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The state.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The state, to change (tests, custom initial conditions). The solver assumes a
    /// divergence-free wind at the start of a step; call [`Simulation::project`] after
    /// changing it.
    pub fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }

    /// The saturation curve `q_s(z)`.
    pub fn saturation(&self) -> &Saturation {
        &self.saturation
    }

    /// The environment's potential temperature `theta_env(z)`, K.
    pub fn theta_env(&self, z: f64) -> f64 {
        self.theta_env.at(z)
    }

    /// The heat source's pattern.
    pub fn heat_pattern(&self) -> &HeatPattern {
        &self.heat
    }

    /// The cloud water `q_l = max(q - q_s(z), 0)` at every cell, kg/kg.
    pub fn cloud_water(&self) -> Field {
        let mut out = Field::zeros(&self.domain, None);
        cloud_water_into(&self.q_s_layer, &self.state.q, &mut out);
        out
    }

    /// Projects the current wind to zero divergence (as every step ends).
    pub fn project(&mut self) -> ProjectionStats {
        let s = &mut self.state;
        self.projection
            .project(&mut s.u, &mut s.v, &mut s.w, &mut s.phi)
    }

    /// Advances one time step of `dt`:
    /// 1. (upwind only) check `dt` against the CFL limit of the current wind;
    /// 2. advect `u, v, w, theta, q` and the old `q_l` by `V` (`-V . grad`; semi-Lagrangian,
    ///    MacCormack or upwind, `numerics.advection`); optionally rescale `q` to the total
    ///    it had (the Lagrangian schemes are not conservative);
    /// 3. heat the base layer, `theta += Q dt` (and moisten it, `q += M dt`, if asked);
    /// 4. condense: `q_l' = max(q - q_s, 0)`, and `theta += (L / c_p) (q_l' - q_l)` where
    ///    `q_l` is the advected old cloud water: the water condensed along the way heats,
    ///    cloud that evaporated cools;
    /// 5. buoyancy on `w`: `dw/dt = g ((theta - theta_env) / theta_env - q_l)` (the `q_l`
    ///    term, the weight of the condensed water, only with `water_loading`), averaged
    ///    from the two cells to the face;
    /// 6. (optionally) vorticity confinement ([`crate::vorticity`]), not in the paper;
    /// 7. friction `dV/dt = -V / t_f`, integrated exactly: `V *= exp(-dt / t_f)`;
    /// 8. project `V` to `div V = 0` ([`Projection`]).
    ///
    /// On an error (CFL, pressure, non-finite) the state is left as it was.
    pub fn step(&mut self) -> Result<StepStats, SimError> {
        // On a worker thread, so the many small parallel loops of a small grid run
        // there instead of each waking the pool
        rayon::scope(|_| self.step_inner())
    }

    fn step_inner(&mut self) -> Result<StepStats, SimError> {
        let clock = std::time::Instant::now();
        let d = self.domain;
        let dt = self.cfg.time.dt;
        let phys = self.cfg.physics.clone();
        let num = self.cfg.numerics.clone();
        let step = self.state.step;

        // Stability of the explicit scheme
        let s = &self.state;
        let vel = Velocity {
            u: &s.u,
            v: &s.v,
            w: &s.w,
        };
        let limit = cfl_limit(&d, &vel);
        if num.advection == Advection::Upwind && dt > limit {
            return Err(SimError::Cfl {
                step,
                dt,
                limit,
                max_speed: vel.max_speed(),
                cell_size: d.h,
            });
        }
        let courant = dt / limit;

        // Advect the wind, theta, q and the old cloud water, into the scratch fields
        let mut sc = std::mem::replace(&mut self.scratch, Scratch::empty());
        cloud_water_into(&self.q_s_layer, &s.q, &mut sc.q_l_old);
        let water_before = s.q.sum();
        match num.advection {
            Advection::SemiLagrangian => {
                semi_lagrangian_mac(
                    &d,
                    &vel,
                    dt,
                    &[&s.theta, &s.q, &sc.q_l_old],
                    &mut [&mut sc.theta, &mut sc.q, &mut sc.q_l_adv],
                    [&mut sc.u, &mut sc.v, &mut sc.w],
                    &mut sc.disp,
                );
            }
            Advection::MacCormack => {
                let centred = [&s.theta, &s.q, &sc.q_l_old];
                maccormack_mac(
                    &d,
                    &vel,
                    dt,
                    &centred,
                    &mut [&mut sc.theta, &mut sc.q, &mut sc.q_l_adv],
                    [&mut sc.u, &mut sc.v, &mut sc.w],
                    &mut sc.disp,
                    self.maccormack
                        .get_or_insert_with(|| MacCormackWork::new(&d, centred.len())),
                );
            }
            Advection::Upwind => {
                sc.u = upwind(&d, &vel, &s.u, dt);
                sc.v = upwind(&d, &vel, &s.v, dt);
                sc.w = upwind(&d, &vel, &s.w, dt);
                sc.theta = upwind(&d, &vel, &s.theta, dt);
                sc.q = upwind(&d, &vel, &s.q, dt);
                sc.q_l_adv = upwind(&d, &vel, &sc.q_l_old, dt);
            }
        }
        let Scratch {
            mut u,
            mut v,
            mut w,
            mut theta,
            mut q,
            q_l_old,
            q_l_adv,
            mut buoyancy,
            disp,
        } = sc;
        zero_wall_faces(&d, &mut u, &mut v, &mut w);
        let t_advect = clock.elapsed().as_secs_f64();
        let mut budget = s.budget;

        // Keep the total water
        let water_after = q.sum();
        let water_drift = if water_before > 0.0 {
            (water_after - water_before) / water_before
        } else {
            0.0
        };
        if num.conserve_water && water_after > 0.0 {
            let scale = water_before / water_after;
            q.data
                .par_iter_mut()
                .with_min_len(MIN_LEN)
                .for_each(|x| *x *= scale);
            budget.water_fix += water_before - water_after;
        }

        // Heat (and moisten) the base
        let hs = &self.cfg.heat_source;
        let slab = d.n[0] * d.n[1];
        let layers = self.heat.layers;
        if hs.rate != 0.0 || hs.moisture != 0.0 {
            let pattern = &self.heat.weight;
            for k in 0..layers {
                let range = k * slab..(k + 1) * slab;
                for (t, wgt) in theta.data[range.clone()].iter_mut().zip(pattern) {
                    *t += dt * hs.rate * wgt;
                }
                for (x, wgt) in q.data[range].iter_mut().zip(pattern) {
                    *x += dt * hs.moisture * wgt;
                }
            }
            let sum: f64 = pattern.iter().sum();
            budget.heat_added += dt * hs.rate * sum * layers as f64;
            budget.water_added += dt * hs.moisture * sum * layers as f64;
        }

        // Condense and evaporate
        let l_over_cp = phys.latent_heat / phys.c_p;
        let adj = saturation_adjust(&self.q_s_layer, l_over_cp, &mut theta, &q, &q_l_adv);
        budget.latent_heat += l_over_cp * (adj.condensed - adj.evaporated);

        // Buoyancy on the interior z faces
        let g = phys.gravity;
        let loading = if phys.water_loading { 1.0 } else { 0.0 };
        let (env, q_s) = (&self.theta_env_layer, &self.q_s_layer);
        buoyancy
            .data
            .par_chunks_mut(slab)
            .with_min_len(min_layers(slab))
            .zip(theta.data.par_chunks(slab).with_min_len(min_layers(slab)))
            .zip(q.data.par_chunks(slab).with_min_len(min_layers(slab)))
            .enumerate()
            .for_each(|(k, ((bs, ts), qs))| {
                let (e, inv_e, qsk) = (env[k], 1.0 / env[k], q_s[k]);
                for ((b, &t), &qc) in bs.iter_mut().zip(ts).zip(qs) {
                    *b = g * ((t - e) * inv_e - loading * cloud_water(qc, qsk));
                }
            });
        let wd = w.dims;
        w.data
            .par_chunks_mut(wd[0] * wd[1])
            .with_min_len(min_layers(wd[0] * wd[1]))
            .enumerate()
            .for_each(|(k, ws)| {
                if k == 0 || k == d.n[2] {
                    return;
                }
                for (c, x) in ws.iter_mut().enumerate() {
                    let below = buoyancy.data[(k - 1) * slab + c];
                    let above = buoyancy.data[k * slab + c];
                    *x += dt * 0.5 * (below + above);
                }
            });

        // Vorticity confinement (a departure from the paper; off by default)
        if num.vorticity_confinement > 0.0 {
            self.confinement
                .get_or_insert_with(|| crate::vorticity::Confinement::new(&d))
                .apply(&d, &mut u, &mut v, &mut w, num.vorticity_confinement, dt);
        }

        // Friction: exponential decay over t_f
        let decay = (-dt / phys.friction_time).exp();
        if decay != 1.0 {
            for f in [&mut u, &mut v, &mut w] {
                f.data
                    .par_iter_mut()
                    .with_min_len(MIN_LEN)
                    .for_each(|x| *x *= decay);
            }
        }

        // Incompressibility
        let mut phi = std::mem::replace(&mut self.state.phi, Field::empty());
        let t0 = clock.elapsed().as_secs_f64();
        let projection = self.projection.project(&mut u, &mut v, &mut w, &mut phi);
        let t_project = clock.elapsed().as_secs_f64() - t0;
        // On an error the state stays as it was and the buffers are kept
        macro_rules! keep {
            () => {{
                self.state.phi = phi;
                self.scratch = Scratch {
                    u,
                    v,
                    w,
                    theta,
                    q,
                    q_l_old,
                    q_l_adv,
                    buoyancy,
                    disp,
                };
            }};
        }
        if !projection.converged {
            keep!();
            return Err(SimError::PressureNotConverged {
                step,
                iterations: projection.iterations,
                residual: projection.residual,
                tolerance: num.tolerance,
            });
        }
        let bad = [
            ("u", &u),
            ("v", &v),
            ("w", &w),
            ("theta", &theta),
            ("q", &q),
        ]
        .into_iter()
        .find(|(_, f)| !f.is_finite());
        if let Some((name, _)) = bad {
            keep!();
            return Err(SimError::NonFinite { step, field: name });
        }

        // Commit; the old fields become the next step's buffers
        let time = (step + 1) as f64 * dt;
        let old = std::mem::replace(
            &mut self.state,
            State {
                step: step + 1,
                time,
                u,
                v,
                w,
                theta,
                q,
                phi,
                budget,
            },
        );
        self.scratch = Scratch {
            u: old.u,
            v: old.v,
            w: old.w,
            theta: old.theta,
            q: old.q,
            q_l_old,
            q_l_adv,
            buoyancy,
            disp,
        };
        let s = &self.state;
        Ok(StepStats {
            step: step + 1,
            time,
            projection,
            courant,
            max_speed: [s.u.max_abs(), s.v.max_abs(), s.w.max_abs()],
            condensed: adj.condensed,
            evaporated: adj.evaporated,
            water_drift,
            cloud_cells: adj.cloud_cells,
            cloud_top: adj.cloud_layers.map_or(0.0, |(_, t)| d.z_centre(t)),
            cloud_base: adj.cloud_layers.map_or(0.0, |(b, _)| d.z_centre(b)),
            max_q_l: adj.max_q_l,
            seconds: [t_advect, t_project, clock.elapsed().as_secs_f64()],
        })
    }
}

/// `out = max(q - q_s(z), 0)` at every cell (`q_s_layer[k]` at layer `k`).
fn cloud_water_into(q_s_layer: &[f64], q: &Field, out: &mut Field) {
    let slab = q.slab_len();
    out.data
        .par_chunks_mut(slab)
        .with_min_len(min_layers(slab))
        .zip(q.data.par_chunks(slab).with_min_len(min_layers(slab)))
        .enumerate()
        .for_each(|(k, (os, qs))| {
            for (o, &x) in os.iter_mut().zip(qs) {
                *o = cloud_water(x, q_s_layer[k]);
            }
        });
}

/// What a saturation adjustment did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Adjustment {
    /// Sum of positive `dq_l`, kg/kg cells.
    pub condensed: f64,
    /// Sum of negative `dq_l`, as a positive number, kg/kg cells.
    pub evaporated: f64,
    /// Cells with `q_l > CLOUD_THRESHOLD`.
    pub cloud_cells: usize,
    /// The lowest and highest layers holding such cells.
    pub cloud_layers: Option<(usize, usize)>,
    /// Largest `q_l`, kg/kg.
    pub max_q_l: f64,
}

/// Saturation adjustment: at every cell the cloud water becomes
/// `q_l' = max(q - q_s(z), 0)` (`q_s_layer[k]` at layer `k`), and theta rises by
/// `(L / c_p) (q_l' - q_l_before)`, `l_over_cp = L / c_p` in K per kg/kg: condensation
/// heats, evaporation cools, `c_p theta - L q_l` is unchanged in every cell.
pub fn saturation_adjust(
    q_s_layer: &[f64],
    l_over_cp: f64,
    theta: &mut Field,
    q: &Field,
    q_l_before: &Field,
) -> Adjustment {
    let slab = theta.slab_len();
    let parts: Vec<Adjustment> = theta
        .data
        .par_chunks_mut(slab)
        .with_min_len(min_layers(slab))
        .enumerate()
        .map(|(k, ts)| {
            let mut a = Adjustment::default();
            for (c, t) in ts.iter_mut().enumerate() {
                let idx = k * slab + c;
                let q_l = cloud_water(q.data[idx], q_s_layer[k]);
                let dq = q_l - q_l_before.data[idx];
                *t += l_over_cp * dq;
                if dq > 0.0 {
                    a.condensed += dq;
                } else {
                    a.evaporated -= dq;
                }
                if q_l > CLOUD_THRESHOLD {
                    a.cloud_cells += 1;
                }
                a.max_q_l = a.max_q_l.max(q_l);
            }
            a
        })
        .collect();
    // Layers in order: sums and the cloud's extent
    let mut total = Adjustment::default();
    let mut base = None;
    let mut top = None;
    for (k, a) in parts.iter().enumerate() {
        total.condensed += a.condensed;
        total.evaporated += a.evaporated;
        total.cloud_cells += a.cloud_cells;
        total.max_q_l = total.max_q_l.max(a.max_q_l);
        if a.cloud_cells > 0 {
            base.get_or_insert(k);
            top = Some(k);
        }
    }
    total.cloud_layers = base.zip(top);
    total
}

/// Sets the normal velocity on the walls to zero (x walls for u, y walls for v unless
/// periodic; the bottom and top for w).
fn zero_wall_faces(d: &Domain, u: &mut Field, v: &mut Field, w: &mut Field) {
    let [nx, ny, nz] = d.n;
    if !d.periodic {
        let ud = u.dims;
        for k in 0..ud[2] {
            for j in 0..ud[1] {
                let a = u.idx(0, j, k);
                let b = u.idx(nx, j, k);
                u.data[a] = 0.0;
                u.data[b] = 0.0;
            }
        }
        let vd = v.dims;
        for k in 0..vd[2] {
            for i in 0..vd[0] {
                let a = v.idx(i, 0, k);
                let b = v.idx(i, ny, k);
                v.data[a] = 0.0;
                v.data[b] = 0.0;
            }
        }
    }
    let slab = w.slab_len();
    w.data[..slab].iter_mut().for_each(|x| *x = 0.0);
    w.data[nz * slab..].iter_mut().for_each(|x| *x = 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_state_names_a_field_that_does_not_fit() {
        let cfg = SimConfig::new([8, 8, 8], 100.0);
        let good = Simulation::new(&cfg).unwrap().state().clone();
        assert!(Simulation::from_state(&cfg, good.clone()).is_ok());
        let mut bad = good;
        bad.theta.dims = [8, 8, 7];
        bad.theta.data.truncate(8 * 8 * 7);
        let e = Simulation::from_state(&cfg, bad).err().unwrap();
        assert!(
            matches!(e, SimError::StateShape { field: "theta", .. }),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "theta is [8, 8, 7] samples, the set-up's grid needs [8, 8, 8]"
        );
    }
}
