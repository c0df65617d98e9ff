//! The pressure projection: the divergence left is the stated tolerance times the
//! divergence before (2-norms), for both preconditioners, walls and periodic sides;
//! the mean vertical wind over every level is then zero.

use rand::Rng as _;
use voltrace_sim::{divergence, Domain, Field, PressureSolver, Projection};

/// A random wind with no flow through the walls.
fn random_wind(d: &Domain, seed: u64) -> [Field; 3] {
    let mut rng = voltrace_core::rng::stream(seed, &[]);
    [0, 1, 2].map(|face| {
        let mut f = Field::zeros(d, Some(face));
        let dims = f.dims;
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let c = [i, j, k];
                    let wall =
                        !d.periodic_axis(face) && (c[face] == 0 || c[face] == dims[face] - 1);
                    let idx = f.idx(i, j, k);
                    f.data[idx] = if wall {
                        0.0
                    } else {
                        rng.gen::<f64>() * 2.0 - 1.0
                    };
                }
            }
        }
        f
    })
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn projection_leaves_the_stated_divergence() {
    let tolerance = 1e-8;
    for periodic in [false, true] {
        for solver in [PressureSolver::Multigrid, PressureSolver::Jacobi] {
            let d = Domain {
                n: [16, 12, 20],
                h: 25.0,
                periodic,
            };
            let [mut u, mut v, mut w] = random_wind(&d, 3);
            let mut phi = Field::zeros(&d, None);
            let mut div = vec![0.0; d.cells()];
            divergence(&d, &u, &v, &w, &mut div);
            let before = rms(&div);
            let mut p = Projection::new(&d, solver, tolerance, 5000);
            let s = p.project(&mut u, &mut v, &mut w, &mut phi);
            divergence(&d, &u, &v, &w, &mut div);
            let after = rms(&div);
            assert!(s.converged, "{solver:?} periodic {periodic}: {s:?}");
            assert!(s.residual <= tolerance);
            // The divergence left is the residual: the same ratio (to rounding)
            let ratio = after / before;
            assert!(
                ratio <= 1.001 * tolerance,
                "{solver:?} periodic {periodic}: |div| {before:.3e} -> {after:.3e} (ratio {ratio:.2e}), {} iterations",
                s.iterations
            );
            assert!((s.divergence_after - after).abs() <= 1e-12 * before);
            eprintln!(
                "{solver:?}, periodic {periodic}: {} iterations, |div| {before:.3e} -> {after:.3e} 1/s",
                s.iterations
            );

            // Mean vertical wind over every level: the flux through it, zero
            let [nx, ny, nz] = d.n;
            let w_max = w.max_abs();
            for k in 0..=nz {
                let mean: f64 = (0..ny)
                    .flat_map(|j| (0..nx).map(move |i| (i, j)))
                    .map(|(i, j)| w.get(i, j, k))
                    .sum::<f64>()
                    / (nx * ny) as f64;
                assert!(
                    mean.abs() <= 1e-7 * w_max,
                    "level {k}: mean w {mean:.3e} (max |w| {w_max:.3e})"
                );
            }
            // Walls untouched
            if !periodic {
                for k in 0..nz {
                    for j in 0..ny {
                        assert_eq!(u.get(0, j, k), 0.0);
                        assert_eq!(u.get(nx, j, k), 0.0);
                    }
                }
            }
        }
    }
}

#[test]
fn multigrid_iterations_stay_few_as_the_grid_grows() {
    // Iterations stay low as the grid grows (the point of multigrid)
    let mut counts = Vec::new();
    for n in [[16, 16, 16], [32, 32, 32]] {
        let d = Domain {
            n,
            h: 10.0,
            periodic: false,
        };
        let [mut u, mut v, mut w] = random_wind(&d, 5);
        let mut phi = Field::zeros(&d, None);
        let mut p = Projection::new(&d, PressureSolver::Multigrid, 1e-6, 500);
        let s = p.project(&mut u, &mut v, &mut w, &mut phi);
        assert!(s.converged);
        counts.push(s.iterations);
    }
    eprintln!("multigrid iterations to 1e-6 on 16^3, 32^3: {counts:?}");
    assert!(counts.iter().all(|&c| c <= 30), "{counts:?}");
    // The rediscretised V-cycle with red-black Gauss-Seidel: as few on 32^3 as on 16^3
    // (measured 4 and 4; the Galerkin / Jacobi V-cycle before it took 10 and 14)
    assert!(counts.iter().all(|&c| c <= 8), "{counts:?}");
    assert!(counts[1] <= counts[0] + 1, "{counts:?}");
}
