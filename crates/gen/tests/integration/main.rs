//! The integration tests of `voltrace-gen`, gathered into one test binary so
//! that it is linked once; one module per topic. Run one topic with
//! `cargo test -p voltrace-gen --test integration <module>::`.

mod particles;
mod terrain;
