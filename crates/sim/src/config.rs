//! Set-up files (TOML): the grid, the time step, the initial atmosphere, the heat
//! source, the physical constants, the numerical methods and the output, parsed with
//! unknown keys rejected and validated, every mistake reported as
//! `file:line: key: what is wrong`. `docs/CUMULUS.md` documents every key with its unit
//! and default; `scenes/cumulus/*.toml` are complete examples.
//!
//! ```toml
//! [grid]
//! dims = [10, 10, 20]          # cells nx, ny, nz (z up)
//! cell_size = 100.0            # m
//! lateral = "walls"            # or "periodic"
//!
//! [time]
//! dt = 1.0                     # s
//! steps = 600
//!
//! [atmosphere]
//! theta = [[0, 300.0], [300, 299.7], [2000, 302.0]]   # (z m, potential temperature K)
//! humidity = [[0, 0.75], [2000, 0.5]]                 # (z m, q / q_s)
//! perturbation = 0.1           # K
//! seed = 1
//!
//! [heat_source]
//! type = "hot_spot"            # "uniform", "hot_spot", "random" or "none"
//! rate = 0.02                  # K/s at the peak
//! radius = 250.0               # m
//!
//! [physics]
//! friction_time = 600.0        # s (t_f)
//!
//! [numerics]
//! advection = "upwind"         # "semi_lagrangian" (the default) or "maccormack"
//!
//! [output]
//! frame_every = 10
//! checkpoint_every = 100
//! ```

use crate::error::SimError;
use serde::Deserialize;
use std::path::Path;

/// The peak memory of a simulation per grid cell: its fields, the pressure solver's
/// work arrays and the frames written (measured: 333 MB for 128 x 128 x 64 cells, 317
/// bytes each), checked against the memory budget before anything is allocated.
pub const SIM_BYTES_PER_CELL: u64 = 320;

/// A whole set-up file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// `[grid]`: the MAC grid.
    pub grid: GridConfig,
    /// `[time]`: step and length of the run.
    #[serde(default)]
    pub time: TimeConfig,
    /// `[atmosphere]`: the initial state.
    #[serde(default)]
    pub atmosphere: AtmosphereConfig,
    /// `[heat_source]`: the heating `Q` at the base.
    #[serde(default)]
    pub heat_source: HeatSourceConfig,
    /// `[physics]`: constants.
    #[serde(default)]
    pub physics: PhysicsConfig,
    /// `[numerics]`: advection scheme and pressure solver.
    #[serde(default)]
    pub numerics: NumericsConfig,
    /// `[output]`: frame and checkpoint intervals.
    #[serde(default)]
    pub output: OutputConfig,
}

/// `[grid]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GridConfig {
    /// Cells `[nx, ny, nz]`, z up; each at least 2.
    pub dims: [usize; 3],
    /// Edge of a (cubic) cell, m. The domain is `dims * cell_size`.
    pub cell_size: f64,
    /// Side boundaries (x and y): free-slip walls or periodic. Top and bottom are
    /// always free-slip walls. Default walls.
    #[serde(default)]
    pub lateral: Lateral,
}

/// Side boundary condition.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Lateral {
    /// Free-slip walls: no flow through, no friction along.
    #[default]
    Walls,
    /// Periodic in x and y.
    Periodic,
}

/// `[time]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct TimeConfig {
    /// Time step, s. Default 1 (the paper's "about one second of cloud time per step").
    pub dt: f64,
    /// Steps in a run (the command line's `--steps` overrides). Default 300.
    pub steps: u64,
}

impl Default for TimeConfig {
    fn default() -> Self {
        Self {
            dt: 1.0,
            steps: 300,
        }
    }
}

/// `[atmosphere]`: the environment and initial state.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AtmosphereConfig {
    /// The environment's potential temperature: `(z m, theta K)` points, z increasing,
    /// linear between them and extrapolated linearly from the end segments (one point:
    /// constant). Where theta falls with height the air is convectively unstable.
    /// Default `[[0, 300]]`.
    pub theta: Vec<[f64; 2]>,
    /// Initial water as a fraction of saturation, `q = humidity(z) q_s(z)`:
    /// `(z m, fraction)` points, as `theta`. Default `[[0, 0.7]]`.
    pub humidity: Vec<[f64; 2]>,
    /// `q_s` at the bottom (z = 0), kg/kg. Default 0.02 (the paper).
    pub q_s_bottom: f64,
    /// `q_s` at the top of the domain, kg/kg. Default 0.002 (the paper).
    pub q_s_top: f64,
    /// Amplitude of the random initial theta perturbation, K (uniform in `[-a, a]` per
    /// cell, below `perturbation_depth`). Default 0.1.
    pub perturbation: f64,
    /// Height below which the perturbation is applied, m. Default the whole domain.
    pub perturbation_depth: Option<f64>,
    /// Seed of the perturbation (and of a `random` heat source without its own seed).
    /// Default 0.
    pub seed: u64,
}

