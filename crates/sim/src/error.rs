//! Simulation errors: a bad set-up file (`file:line: key: what is wrong`), a time step
//! past the upwind scheme's stability limit, a pressure solve that did not converge,
//! and file trouble.

use std::path::PathBuf;

/// Everything that can go wrong setting up, running, writing or resuming a simulation.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A mistake in a set-up file (or in a [`SimConfig`](crate::SimConfig) built in
    /// code, then without file or line).
    #[error("{}", located(file, *line, key, message))]
    Config {
        /// The set-up file, where there is one.
        file: Option<PathBuf>,
        /// 1-based line, where known.
        line: Option<usize>,
        /// The key, as a path (`heat_source.radius`), where known.
        key: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// Forward differencing (first-order upwind, the paper's scheme) is only stable for
    /// `dt <= limit`, the CFL limit `1 / (max|u| / h + max|v| / h + max|w| / h)`.
    #[error(
        "step {step}: upwind advection is unstable: dt = {dt} s exceeds the CFL limit \
         {limit:.4} s (max |u|, |v|, |w| = {max_speed:.3?} m/s, cell {cell_size} m); \
         lower time.dt or use numerics.advection = \"semi_lagrangian\""
    )]
    Cfl {
        /// The step that would have gone unstable (0-based: the step about to be taken).
        step: u64,
        /// The time step, s.
        dt: f64,
        /// The largest stable time step for the current velocities, s.
        limit: f64,
        /// The largest |u|, |v|, |w|, m/s.
        max_speed: [f64; 3],
        /// The cell edge, m.
        cell_size: f64,
    },
    /// The pressure solve did not reach its tolerance in `numerics.max_iterations`.
    #[error(
        "step {step}: the pressure solve stopped at relative residual {residual:.3e} after \
         {iterations} iterations (tolerance {tolerance:.1e}); raise numerics.max_iterations \
         or lower time.dt"
    )]
    PressureNotConverged {
        /// The step being taken.
        step: u64,
        /// Iterations done.
        iterations: usize,
        /// `|r| / |b|` reached.
        residual: f64,
        /// `|r| / |b|` asked for.
        tolerance: f64,
    },
    /// The state became non-finite (NaN or infinite); should not happen with a stable
    /// scheme, reported rather than written.
    #[error("step {step}: the {field} field is no longer finite")]
    NonFinite {
        /// The step just taken.
        step: u64,
        /// Which field.
        field: &'static str,
    },
    /// A state (a checkpoint's) whose field does not fit the set-up's grid
    /// ([`Simulation::from_state`](crate::Simulation::from_state)).
    #[error("{field} is {dims:?} samples, the set-up's grid needs {expected:?}")]
    StateShape {
        /// Which field (`u`, `v`, `w`, `theta`, `q`, `phi`).
        field: &'static str,
        /// Its samples along x, y, z.
        dims: [usize; 3],
        /// The samples the set-up's grid needs.
        expected: [usize; 3],
    },
    /// A checkpoint that cannot be used: corrupt, from another set-up, or another grid.
    #[error("{}: {message}", path.display())]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing a `.npy` frame failed.
    #[error(transparent)]
    Grid(#[from] voltrace_core::grid::GridError),
    /// Writing a `.vdb` frame failed.
    #[error(transparent)]
    Vdb(#[from] voltrace_vdb::VdbError),
}

fn located(
    file: &Option<PathBuf>,
    line: Option<usize>,
    key: &Option<String>,
    message: &str,
) -> String {
    let mut s = String::new();
    if let Some(f) = file {
        s.push_str(&f.display().to_string());
        if let Some(l) = line {
            s.push_str(&format!(":{l}"));
        }
        s.push_str(": ");
    }
    if let Some(k) = key {
        s.push_str(k);
        s.push_str(": ");
    }
    s.push_str(message);
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn locates_nested_keys() {
        let text = "[grid]\ndims = [4, 4, 4]\n\n[heat_source]\ntype = \"hot_spot\"\nradius = -1\n";
        assert_eq!(
            voltrace_toml::locate_key(text, "heat_source.radius"),
            Some(6)
        );
        assert_eq!(voltrace_toml::locate_key(text, "grid.dims[1]"), Some(2));
        assert_eq!(voltrace_toml::locate_key(text, "grid.cell_size"), Some(1));
        assert_eq!(voltrace_toml::locate_key(text, "nothing"), None);
    }
}
