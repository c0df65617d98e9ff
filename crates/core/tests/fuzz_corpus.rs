//! Replays the fuzzing corpus on stable: every file under `fuzz/corpus/<target>/` and
//! `fuzz/regressions/<target>/` (crashes once found, kept after their fix) goes
//! through the same entry point as the libFuzzer target (`fuzz/src/grid.rs`, included
//! here by path, with the replay loop of `fuzz/src/replay.rs`). An error is a correct
//! answer; a panic fails the test.

#[path = "../../../fuzz/src/grid.rs"]
mod entry;

#[path = "../../../fuzz/src/replay.rs"]
mod replay;

use replay::replay;

#[test]
fn npy_corpus_never_panics() {
    let (ok, n) = replay("npy_read", entry::npy_read);
    eprintln!("npy_read: {n} inputs, {ok} accepted");
    assert!(ok >= 1, "no .npy input read");
}

#[test]
fn vol_corpus_never_panics() {
    let (ok, n) = replay("vol_read", entry::vol_read);
    eprintln!("vol_read: {n} inputs, {ok} accepted");
    assert!(ok >= 1, "no .vol input read");
}