impl Default for AtmosphereConfig {
    fn default() -> Self {
        Self {
            theta: vec![[0.0, 300.0]],
            humidity: vec![[0.0, 0.7]],
            q_s_bottom: 0.02,
            q_s_top: 0.002,
            perturbation: 0.1,
            perturbation_depth: None,
            seed: 0,
        }
    }
}

/// The horizontal pattern of the base heat source.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum HeatSourceKind {
    /// No heating.
    None,
    /// `rate` everywhere.
    #[default]
    Uniform,
    /// A Gaussian spot: `rate * exp(-(r / radius)^2)` around `center`.
    HotSpot,
    /// A seeded random pattern: white noise smoothed over `scale`, mapped to `[0, 1]`
    /// (min to max), times `rate`; with a `radius`, also times the hot spot's Gaussian
    /// envelope (a patchy hot spot).
    Random,
}

/// `[heat_source]`: `Q` in the paper, heating the lowest `depth` metres.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HeatSourceConfig {
    /// `"none"`, `"uniform"` (the default), `"hot_spot"` or `"random"`.
    #[serde(rename = "type")]
    pub kind: HeatSourceKind,
    /// Peak heating rate of theta, K/s. Default 0.
    pub rate: f64,
    /// Heated layer, m from the ground: cells whose centre lies below (at least the
    /// bottom layer). Default one cell.
    pub depth: Option<f64>,
    /// Hot spot centre `(x, y)`, m. Default the middle of the domain.
    pub center: Option<[f64; 2]>,
    /// Hot spot radius (the 1/e distance), m. Required for `hot_spot`; optional for
    /// `random` (an envelope for the pattern).
    pub radius: Option<f64>,
    /// Correlation length of the `random` pattern, m. Default 4 cells.
    pub scale: Option<f64>,
    /// Seed of the `random` pattern. Default `atmosphere.seed`.
    pub seed: Option<u64>,
    /// Moisture added with the heat (evaporation from the ground), kg/kg/s at the
    /// peak, same pattern and layer. Default 0.
    pub moisture: f64,
}

impl Default for HeatSourceConfig {
    fn default() -> Self {
        Self {
            kind: HeatSourceKind::Uniform,
            rate: 0.0,
            depth: None,
            center: None,
            radius: None,
            scale: None,
            seed: None,
            moisture: 0.0,
        }
    }
}

/// `[physics]`: constants, SI units.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsConfig {
    /// Gravity, m/s^2. Default 9.81.
    pub gravity: f64,
    /// Latent heat of condensation L, J/kg. Default 2.5e6.
    pub latent_heat: f64,
    /// Specific heat of air at constant pressure c_p, J/(kg K). Default 1005.
    pub c_p: f64,
    /// Friction timescale t_f, s: `F = V / t_f`. Default 600; `inf` for none.
    pub friction_time: f64,
    /// Subtract the weight of the condensed water, `g q_l`, from the buoyancy.
    /// Default true.
    pub water_loading: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            gravity: 9.81,
            latent_heat: 2.5e6,
            c_p: 1005.0,
            friction_time: 600.0,
            water_loading: true,
        }
    }
}

/// Advection scheme.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum Advection {
    /// Stam (1999): trace back along the flow (second-order Runge-Kutta), interpolate
    /// trilinearly. Unconditionally stable.
    #[default]
    SemiLagrangian,
    /// The paper's forward differencing: first-order upwind differences, forward
    /// Euler in time. Stable only below the CFL limit, which is checked every step.
    Upwind,
    /// MacCormack (Selle et al. 2008) on the semi-Lagrangian step: forward, back, and
    /// half the difference from the start added, limited to the samples the forward
    /// step interpolated (no new extrema). Far less numerical diffusion than
    /// `semi_lagrangian` for about 3 times its cost; unconditionally stable.
    #[serde(rename = "maccormack")]
    MacCormack,
}

impl Advection {
    /// Extra memory the scheme needs per grid cell beyond [`SIM_BYTES_PER_CELL`], bytes:
    /// MacCormack's backward step keeps three centred fields, three wind components
    /// and three displacements (nine f64 fields, counted, not measured).
    pub fn extra_bytes_per_cell(self) -> u64 {
        match self {
            Advection::MacCormack => 9 * 8,
            Advection::SemiLagrangian | Advection::Upwind => 0,
        }
    }
}

