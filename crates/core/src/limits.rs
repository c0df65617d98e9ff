//! Stated limits on what one run may ask for, checked before anything is allocated.
//! Each has a default and an environment variable that raises (or lowers) it, and the
//! error that refuses a request names both.
//!
//! | limit | default | variable |
//! |---|---|---|
//! | voxels in one grid | 2^31 (8 GiB of f32) | `VOLTRACE_MAX_VOXELS` |
//! | pixels in one image | 2^26 (8192 x 8192; about 90 bytes each while rendering) | `VOLTRACE_MAX_PIXELS` |
//! | samples per pixel | 2^16 | `VOLTRACE_MAX_SPP` |
//! | scattering events per path (`max_depth`) | 10^5 | `VOLTRACE_MAX_DEPTH` |
//! | mirror and glass bounces per path (`specular_depth`) | 64 | `VOLTRACE_MAX_SPECULAR_DEPTH` |
//! | live particles | 10^7 | `VOLTRACE_MAX_PARTICLES` (or `max_particles` in the file, up to it) |

/// A request beyond a [`Limit`]: the value asked for, the limit in force and the
/// environment variable that raises it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "{value} {what} exceed the limit of {limit}; raise it with the environment variable {env} if the machine has the memory and time"
)]
pub struct LimitError {
    /// The value asked for.
    pub value: u64,
    /// What is limited (the limit's [`Limit::what`]).
    pub what: &'static str,
    /// The limit in force when checked.
    pub limit: u64,
    /// The environment variable that overrides the limit.
    pub env: &'static str,
}

/// A limit: its default and the environment variable that overrides it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limit {
    /// What is limited, for messages.
    pub what: &'static str,
    /// The value unless overridden.
    pub default: u64,
    /// The environment variable holding an override.
    pub env: &'static str,
}

impl Limit {
    /// The limit in force: the environment variable if it holds a number, else the
    /// default.
    pub fn get(&self) -> u64 {
        std::env::var(self.env)
            .ok()
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or(self.default)
    }

    /// A [`LimitError`] naming the limit and how to raise it when `value` exceeds it.
    pub fn check(&self, value: u64) -> Result<(), LimitError> {
        let limit = self.get();
        if value > limit {
            Err(LimitError {
                value,
                what: self.what,
                limit,
                env: self.env,
            })
        } else {
            Ok(())
        }
    }
}

/// Voxels in one grid.
pub const VOXELS: Limit = Limit {
    what: "voxels",
    default: 1 << 31,
    env: "VOLTRACE_MAX_VOXELS",
};

/// Pixels in one image.
pub const PIXELS: Limit = Limit {
    what: "pixels",
    default: 1 << 26,
    env: "VOLTRACE_MAX_PIXELS",
};

/// Samples per pixel.
pub const SPP: Limit = Limit {
    what: "samples per pixel",
    default: 1 << 16,
    env: "VOLTRACE_MAX_SPP",
};

/// Scattering events per path.
pub const DEPTH: Limit = Limit {
    what: "scattering events per path",
    default: 100_000,
    env: "VOLTRACE_MAX_DEPTH",
};

/// Mirror and glass bounces along one path (recursion depth).
pub const SPECULAR_DEPTH: Limit = Limit {
    what: "specular bounces",
    default: 64,
    env: "VOLTRACE_MAX_SPECULAR_DEPTH",
};

/// Live particles in one particle system.
pub const PARTICLES: Limit = Limit {
    what: "particles",
    default: 10_000_000,
    env: "VOLTRACE_MAX_PARTICLES",
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_names_the_limit_and_its_variable() {
        let l = Limit {
            what: "widgets",
            default: 10,
            env: "VOLTRACE_TEST_LIMIT_UNSET",
        };
        assert!(l.check(10).is_ok());
        let e = l.check(11).unwrap_err();
        assert_eq!((e.value, e.limit), (11, 10));
        let e = e.to_string();
        assert!(e.contains("11 widgets exceed the limit of 10"), "{e}");
        assert!(e.contains("VOLTRACE_TEST_LIMIT_UNSET"), "{e}");
    }
}
