//! `voltrace terrain`: an OBJ the mesh reader reads back, `.npy` heights, and bad input.

use voltrace_core::grid::npy;
use voltrace_core::Vec3;
use voltrace_geometry::TriangleMesh;

use crate::common;
use common::{stderr, voltrace};

#[test]
fn writes_an_obj_the_mesh_reader_reads() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mountain.obj");
    let n = 33;
    let o = voltrace(&[
        "terrain",
        "--size",
        &n.to_string(),
        "--height",
        "0.5",
        "--roughness",
        "0.7",
        "--seed",
        "1",
        "--extent",
        "-2,-1,2,1",
        "--falloff",
        "0.7",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mesh = TriangleMesh::load_obj(&out).unwrap();
    assert_eq!(mesh.triangles(), 2 * (n - 1) * (n - 1));
    assert_eq!(mesh.positions.len(), n * n);
    assert_eq!(mesh.normals.len(), n * n);
    // Vertices span the extent, heights [0, height], normals point up.
    let lo = mesh.positions.iter().fold(Vec3::INFINITY, |a, &p| a.min(p));
    let hi = mesh
        .positions
        .iter()
        .fold(Vec3::NEG_INFINITY, |a, &p| a.max(p));
    assert_eq!(lo, Vec3::new(-2.0, -1.0, 0.0));
    assert_eq!(hi, Vec3::new(2.0, 1.0, 0.5));
    assert!(mesh.normals.iter().all(|v| v.z > 0.0));

    // The .npy holds the same heights, shape (1, n, n).
    let npy_out = dir.path().join("mountain.npy");
    let o = voltrace(&[
        "terrain",
        "--size",
        &n.to_string(),
        "--height",
        "0.5",
        "--roughness",
        "0.7",
        "--seed",
        "1",
        "--extent=-2,-1,2,1",
        "--falloff",
        "0.7",
        "-o",
        npy_out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let g = npy::read(&npy_out).unwrap();
    assert_eq!(g.dims, [n, n, 1]);
    // The reader orders vertices by first use: find each one's lattice sample.
    for p in &mesh.positions {
        let i = ((p.x + 2.0) / 4.0 * (n - 1) as f32).round() as usize;
        let j = ((p.y + 1.0) / 2.0 * (n - 1) as f32).round() as usize;
        assert_eq!(g.data[j * n + i], p.z, "vertex {p}");
    }
}

#[test]
fn bad_input_is_an_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t.obj");
    let cases: [(&[&str], &str); 5] = [
        (&["--size", "1"], "size"),
        (&["--roughness", "1.5"], "roughness"),
        (&["--height", "nan"], "height"),
        (&["--extent", "0,0,1"], "--extent needs four numbers"),
        (&["--falloff", "2"], "falloff"),
    ];
    for (flags, needle) in cases {
        let mut args = vec!["terrain"];
        args.extend_from_slice(flags);
        args.extend_from_slice(&["-o", out.to_str().unwrap()]);
        let o = voltrace(&args);
        assert!(!o.status.success(), "{flags:?} succeeded");
        assert!(stderr(&o).contains(needle), "{flags:?}: {}", stderr(&o));
        assert!(!out.exists());
    }
    let o = voltrace(&["terrain", "-o", dir.path().join("t.png").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains(".obj or .npy"), "{}", stderr(&o));
}
