//! The integration tests of `voltrace`, gathered into one test binary so
//! that it is linked once; one module per topic. Run one topic with
//! `cargo test -p voltrace --test integration <module>::`.

mod animate;
mod animation;
mod cli;
mod common;
mod determinism;
mod docs;
mod exr_layers;
mod fuzz_inputs;
mod hardening;
mod interrupt;
mod mitsuba;
mod particles;
mod simulate;
mod terrain;
mod tiles;
mod tonemap;
mod vdb;
mod view;
