//! The integration tests of `voltrace-scene`, gathered into one test binary so
//! that it is linked once; one module per topic. Run one topic with
//! `cargo test -p voltrace-scene --test integration <module>::`. The fuzz corpus replay
//! (`tests/fuzz_corpus.rs`) stays a binary of its own: the fuzz entry point sets
//! `VOLTRACE_MAX_VOXELS` for its whole process, which would change these tests' limits.

mod camera;
mod errors;
mod layers;
mod sparse;
mod sparse_1024;
mod sparse_1024_vdb;
mod vdb;
