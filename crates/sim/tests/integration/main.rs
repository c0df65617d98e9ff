//! The integration tests of `voltrace-sim`, gathered into one test binary so
//! that it is linked once; one module per topic. Run one topic with
//! `cargo test -p voltrace-sim --test integration <module>::`.

mod advection;
mod config;
mod determinism;
mod projection;
mod robert_bubble;
mod thermodynamics;
mod upsample;
