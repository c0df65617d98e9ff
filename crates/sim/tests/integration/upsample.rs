//! Wavelet-turbulence upsampling (`voltrace_sim::upsample`): the mean is kept and the
//! k^3 block means give back the coarse field; the power spectrum at the resolved
//! wavenumbers is that of the input while power is added above the coarse Nyquist;
//! no energy gives plain trilinear interpolation; the same bits for any thread count;
//! `output.upsample` writes `ql_fine_NNNN.npy` frames.

use rand::{Rng, SeedableRng};
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use voltrace_sim::{
    fine_frame_path, frame_path, interpolate, run, upsample, Domain, Field, Resume, RunOptions,
    SimConfig, UpsampleParams,
};

const N: usize = 16;

fn domain() -> Domain {
    Domain {
        n: [N, N, N],
        h: 100.0,
        periodic: true,
    }
}

/// A turbulent wind: every face uniform in `[-2, 2]` m/s.
fn random_wind(d: &Domain, seed: u64) -> [Field; 3] {
    std::array::from_fn(|a| {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed + a as u64);
        let mut f = Field::zeros(d, Some(a));
        for x in &mut f.data {
            *x = rng.gen_range(-2.0..2.0);
        }
        f
    })
}

/// A smooth positive cloud-water field: 1 g/kg plus random cosines of wave index at
/// most `N / 4` per axis (below half the coarse Nyquist).
fn smooth_water(d: &Domain) -> Field {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let modes: Vec<([f64; 3], f64)> = (0..12)
        .map(|_| {
            let m = [0, 1, 2].map(|_| rng.gen_range(0..=N / 4) as f64);
            (m, rng.gen_range(0.0..std::f64::consts::TAU))
        })
        .collect();
    let tau = std::f64::consts::TAU;
    Field::from_fn(d, None, |i, j, k| {
        let x = [i, j, k].map(|c| (c as f64 + 0.5) / N as f64);
        let wave: f64 = modes
            .iter()
            .map(|(m, ph)| (tau * (m[0] * x[0] + m[1] * x[1] + m[2] * x[2]) + ph).cos())
            .sum();
        1e-3 * (1.0 + 0.25 * wave / (modes.len() as f64).sqrt())
    })
}

/// Broadband positive water: uniform in `[0, 2]` g/kg per cell (power in every shell).
fn noisy_water(d: &Domain) -> Field {
    let mut rng = rand::rngs::StdRng::seed_from_u64(9);
    let mut f = Field::zeros(d, None);
    for x in &mut f.data {
        *x = rng.gen_range(0.0..2e-3);
    }
    f
}

fn params(factor: usize, time: f64) -> UpsampleParams {
    UpsampleParams {
        factor,
        time,
        seed: 5,
    }
}

/// Mean of each `k^3` block of the fine field, on the coarse grid.
fn block_means(fine: &Field, k: usize) -> Vec<f64> {
    let [nx, ny, nz] = fine.dims.map(|n| n / k);
    let mut out = vec![0.0; nx * ny * nz];
    for kk in 0..fine.dims[2] {
        for jj in 0..fine.dims[1] {
            for ii in 0..fine.dims[0] {
                out[((kk / k) * ny + jj / k) * nx + ii / k] += fine.get(ii, jj, kk);
            }
        }
    }
    let cells = (k * k * k) as f64;
    out.iter().map(|s| s / cells).collect()
}

/// RMS of `a - b` over the RMS of `b`'s deviation from its mean.
fn relative_rms(a: &[f64], b: &[f64]) -> f64 {
    let mean = b.iter().sum::<f64>() / b.len() as f64;
    let err: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let var: f64 = b.iter().map(|y| (y - mean).powi(2)).sum();
    (err / var).sqrt()
}

/// Power of the field's Fourier amplitudes (FFT / samples) in radial shells of integer
/// wave index `0..n`, and the power beyond index `cut` (radius above `cut`).
fn radial_spectrum(f: &Field, n: usize, cut: usize) -> (Vec<f64>, f64) {
    let [nx, ny, nz] = f.dims;
    let mut a: Vec<Complex<f64>> = f.data.iter().map(|&x| Complex::new(x, 0.0)).collect();
    let mut planner = FftPlanner::<f64>::new();
    for (axis, len) in [(0, nx), (1, ny), (2, nz)] {
        let fft = planner.plan_fft_forward(len);
        let stride = [1, nx, nx * ny][axis];
        let mut line = vec![Complex::default(); len];
        for start in 0..a.len() {
            // Lines start where this axis's coordinate is 0
            if (start / stride) % len != 0 {
                continue;
            }
            for (m, l) in line.iter_mut().enumerate() {
                *l = a[start + m * stride];
            }
            fft.process(&mut line);
            for (m, l) in line.iter().enumerate() {
                a[start + m * stride] = *l;
            }
        }
    }
    let cells = a.len() as f64;
    let wave = |m: usize, len: usize| {
        if m <= len / 2 {
            m as f64
        } else {
            m as f64 - len as f64
        }
    };
    let mut shells = vec![0.0; n];
    let mut above = 0.0;
    for kz in 0..nz {
        for ky in 0..ny {
            for kx in 0..nx {
                let r = (wave(kx, nx).powi(2) + wave(ky, ny).powi(2) + wave(kz, nz).powi(2)).sqrt();
                let p = (a[(kz * ny + ky) * nx + kx] / cells).norm_sqr();
                let s = r.round() as usize;
                if s < n {
                    shells[s] += p;
                }
                if r > cut as f64 {
                    above += p;
                }
            }
        }
    }
    (shells, above)
}

