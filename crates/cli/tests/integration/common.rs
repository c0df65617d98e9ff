//! Helpers shared by the command-line tests: run the built `voltrace` binary from the
//! repository root and read what it printed.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (scene paths in the tests are relative to it).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Runs `voltrace ARGS` in the repository root and waits for it.
pub fn voltrace(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voltrace"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run voltrace")
}

/// The process's standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes the tests' scene to `path`: a homogeneous cube lit by a sun, `size` x `size`
/// pixels at `spp` samples with `integrator`.
pub fn cube_scene(path: &Path, integrator: &str, size: usize, spp: usize) {
    std::fs::write(
        path,
        format!(
            r#"
[render]
integrator = "{integrator}"
width = {size}
height = {size}
spp = {spp}

[camera]
position = [0.5, -2.0, 0.5]
look_at = [0.5, 0.5, 0.5]
fov = 40.0

[[light]]
type = "directional"
direction = [0.3, -0.4, 1.0]
irradiance = 3.0

[[medium]]
kappa = 6.0
albedo = 0.9
density = {{ type = "constant", value = 1.0 }}
"#
        ),
    )
    .unwrap();
}
