//! `voltrace render --layers depth,transmittance,scattering`: the EXR carries the extra
//! channels (read back here by name, and listed by OpenEXR's `exrheader` where it is
//! installed), the path tracer's variance beside them, and bad layer names fail
//! before anything is rendered.

use std::process::Command;
use voltrace_image::{read_exr_channel, read_exr_channel_names, read_exr_rgba};

use crate::common;
use common::{stderr, voltrace};

#[test]
fn layers_are_written_and_read_back() {
    let dir = tempfile::tempdir().unwrap();
    for integrator in ["single_scatter", "path"] {
        let out = dir.path().join(format!("{integrator}.exr"));
        let o = voltrace(&[
            "render",
            "scenes/paper/fig1.toml",
            "-o",
            out.to_str().unwrap(),
            "--width",
            "24",
            "--height",
            "20",
            "--spp",
            "4",
            "--integrator",
            integrator,
            "--layers",
            "depth,transmittance,scattering",
            "--no-png",
            "-q",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let mut want = vec![
            "A",
            "B",
            "G",
            "R",
            "Z",
            "multiple.B",
            "multiple.G",
            "multiple.R",
            "single.B",
            "single.G",
            "single.R",
            "transmittance.Y",
        ];
        if integrator == "path" {
            want.extend(["variance.B", "variance.G", "variance.R"]);
        }
        assert_eq!(read_exr_channel_names(&out).unwrap(), want);
        let (w, h, rgba) = read_exr_rgba(&out).unwrap();
        assert_eq!((w, h), (24, 20));
        let channel = |n: &str| read_exr_channel(&out, n).unwrap().2;
        let (z, t) = (channel("Z"), channel("transmittance.Y"));
        let (single, multiple) = (channel("single.G"), channel("multiple.G"));
        let mut hits = 0;
        for i in 0..w * h {
            assert_eq!(t[i], 1.0 - rgba[4 * i + 3]);
            let g = rgba[4 * i + 1];
            assert!((single[i] + multiple[i] - g).abs() <= 1e-6 * g.max(1.0));
            if z[i].is_finite() {
                hits += 1;
                assert!(z[i] > 0.0, "{integrator}: depth {}", z[i]);
            } else {
                // (the depth follows the pixel's centre ray, alpha its sub-pixel samples)
                assert!(
                    t[i] > 0.5,
                    "{integrator}: a depth wherever the cloud is thick"
                );
            }
        }
        assert!(
            hits > 50,
            "{integrator}: the cloud has a depth ({hits} pixels)"
        );
        if integrator == "single_scatter" {
            assert!(multiple.iter().all(|&m| m == 0.0));
        }
        // OpenEXR's own exrheader (Debian package openexr), where installed
        match Command::new("exrheader").arg(&out).output() {
            Ok(o) => {
                assert!(o.status.success(), "exrheader: {}", stderr(&o));
                let text = String::from_utf8_lossy(&o.stdout);
                for c in &want {
                    assert!(
                        text.contains(&format!("    {c}, 32-bit floating-point")),
                        "exrheader lists {c}:\n{text}"
                    );
                }
            }
            Err(_) => {
                eprintln!("note: exrheader not installed (apt-get install openexr), skipping")
            }
        }
    }
}

#[test]
fn bad_layers_fail_before_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png");
    let o = voltrace(&[
        "render",
        "scenes/paper/fig1.toml",
        "-o",
        out.to_str().unwrap(),
        "--layers",
        "depth,normals",
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--layers normals: expected some of depth, transmittance, scattering"),
        "{}",
        stderr(&o)
    );
    let o = voltrace(&[
        "render",
        "scenes/paper/fig1.toml",
        "-o",
        out.to_str().unwrap(),
        "--layers",
        "depth",
        "--no-exr",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("needs the EXR"), "{}", stderr(&o));
    assert!(!out.exists() && !out.with_extension("exr").exists());
}
