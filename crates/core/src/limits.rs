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

/// A request beyond a [`Limit`] or the memory budget, or a limit's environment
/// variable that does not hold a number.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LimitError {
    /// More than the limit in force.
    #[error(
        "{value} {what} exceed the limit of {limit}; raise it with the environment variable {env} if the machine has the memory and time"
    )]
    Exceeded {
        /// The value asked for.
        value: u64,
        /// What is limited (the limit's [`Limit::what`]).
        what: &'static str,
        /// The limit in force when checked.
        limit: u64,
        /// The environment variable that overrides the limit.
        env: &'static str,
    },
    /// The environment variable is set to something other than a whole number.
    #[error("the environment variable {env} is {text:?}: it must be a whole number of {what} (or unset for the default, {default})")]
    Invalid {
        /// The variable.
        env: &'static str,
        /// What it holds.
        text: String,
        /// What it counts.
        what: &'static str,
        /// The default it would otherwise have.
        default: u64,
    },
    /// A buffer larger than the memory budget.
    #[error(
        "{what} would take {} ({bytes} bytes), over the memory budget of {} ({budget_source}); \
         lower it, or set the environment variable {MEMORY_ENV} to raise the budget if the machine has the memory",
        gib(*bytes),
        gib(*budget)
    )]
    Memory {
        /// What would be allocated (names the key or flag that asks for it).
        what: String,
        /// Its size.
        bytes: u64,
        /// The budget in force.
        budget: u64,
        /// Where the budget comes from.
        budget_source: &'static str,
    },
}

/// `bytes` in GiB, for messages.
fn gib(bytes: u64) -> String {
    format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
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
    /// The limit in force: the environment variable if set, else the default. A
    /// variable that is set but not a whole number is an error.
    pub fn get(&self) -> Result<u64, LimitError> {
        match std::env::var_os(self.env) {
            None => Ok(self.default),
            Some(value) => self.parse(&value),
        }
    }

    /// The limit that the variable's `value` sets: a whole number (spaces around it
    /// allowed); anything else, text that is not UTF-8 included, is an error naming the
    /// variable.
    pub fn parse(&self, value: &std::ffi::OsStr) -> Result<u64, LimitError> {
        parse_whole(self.env, value, self.what, self.default)
    }

    /// A [`LimitError`] naming the limit and how to raise it when `value` exceeds it.
    pub fn check(&self, value: u64) -> Result<(), LimitError> {
        let limit = self.get()?;
        if value > limit {
            Err(LimitError::Exceeded {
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

/// The environment variable that sets the memory budget, in bytes.
pub const MEMORY_ENV: &str = "VOLTRACE_MAX_MEMORY";

/// The memory budget in force, in bytes, and where it comes from: `VOLTRACE_MAX_MEMORY`
/// if set, else three quarters of the machine's memory (the smaller of its physical
/// memory and a cgroup limit; 16 GiB where neither can be read).
pub fn memory_budget() -> Result<(u64, &'static str), LimitError> {
    if let Some(value) = std::env::var_os(MEMORY_ENV) {
        return parse_whole(MEMORY_ENV, &value, "bytes", default_memory_budget())
            .map(|b| (b, "set by VOLTRACE_MAX_MEMORY"));
    }
    Ok((default_memory_budget(), "3/4 of this machine's memory"))
}

/// The whole number that the variable `env` holds in `value`, or
/// [`LimitError::Invalid`].
fn parse_whole(
    env: &'static str,
    value: &std::ffi::OsStr,
    what: &'static str,
    default: u64,
) -> Result<u64, LimitError> {
    value
        .to_str()
        .and_then(|t| t.trim().parse().ok())
        .ok_or_else(|| LimitError::Invalid {
            env,
            text: value.to_string_lossy().into_owned(),
            what,
            default,
        })
}

/// Three quarters of the machine's memory (see [`memory_budget`]).
fn default_memory_budget() -> u64 {
    machine_memory().unwrap_or(16 << 30) / 4 * 3
}

/// The machine's memory: physical (`/proc/meminfo`), or a smaller cgroup limit.
fn machine_memory() -> Option<u64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()?;
    let physical = kib.checked_mul(1024)?;
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok());
    Some(cgroup.map_or(physical, |c| c.min(physical)))
}

/// Checks that a buffer of `bytes` fits the memory budget before it is allocated;
/// `what` names it and the key or flag that asks for it.
pub fn check_memory(what: impl FnOnce() -> String, bytes: u64) -> Result<(), LimitError> {
    let (budget, budget_source) = memory_budget()?;
    if bytes > budget {
        Err(LimitError::Memory {
            what: what(),
            bytes,
            budget,
            budget_source,
        })
    } else {
        Ok(())
    }
}

/// `count` items of `size` bytes, or `u64::MAX` on overflow (which no budget admits).
pub fn bytes_of(count: u64, size: u64) -> u64 {
    count.saturating_mul(size)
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
        assert!(matches!(
            e,
            LimitError::Exceeded {
                value: 11,
                limit: 10,
                ..
            }
        ));
        let e = e.to_string();
        assert!(e.contains("11 widgets exceed the limit of 10"), "{e}");
        assert!(e.contains("VOLTRACE_TEST_LIMIT_UNSET"), "{e}");
    }

    #[test]
    fn a_variable_that_is_not_a_number_is_an_error_naming_it() {
        // Each test its own variable: tests run in parallel threads.
        for (env, text) in [
            ("VOLTRACE_TEST_LIMIT_WORDS", "lots"),
            ("VOLTRACE_TEST_LIMIT_NEGATIVE", "-1"),
            ("VOLTRACE_TEST_LIMIT_FLOAT", "1e9"),
        ] {
            std::env::set_var(env, text);
            let l = Limit {
                what: "widgets",
                default: 10,
                env,
            };
            let e = l.check(1).unwrap_err();
            assert!(matches!(e, LimitError::Invalid { .. }), "{e:?}");
            let e = e.to_string();
            assert!(e.contains(env) && e.contains(text), "{e}");
        }
        // Not UTF-8: an error too, not the default.
        use std::os::unix::ffi::OsStrExt;
        let l = Limit {
            what: "widgets",
            default: 10,
            env: "VOLTRACE_TEST_LIMIT_BYTES",
        };
        let e = l.parse(std::ffi::OsStr::from_bytes(b"1\xff")).unwrap_err();
        assert!(matches!(e, LimitError::Invalid { .. }), "{e:?}");
        assert_eq!(l.parse(std::ffi::OsStr::new(" 42 ")).unwrap(), 42);
    }

    #[test]
    fn the_memory_budget_refuses_what_does_not_fit_and_names_it() {
        let (budget, _) = memory_budget().unwrap();
        assert!(budget >= 1 << 20, "{budget}");
        assert!(check_memory(|| "small".into(), 1024).is_ok());
        let e = check_memory(|| "render.width x render.height: the film".into(), u64::MAX)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("render.width x render.height") && e.contains(MEMORY_ENV),
            "{e}"
        );
        assert_eq!(bytes_of(u64::MAX, 2), u64::MAX);
        assert_eq!(bytes_of(3, 4), 12);
    }
}
