//! Replays the fuzzing corpora of the inputs beside scenes (OBJ meshes, simulation
//! set-ups, limit variables) on stable, through the libFuzzer targets' entry points
//! (`fuzz/src/inputs.rs`, included by path, with the replay loop of `fuzz/src/replay.rs`).
//! Here because this crate depends on every crate they reach. An error is a correct
//! answer; a panic fails the test.

#[path = "../../../../fuzz/src/inputs.rs"]
mod entry;

#[path = "../../../../fuzz/src/replay.rs"]
mod replay;

use replay::replay;

#[test]
fn obj_corpus_never_panics() {
    let (ok, n) = replay("obj_parse", entry::obj_parse);
    assert!(ok >= 1 && ok < n, "{ok} of {n} OBJ inputs parsed");
}

#[test]
fn ply_corpus_never_panics() {
    let (ok, n) = replay("ply_parse", entry::ply_parse);
    assert!(ok >= 1 && ok < n, "{ok} of {n} PLY inputs parsed");
}

#[test]
fn sim_config_corpus_never_panics() {
    let (ok, n) = replay("sim_config", entry::sim_config);
    assert!(ok >= 1 && ok < n, "{ok} of {n} set-ups accepted");
}

#[test]
fn limit_value_corpus_never_panics() {
    let (ok, n) = replay("limit_value", entry::limit_value);
    assert!(ok >= 1 && ok < n, "{ok} of {n} values accepted");
}
