//! Fractal terrain: the measured spectral slope, determinism across thread counts, and
//! parameter validation.

use voltrace_gen::{spectral_slope, terrain, GenError, TerrainParams};

/// The spectral slope over `[k_lo, k_hi]` of an `n x n` terrain, fitted on 8 bins or more.
fn slope(data: &[f32], n: usize, k_lo: f64, k_hi: f64) -> f64 {
    let (s, bins) = spectral_slope(data, [n, n, 1], k_lo, k_hi).unwrap();
    assert!(bins >= 8, "{bins} spectrum bins in the fit");
    s
}

#[test]
fn measured_spectral_slope_is_minus_beta() {
    let n = 256;
    for (h, seed) in [(0.2f32, 1u64), (0.5, 2), (0.8, 3)] {
        let p = TerrainParams {
            size: n,
            roughness: h,
            seed,
            ..TerrainParams::default()
        };
        let z = terrain(&p).unwrap();
        let beta = 2.0 * h as f64 + 2.0;
        // Fit inside the circle |k| <= 1/2 where every direction is sampled.
        let s = slope(&z, n, 2.0 / n as f64, 0.45);
        eprintln!("H {h}: measured slope {s:.3}, -beta {:.3}", -beta);
        assert!(
            (s + beta).abs() < 0.15,
            "H {h}: slope {s}, expected {}",
            -beta
        );
    }
}

#[test]
fn same_seed_same_heights_on_any_thread_count() {
    let p = TerrainParams {
        size: 129,
        seed: 11,
        falloff: Some(0.7),
        sea_level: Some(0.1),
        ..TerrainParams::default()
    };
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| terrain(&p).unwrap())
    };
    let a = on(1);
    assert_eq!(a, on(3));
    assert_eq!(a, terrain(&p).unwrap());
    let other = terrain(&TerrainParams { seed: 12, ..p }).unwrap();
    assert_ne!(a, other);
}

#[test]
fn bad_parameters_name_the_key() {
    let d = TerrainParams::default();
    let cases = [
        (
            TerrainParams {
                size: 1,
                ..d.clone()
            },
            "size",
        ),
        (
            TerrainParams {
                size: 8194,
                ..d.clone()
            },
            "size",
        ),
        (
            TerrainParams {
                extent: [0.0, 0.0, f32::NAN, 1.0],
                ..d.clone()
            },
            "extent",
        ),
        (
            TerrainParams {
                extent: [1.0, 0.0, 0.0, 1.0],
                ..d.clone()
            },
            "extent",
        ),
        (
            TerrainParams {
                height: f32::INFINITY,
                ..d.clone()
            },
            "height",
        ),
        (
            TerrainParams {
                height: 0.0,
                ..d.clone()
            },
            "height",
        ),
        (
            TerrainParams {
                roughness: 1.0,
                ..d.clone()
            },
            "roughness",
        ),
        (
            TerrainParams {
                roughness: 0.0,
                ..d.clone()
            },
            "roughness",
        ),
        (
            TerrainParams {
                roughness: f32::NAN,
                ..d.clone()
            },
            "roughness",
        ),
        (
            TerrainParams {
                sea_level: Some(0.7),
                ..d.clone()
            },
            "sea_level",
        ),
        (
            TerrainParams {
                falloff: Some(1.5),
                ..d.clone()
            },
            "falloff",
        ),
    ];
    for (p, key) in cases {
        match terrain(&p) {
            Err(e @ GenError::Param { key: k, .. }) => {
                assert_eq!(k, key, "{p:?}");
                assert!(e.to_string().starts_with(key), "{e}");
            }
            other => panic!("{p:?}: expected a {key} error, got {other:?}"),
        }
    }
}

#[test]
fn falloff_makes_a_central_massif() {
    let n = 129;
    let p = TerrainParams {
        size: n,
        seed: 5,
        falloff: Some(1.0),
        ..TerrainParams::default()
    };
    let z = terrain(&p).unwrap();
    let at = |i: usize, j: usize| z[j * n + i];
    // Mean height in the central disc well above the mean over the border ring.
    let (mut inner, mut ni, mut edge, mut ne) = (0.0, 0, 0.0, 0);
    for j in 0..n {
        for i in 0..n {
            let (x, y) = (i as f32 / 64.0 - 1.0, j as f32 / 64.0 - 1.0);
            let r = (x * x + y * y).sqrt();
            if r < 0.3 {
                inner += at(i, j);
                ni += 1;
            } else if r > 0.95 {
                edge += at(i, j);
                ne += 1;
            }
        }
    }
    let (inner, edge) = (inner / ni as f32, edge / ne as f32);
    assert!(inner > 0.3 && edge < 0.02, "inner {inner}, edge {edge}");
}
