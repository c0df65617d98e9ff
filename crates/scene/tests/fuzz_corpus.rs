//! Replays the fuzzing corpus on stable: every file under `fuzz/corpus/<target>/` and
//! `fuzz/regressions/<target>/` (crashes once found, kept after their fix) goes
//! through the same entry point as the libFuzzer target (`fuzz/src/scene.rs`, included
//! here by path, with the replay loop of `fuzz/src/replay.rs`). An error is a correct
//! answer; a panic fails the test.

#[path = "../../../fuzz/src/scene.rs"]
mod entry;

#[path = "../../../fuzz/src/replay.rs"]
mod replay;

use replay::replay;

#[test]
fn scene_corpus_never_panics() {
    let (ok, n) = replay("scene_parse", entry::scene_parse);
    eprintln!("scene_parse: {n} inputs, {ok} accepted");
    // The seeds include valid scenes of every density type: some must load.
    assert!(ok >= 5, "only {ok} of {n} scene inputs loaded");
}

#[test]
fn particle_corpus_never_panics() {
    let (ok, n) = replay("particles_parse", entry::particles_parse);
    eprintln!("particles_parse: {n} inputs, {ok} accepted");
    assert!(ok >= 1, "no particle input parsed");
}