/// Pressure solver.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum PressureSolver {
    /// Conjugate gradients preconditioned by a geometric multigrid V-cycle.
    #[default]
    Multigrid,
    /// Conjugate gradients preconditioned by the diagonal (Jacobi).
    Jacobi,
}

/// `[numerics]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct NumericsConfig {
    /// `"semi_lagrangian"` (default), `"maccormack"` or `"upwind"`.
    pub advection: Advection,
    /// `"multigrid"` (default) or `"jacobi"`.
    pub pressure_solver: PressureSolver,
    /// Relative residual at which the pressure solve stops, `|r| / |b|`, which is also
    /// the remaining divergence relative to the divergence before projection.
    /// Default 1e-6.
    pub tolerance: f64,
    /// Most iterations of the pressure solve; not converging is an error.
    /// Default 2000.
    pub max_iterations: usize,
    /// Rescale q after each advection so the domain's total water is what it was
    /// (semi-Lagrangian advection does not conserve it exactly). Default true.
    pub conserve_water: bool,
    /// Vorticity confinement (Fedkiw, Stam & Jensen 2001) strength epsilon,
    /// dimensionless: puts back the small swirls numerical diffusion removes. Not in
    /// the paper. Default 0 (off).
    pub vorticity_confinement: f64,
}

impl Default for NumericsConfig {
    fn default() -> Self {
        Self {
            advection: Advection::SemiLagrangian,
            pressure_solver: PressureSolver::Multigrid,
            tolerance: 1e-6,
            max_iterations: 2000,
            conserve_water: true,
            vorticity_confinement: 0.0,
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Write a q_l frame every this many steps (frame n is step n * frame_every).
    /// Default 10.
    pub frame_every: u64,
    /// Write a checkpoint every this many steps (and at the end). Default 100.
    pub checkpoint_every: u64,
    /// Also write each frame as OpenVDB (`ql_NNNN.vdb`). Default false.
    pub vdb: bool,
    /// Also write each frame upsampled this many times finer per axis with
    /// wavelet-turbulence detail ([`upsample()`](crate::upsample())), as
    /// `ql_fine_NNNN.npy` (and `.vdb` with `vdb`): 1 (off), 2 or 4. Default 1.
    pub upsample: usize,
    /// How long the unresolved eddies move the water in the upsampled frames, s (the
    /// displacement is this times their speed). Default `frame_every * time.dt`.
    pub upsample_time: Option<f64>,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            frame_every: 10,
            checkpoint_every: 100,
            vdb: false,
            upsample: 1,
            upsample_time: None,
        }
    }
}

impl SimConfig {
    /// The `tau` of the upsampled frames, s: `output.upsample_time`, by default the
    /// time between frames.
    pub fn upsample_time(&self) -> f64 {
        self.output
            .upsample_time
            .unwrap_or(self.output.frame_every as f64 * self.time.dt)
    }

    /// A configuration of `dims` cells of `cell_size` m with every other key at its
    /// default (a still, neutral, humid atmosphere, no heating).
    pub fn new(dims: [usize; 3], cell_size: f64) -> Self {
        Self {
            grid: GridConfig {
                dims,
                cell_size,
                lateral: Lateral::Walls,
            },
            time: TimeConfig::default(),
            atmosphere: AtmosphereConfig::default(),
            heat_source: HeatSourceConfig::default(),
            physics: PhysicsConfig::default(),
            numerics: NumericsConfig::default(),
            output: OutputConfig::default(),
        }
    }

