//! The integration tests of `voltrace-render`, gathered into one test binary so
//! that it is linked once; one module per topic. Run one topic with
//! `cargo test -p voltrace-render --test integration <module>::`.

mod analytic;
mod area;
mod budgets;
mod common;
mod determinism;
mod emission;
mod fast_march;
mod fog;
mod motion;
mod p1;
mod p1_forward;
mod path;
mod properties;
mod refined;
mod regions;
mod robustness;
mod sky;
mod surfaces;
