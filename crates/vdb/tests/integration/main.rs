//! The integration tests of `voltrace-vdb`, gathered into one test binary so
//! that it is linked once; one module per topic. Run one topic with
//! `cargo test -p voltrace-vdb --test integration <module>::`.

mod dragon;
mod fixtures;
mod malformed;
mod write;
