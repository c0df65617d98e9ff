#![no_main]
//! `cargo +nightly fuzz run ply_parse`: see fuzz/src/inputs.rs and docs/RELIABILITY.md.

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = voltrace_fuzz::inputs::ply_parse(data);
});
