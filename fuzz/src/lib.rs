//! The fuzzed entry points, one function per target, shared by the libFuzzer targets
//! (`fuzz_targets/*.rs`) and by the stable regression tests that replay the corpus
//! (`crates/scene/tests/fuzz_corpus.rs`, `crates/core/tests/fuzz_corpus.rs`,
//! `crates/cli/tests/integration/fuzz_inputs.rs`, which
//! include these files by path, with `replay.rs`). Each takes arbitrary bytes and must not panic; an
//! `Err` (its message) is a correct answer.

pub mod grid;
pub mod inputs;
pub mod scene;
pub mod vdb;