    /// Reads and validates the set-up file at `path`.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Config {
            file: Some(path.to_owned()),
            line: None,
            key: None,
            message: format!("cannot read the set-up file: {e}"),
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates set-up text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &Path) -> Result<Self, SimError> {
        let cfg: SimConfig = parse_toml(text, file)?;
        cfg.validate().map_err(|(key, message)| SimError::Config {
            file: Some(file.to_owned()),
            line: voltrace_toml::locate_key(text, &key),
            key: Some(key),
            message,
        })?;
        Ok(cfg)
    }

    /// Checks every value; `Err((key, message))` names the first bad one.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let bad = |key: &str, message: String| Err((key.to_owned(), message));
        let finite_pos = |key: &str, v: f64| -> Result<(), (String, String)> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                bad(key, format!("{v}: must be a positive number"))
            }
        };
        let finite_nonneg = |key: &str, v: f64| -> Result<(), (String, String)> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                bad(key, format!("{v}: must be a number >= 0"))
            }
        };

        // Grid
        let g = &self.grid;
        for (a, &n) in g.dims.iter().enumerate() {
            if n < 2 {
                return bad(&format!("grid.dims[{a}]"), format!("{n}: at least 2 cells"));
            }
        }
        let cells = match voltrace_core::grid::check_dims(g.dims) {
            Ok(cells) => cells as u64,
            Err(e) => return bad("grid.dims", e.to_string()),
        };
        let per_cell = SIM_BYTES_PER_CELL + self.numerics.advection.extra_bytes_per_cell();
        if let Err(e) = voltrace_core::limits::check_memory(
            || format!("{cells} cells with their fields at {per_cell} bytes a cell"),
            voltrace_core::limits::bytes_of(cells, per_cell),
        ) {
            return bad("grid.dims", e.to_string());
        }
        finite_pos("grid.cell_size", g.cell_size)?;

        // Time
        finite_pos("time.dt", self.time.dt)?;

        // Atmosphere
        let a = &self.atmosphere;
        profile_ok(
            "atmosphere.theta",
            &a.theta,
            |t| t.is_finite() && t > 0.0,
            "> 0 K",
        )?;
        profile_ok(
            "atmosphere.humidity",
            &a.humidity,
            |h| h.is_finite() && h >= 0.0,
            ">= 0",
        )?;
        finite_pos("atmosphere.q_s_bottom", a.q_s_bottom)?;
        finite_pos("atmosphere.q_s_top", a.q_s_top)?;
        if a.q_s_top > a.q_s_bottom {
            return bad(
                "atmosphere.q_s_top",
                format!(
                    "{}: saturation falls with height, so q_s_top must not exceed q_s_bottom ({})",
                    a.q_s_top, a.q_s_bottom
                ),
            );
        }
        finite_nonneg("atmosphere.perturbation", a.perturbation)?;
        if let Some(d) = a.perturbation_depth {
            finite_nonneg("atmosphere.perturbation_depth", d)?;
        }

        // Heat source
        let h = &self.heat_source;
        if !h.rate.is_finite() {
            return bad("heat_source.rate", format!("{}: must be finite", h.rate));
        }
        if !h.moisture.is_finite() || h.moisture < 0.0 {
            return bad(
                "heat_source.moisture",
                format!("{}: must be a number >= 0", h.moisture),
            );
        }
        if let Some(d) = h.depth {
            finite_nonneg("heat_source.depth", d)?;
        }
        if let Some(c) = h.center {
            if !c.iter().all(|v| v.is_finite()) {
                return bad("heat_source.center", format!("{c:?}: must be finite"));
            }
        }
        if let Some(r) = h.radius {
            finite_pos("heat_source.radius", r)?;
        }
        if let Some(s) = h.scale {
            finite_pos("heat_source.scale", s)?;
        }
        match h.kind {
            HeatSourceKind::HotSpot if h.radius.is_none() => {
                return bad(
                    "heat_source.radius",
                    "a hot_spot needs a radius (m)".to_owned(),
                )
            }
            HeatSourceKind::HotSpot | HeatSourceKind::Random => {}
            _ => {
                if h.radius.is_some() || h.center.is_some() {
                    let key = if h.radius.is_some() {
                        "radius"
                    } else {
                        "center"
                    };
                    return bad(
                        &format!("heat_source.{key}"),
                        format!("only a hot_spot or a random source has a {key}"),
                    );
                }
            }
        }
        if h.kind == HeatSourceKind::Random && h.center.is_some() && h.radius.is_none() {
            return bad(
                "heat_source.center",
                "a random source's envelope needs a radius too".to_owned(),
            );
        }
        if h.kind != HeatSourceKind::Random && (h.scale.is_some() || h.seed.is_some()) {
            let key = if h.scale.is_some() { "scale" } else { "seed" };
            return bad(
                &format!("heat_source.{key}"),
                format!("only a random heat source has a {key}"),
            );
        }

        // Physics
        let p = &self.physics;
        finite_nonneg("physics.gravity", p.gravity)?;
        finite_nonneg("physics.latent_heat", p.latent_heat)?;
        finite_pos("physics.c_p", p.c_p)?;
        if p.friction_time.is_nan() || p.friction_time <= 0.0 {
            return bad(
                "physics.friction_time",
                format!("{}: must be > 0 s (inf for no friction)", p.friction_time),
            );
        }

        // Numerics
        let n = &self.numerics;
        if !(n.tolerance > 0.0 && n.tolerance < 1.0) {
            return bad(
                "numerics.tolerance",
                format!("{}: must lie in (0, 1)", n.tolerance),
            );
        }
        finite_nonneg("numerics.vorticity_confinement", n.vorticity_confinement)?;
        if n.max_iterations == 0 {
            return bad("numerics.max_iterations", "0: at least 1".to_owned());
        }

        // Output
        if self.output.frame_every == 0 {
            return bad("output.frame_every", "0: at least 1".to_owned());
        }
        if self.output.checkpoint_every == 0 {
            return bad("output.checkpoint_every", "0: at least 1".to_owned());
        }
        let factor = self.output.upsample;
        if factor != 1 {
            if !crate::upsample::FACTORS.contains(&factor) {
                return bad(
                    "output.upsample",
                    format!("{factor}: must be 1 (off), 2 or 4"),
                );
            }
            // The fine frame on top of the simulation itself
            let fine_cells =
                match voltrace_core::grid::check_dims(g.dims.map(|n| n.saturating_mul(factor))) {
                    Ok(cells) => cells as u64,
                    Err(e) => return bad("output.upsample", e.to_string()),
                };
            let bytes = voltrace_core::limits::bytes_of(cells, per_cell)
                .saturating_add(voltrace_core::limits::bytes_of(
                    fine_cells,
                    crate::upsample::UPSAMPLE_BYTES_PER_FINE_CELL,
                ))
                .saturating_add(voltrace_core::limits::bytes_of(
                    cells,
                    crate::upsample::UPSAMPLE_BYTES_PER_CELL,
                ))
                .saturating_add(crate::upsample::tile_bytes(factor));
            if let Err(e) = voltrace_core::limits::check_memory(
                || {
                    format!(
                        "{cells} cells at {per_cell} bytes a cell and {fine_cells} upsampled \
                         cells at {} bytes",
                        crate::upsample::UPSAMPLE_BYTES_PER_FINE_CELL
                    )
                },
                bytes,
            ) {
                return bad("output.upsample", e.to_string());
            }
        }
        if let Some(t) = self.output.upsample_time {
            finite_nonneg("output.upsample_time", t)?;
        }
        Ok(())
    }

    /// A 64-bit fingerprint of everything that decides the evolution (all but
    /// `time.steps` and `[output]`), stored in checkpoints so a run resumes only with
    /// the set-up it started with.
    pub fn fingerprint(&self) -> u64 {
        let text = format!(
            "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}",
            self.grid,
            self.time.dt.to_bits(),
            self.atmosphere,
            self.heat_source,
            self.physics,
            self.numerics
        );
        crate::checkpoint::fnv1a(text.as_bytes())
    }
}

