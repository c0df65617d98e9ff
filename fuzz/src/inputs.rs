//! The inputs beside scenes: Wavefront OBJ and PLY meshes, simulation set-up files and the
//! values of the `VOLTRACE_MAX_*` environment variables. Arbitrary bytes; invalid UTF-8
//! is skipped for the text files (their readers refuse it before parsing, tested in
//! `voltrace_core::input`) but fed as it is to the variables.

use std::path::Path;

/// `TriangleMesh::parse_obj`.
pub fn obj_parse(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else {
        return Ok(());
    };
    voltrace_geometry::TriangleMesh::parse_obj(text)
        .map(drop)
        .map_err(|e| e.to_string())
}

/// `TriangleMesh::parse_ply`: any bytes (ascii or binary PLY).
pub fn ply_parse(data: &[u8]) -> Result<(), String> {
    voltrace_geometry::TriangleMesh::parse_ply(data)
        .map(drop)
        .map_err(|e| e.to_string())
}

/// `SimConfig::from_toml`: parse and validate a simulation set-up (nothing is
/// allocated: the grid's size is checked against the limits and the memory budget).
pub fn sim_config(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else {
        return Ok(());
    };
    voltrace_sim::SimConfig::from_toml(text, Path::new("sim.toml"))
        .map(drop)
        .map_err(|e| e.to_string())
}

/// A limit variable's value, as `Limit::parse` reads it (the environment itself is not
/// set: fuzzing runs threads that read it).
pub fn limit_value(data: &[u8]) -> Result<(), String> {
    use std::os::unix::ffi::OsStrExt;
    voltrace_core::limits::SPP
        .parse(std::ffi::OsStr::from_bytes(data))
        .map(drop)
        .map_err(|e| e.to_string())
}
