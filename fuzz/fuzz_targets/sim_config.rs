#![no_main]
//! `cargo +nightly fuzz run sim_config`: see fuzz/src/inputs.rs and docs/RELIABILITY.md.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = voltrace_fuzz::inputs::sim_config(data);
});