/// Checks a `(z, value)` profile: non-empty, z finite and strictly increasing, values
/// passing `ok`.
fn profile_ok(
    key: &str,
    points: &[[f64; 2]],
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), (String, String)> {
    if points.is_empty() {
        return Err((key.to_owned(), "needs at least one [z, value] point".into()));
    }
    for (i, p) in points.iter().enumerate() {
        if !p[0].is_finite() {
            return Err((
                format!("{key}[{i}]"),
                format!("z = {}: must be finite", p[0]),
            ));
        }
        if i > 0 && p[0] <= points[i - 1][0] {
            return Err((
                format!("{key}[{i}]"),
                format!("z = {}: heights must increase", p[0]),
            ));
        }
        if !ok(p[1]) {
            return Err((format!("{key}[{i}]"), format!("{}: must be {what}", p[1])));
        }
    }
    Ok(())
}

/// Deserializes TOML text, reporting errors as `file:line: key: message`, located the
/// way scene files locate theirs.
fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, file: &Path) -> Result<T, SimError> {
    voltrace_toml::deserialize_toml(text).map_err(|e| SimError::Config {
        file: Some(file.to_owned()),
        line: e.line,
        key: e.key,
        message: e.message,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_errors() {
        let cfg = SimConfig::from_toml(
            "[grid]\ndims = [4, 4, 8]\ncell_size = 50\n",
            Path::new("a.toml"),
        )
        .unwrap();
        assert_eq!(cfg.time.dt, 1.0);
        assert_eq!(cfg.numerics.advection, Advection::SemiLagrangian);
        let e = SimConfig::from_toml(
            "[grid]\ndims = [4, 4, 8]\ncell_size = 50\n[time]\ndt = -1\n",
            Path::new("a.toml"),
        )
        .unwrap_err()
        .to_string();
        assert_eq!(e, "a.toml:5: time.dt: -1: must be a positive number");
    }
}