#[test]
fn keeps_the_mean_and_the_block_means() {
    let d = domain();
    let [u, v, w] = random_wind(&d, 1);
    let q = smooth_water(&d);
    let mean = q.sum() / q.data.len() as f64;
    for factor in [2, 4] {
        let plain = upsample(&d, &u, &v, &w, &q, &params(factor, 0.0)).unwrap();
        let fine = upsample(&d, &u, &v, &w, &q, &params(factor, 30.0)).unwrap();
        let fine_mean = fine.field.sum() / fine.field.data.len() as f64;
        let mean_err = (fine_mean - mean).abs() / mean;
        assert!(mean_err < 1e-12, "x{factor}: mean off by {mean_err:e}");
        assert!(fine.field.data.iter().all(|&x| x >= 0.0));
        let blocks = block_means(&fine.field, factor);
        let rms = relative_rms(&blocks, &q.data);
        let rms_plain = relative_rms(&block_means(&plain.field, factor), &q.data);
        eprintln!(
            "x{factor}: mean error {mean_err:.1e}, renormalised by {:.6}, max displacement \
             {:.1} m, block-mean relative RMS {rms:.4} (interpolation alone {rms_plain:.4})",
            fine.renormalised, fine.max_displacement
        );
        assert!(fine.max_displacement > 5.0, "{}", fine.max_displacement);
        // Measured 0.052 (x2) and 0.058 (x4); 1e-16 without the detail
        assert!(rms < 0.08, "x{factor}: block means off by {rms}");
        assert!(rms_plain < 1e-9, "x{factor}: {rms_plain}");
    }
}

#[test]
fn resolved_spectrum_is_kept_and_detail_is_added_above_nyquist() {
    let d = domain();
    let [u, v, w] = random_wind(&d, 2);
    let q = noisy_water(&d);
    let (coarse, _) = radial_spectrum(&q, N / 2, N / 2);
    for factor in [2, 4] {
        let plain = upsample(&d, &u, &v, &w, &q, &params(factor, 0.0)).unwrap();
        let fine = upsample(&d, &u, &v, &w, &q, &params(factor, 30.0)).unwrap();
        let (s_plain, above_plain) = radial_spectrum(&plain.field, N / 2, N / 2);
        let (s_fine, above_fine) = radial_spectrum(&fine.field, N / 2, N / 2);
        let vs_input: Vec<f64> = (1..N / 2).map(|s| s_fine[s] / coarse[s]).collect();
        let vs_plain: Vec<f64> = (1..N / 2).map(|s| s_fine[s] / s_plain[s]).collect();
        eprintln!(
            "x{factor}: shells 1..{}: fine / input {vs_input:.3?}, fine / interpolation \
             {vs_plain:.3?}; power above the coarse Nyquist {above_fine:.3e} vs \
             {above_plain:.3e} interpolated ({:.2}x)",
            N / 2 - 1,
            above_fine / above_plain
        );
        // Every resolved shell keeps the input's power (measured 1.02-1.14)
        for (s, r) in vs_input.iter().enumerate() {
            assert!((0.9..=1.2).contains(r), "x{factor} shell {}: {r}", s + 1);
        }
        // The detail leaves every resolved shell as interpolation has it
        for (s, r) in vs_plain.iter().enumerate() {
            assert!((0.85..=1.15).contains(r), "x{factor} shell {}: {r}", s + 1);
        }
        // The detail (fine - interpolation) lies mostly above the coarse Nyquist
        // (measured 23 and 35 times the power below; 17.8 and 29 with full-band noise)
        let detail = Field {
            data: (fine.field.data.iter().zip(&plain.field.data))
                .map(|(a, b)| a - b)
                .collect(),
            ..plain.field.clone()
        };
        let (s_detail, above_detail) = radial_spectrum(&detail, N / 2, N / 2);
        let below_detail: f64 = s_detail[1..].iter().sum();
        // On a smooth field (waves of at most N / 4) it is most of the power up there
        let q_smooth = smooth_water(&d);
        let smooth_plain = upsample(&d, &u, &v, &w, &q_smooth, &params(factor, 0.0)).unwrap();
        let smooth_fine = upsample(&d, &u, &v, &w, &q_smooth, &params(factor, 30.0)).unwrap();
        let (_, above_smooth_plain) = radial_spectrum(&smooth_plain.field, N / 2, N / 2);
        let (_, above_smooth_fine) = radial_spectrum(&smooth_fine.field, N / 2, N / 2);
        eprintln!(
            "x{factor}: detail power above / below the coarse Nyquist {:.2}; smooth field: \
             power above the Nyquist {above_smooth_fine:.3e} vs {above_smooth_plain:.3e} \
             interpolated ({:.1}x)",
            above_detail / below_detail,
            above_smooth_fine / above_smooth_plain
        );
        assert!(
            above_fine > 1.05 * above_plain,
            "x{factor}: {above_fine} vs {above_plain}"
        );
        assert!(
            above_detail > 20.0 * below_detail,
            "x{factor}: {above_detail} vs {below_detail}"
        );
        assert!(
            above_smooth_fine > 3.0 * above_smooth_plain,
            "x{factor}: {above_smooth_fine} vs {above_smooth_plain}"
        );
    }
}

