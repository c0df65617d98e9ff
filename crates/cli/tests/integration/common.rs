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
