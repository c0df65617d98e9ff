//! Replaying a fuzz target's corpus on stable, for the crates' regression tests
//! (`crates/core/tests/fuzz_corpus.rs`, `crates/scene/tests/fuzz_corpus.rs`), which
//! include this file by path, as they include the entry points. Not part of the fuzz
//! crate's library: libFuzzer does its own replaying.

use std::path::{Path, PathBuf};

/// The corpus and regression files of one fuzz target, sorted.
pub fn inputs(target: &str) -> Vec<PathBuf> {
    // Every including test lives in crates/<name>/tests.
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let mut files: Vec<PathBuf> = ["corpus", "regressions"]
        .iter()
        .filter_map(|d| std::fs::read_dir(fuzz.join(d).join(target)).ok())
        .flatten()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Feeds every input to `entry` (printing its errors); returns how many it accepted,
/// of how many.
pub fn replay(target: &str, entry: fn(&[u8]) -> Result<(), String>) -> (usize, usize) {
    let files = inputs(target);
    assert!(
        !files.is_empty(),
        "{target}: no corpus under fuzz/corpus/{target}"
    );
    let mut ok = 0;
    for f in &files {
        let data = std::fs::read(f).unwrap();
        match std::panic::catch_unwind(|| entry(&data)) {
            Ok(Ok(())) => ok += 1,
            Ok(Err(e)) => eprintln!("{}: {}", f.display(), e.escape_debug()),
            Err(_) => panic!("{target}: {} panicked", f.display()),
        }
    }
    (ok, files.len())
}