#[test]
fn no_energy_is_plain_interpolation() {
    let d = Domain {
        periodic: false,
        ..domain()
    };
    let q = smooth_water(&d);
    let still: [Field; 3] = std::array::from_fn(|a| Field::zeros(&d, Some(a)));
    let uniform: [Field; 3] = std::array::from_fn(|a| {
        let mut f = Field::zeros(&d, Some(a));
        f.data.fill(3.0 - a as f64);
        f
    });
    let [ru, rv, rw] = random_wind(&d, 3);
    for factor in [2, 4] {
        let plain = interpolate(&d, &q, factor).unwrap();
        assert_eq!(plain.dims, d.n.map(|n| n * factor));
        for [u, v, w] in [&still, &uniform] {
            let got = upsample(&d, u, v, w, &q, &params(factor, 30.0)).unwrap();
            assert_eq!(got.max_displacement, 0.0);
            assert!(got.field == plain, "x{factor}: not the interpolation");
        }
        // The interpolation's block means are the coarse field
        let rms = relative_rms(&block_means(&plain, factor), &q.data);
        assert!(rms < 1e-9, "x{factor}: {rms}");
        // A cloud with sharp edges: no negative values, block means still exact
        let sharp = Field::from_fn(&d, None, |i, j, k| {
            let inside = (4..11).contains(&i) && (5..12).contains(&j) && (3..9).contains(&k);
            if inside {
                2e-3
            } else {
                0.0
            }
        });
        let plain_sharp = interpolate(&d, &sharp, factor).unwrap();
        assert!(plain_sharp.data.iter().all(|&x| x >= 0.0));
        let rms = relative_rms(&block_means(&plain_sharp, factor), &sharp.data);
        assert!(rms < 1e-9, "x{factor}: sharp {rms}");
        let detailed = upsample(&d, &ru, &rv, &rw, &sharp, &params(factor, 30.0)).unwrap();
        assert!(detailed.field.data.iter().all(|&x| x >= 0.0));
        // A turbulent wind does add detail
        let turbulent = upsample(&d, &ru, &rv, &rw, &q, &params(factor, 30.0)).unwrap();
        let plain = upsample(&d, &ru, &rv, &rw, &q, &params(factor, 0.0)).unwrap();
        let diff = relative_rms(&turbulent.field.data, &plain.field.data);
        assert!(diff > 0.05, "x{factor}: {diff}");
    }
}

#[test]
fn any_thread_count_gives_the_same_bits() {
    let d = Domain {
        n: [20, 12, 18],
        ..domain()
    };
    let [u, v, w] = random_wind(&d, 4);
    let q = noisy_water(&d);
    for factor in [2, 4] {
        let mut results = Vec::new();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let fine = pool.install(|| upsample(&d, &u, &v, &w, &q, &params(factor, 30.0)));
            let bits: Vec<u64> = fine
                .unwrap()
                .field
                .data
                .iter()
                .map(|x| x.to_bits())
                .collect();
            results.push(bits);
        }
        assert!(
            results[0] == results[1] && results[1] == results[2],
            "x{factor}"
        );
    }
}

#[test]
fn a_run_writes_fine_frames() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = SimConfig::new([6, 6, 8], 100.0);
    cfg.atmosphere.theta = vec![[0.0, 300.0], [800.0, 299.0]];
    cfg.atmosphere.humidity = vec![[0.0, 1.2]];
    cfg.output.frame_every = 1;
    cfg.output.upsample = 2;
    let opts = RunOptions {
        steps: 1,
        resume: Resume::Fresh,
    };
    run(&cfg, dir.path(), &opts, &AtomicBool::new(false), |_| {}).unwrap();
    for frame in [0, 1] {
        let coarse = voltrace_core::grid::npy::read(&frame_path(dir.path(), frame)).unwrap();
        let fine = voltrace_core::grid::npy::read(&fine_frame_path(dir.path(), frame)).unwrap();
        assert_eq!(fine.dims, coarse.dims.map(|n| 2 * n));
        let sum = |g: &[f32]| g.iter().map(|&x| x as f64).sum::<f64>();
        let (c, f) = (sum(&coarse.data), sum(&fine.data) / 8.0);
        assert!(
            c > 0.0 && (f - c).abs() <= 1e-5 * c,
            "frame {frame}: {f} vs {c}"
        );
    }
    assert!(!Path::new(&dir.path().join("ql_fine_0002.npy")).exists());
}
