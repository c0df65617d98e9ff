//! The linear solvers of the P1 system (docs/THEORY.md §5.6): conjugate gradients,
//! Jacobi-preconditioned or preconditioned by a multigrid V-cycle ([`super::multigrid`]),
//! and red-black successive over-relaxation (the paper's relaxation). Every reduction
//! sums in a fixed order, so the solution does not depend on the thread count.

use super::multigrid::Hierarchy;
use super::operator::{dot, Operator};
use super::P1Solver;
use crate::RenderError;
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

/// A configured solver: the method and its iteration limit.
#[derive(Clone, Copy, Debug)]
pub(super) struct Solver<'a> {
    /// The method.
    pub(super) kind: P1Solver,
    /// Give up (with an error) after this many iterations.
    pub(super) max_iterations: usize,
    /// Set (from any thread) to stop between iterations.
    pub(super) cancel: &'a AtomicBool,
}

impl Solver<'_> {
    /// Solves `a x = b` with the configured solver; an error if it does not converge.
    pub(super) fn solve_checked(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
    ) -> Result<(Vec<f64>, usize, f64), RenderError> {
        let (x, it, residual) = match self.kind {
            P1Solver::ConjugateGradient => self.conjugate_gradient(a, b, x0, tolerance),
            P1Solver::Sor => self.sor(a, b, x0, tolerance),
            P1Solver::Multigrid => {
                let mg = Hierarchy::<f32>::new(a);
                self.preconditioned_cg(a, b, x0, tolerance, |r, z| mg.v_cycle(r, z))
            }
        };
        if self.cancelled() {
            return Err(RenderError::Interrupted("the P1 solve"));
        }
        if residual.is_nan() || residual > tolerance {
            return Err(RenderError::Settings {
                key: "render.p1_max_iterations",
                message: format!(
                    "the P1 solver stopped after {it} iterations at relative residual {residual:.3e} \
                     (tolerance {tolerance:.1e}); raise p1_max_iterations or p1_tolerance",
                ),
            });
        }
        Ok((x, it, residual))
    }

    /// Whether a stop was requested.
    #[inline]
    fn cancelled(&self) -> bool {
        self.cancel.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Conjugate gradients, Jacobi-preconditioned.
    fn conjugate_gradient(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
    ) -> (Vec<f64>, usize, f64) {
        let inv_diag: Vec<f64> = a.diag.iter().map(|d| 1.0 / d).collect();
        self.preconditioned_cg(a, b, x0, tolerance, |r, z| {
            z.par_iter_mut()
                .zip(r)
                .zip(&inv_diag)
                .for_each(|((z, r), d)| *z = r * d)
        })
    }

    /// Conjugate gradients with the symmetric preconditioner `precondition(r, z)`,
    /// z ~ A^-1 r, from `x0` (the previous flux-limiter pass) when given.
    fn preconditioned_cg(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
        precondition: impl Fn(&[f64], &mut [f64]),
    ) -> (Vec<f64>, usize, f64) {
        let n = b.len();
        let b_norm = dot(b, b).sqrt().max(1e-300);
        let (mut x, mut r) = match x0 {
            Some(x0) => {
                let mut ax = vec![0.0; n];
                a.apply(x0, &mut ax);
                (
                    x0.to_vec(),
                    b.iter()
                        .zip(&ax)
                        .map(|(b, ax)| b - ax)
                        .collect::<Vec<f64>>(),
                )
            }
            None => (vec![0.0; n], b.to_vec()),
        };
        if dot(&r, &r).sqrt() / b_norm <= tolerance {
            let residual = dot(&r, &r).sqrt() / b_norm;
            return (x, 0, residual);
        }
        let mut z = vec![0.0; n];
        precondition(&r, &mut z);
        let mut p = z.clone();
        let mut ap = vec![0.0; n];
        let mut rz = dot(&r, &z);
        let mut residual = 1.0;
        for it in 1..=self.max_iterations {
            if self.cancelled() {
                return (x, it, residual);
            }
            a.apply(&p, &mut ap);
            let alpha = rz / dot(&p, &ap);
            // x += alpha p, r -= alpha A p and |r|^2 in one pass (fixed chunks: the sum
            // does not depend on the thread count).
            let rr: f64 = x
                .par_chunks_mut(4096)
                .zip(r.par_chunks_mut(4096))
                .zip(p.par_chunks(4096).zip(ap.par_chunks(4096)))
                .map(|((x, r), (p, ap))| {
                    let mut s = 0.0;
                    for i in 0..x.len() {
                        x[i] += alpha * p[i];
                        r[i] -= alpha * ap[i];
                        s += r[i] * r[i];
                    }
                    s
                })
                .collect::<Vec<f64>>()
                .iter()
                .sum();
            residual = rr.sqrt() / b_norm;
            if residual <= tolerance {
                return (x, it, residual);
            }
            precondition(&r, &mut z);
            let rz_new = dot(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            p.par_iter_mut()
                .zip(&z)
                .for_each(|(p, z)| *p = z + beta * *p);
        }
        (x, self.max_iterations, residual)
    }

    /// Red-black successive over-relaxation (omega = 1.9), the residual checked every
    /// tenth sweep.
    fn sor(
        &self,
        a: &Operator,
        b: &[f64],
        x0: Option<&[f64]>,
        tolerance: f64,
    ) -> (Vec<f64>, usize, f64) {
        let [nx, ny, nz] = a.dims;
        let n = b.len();
        let omega = 1.9;
        let b_norm = dot(b, b).sqrt().max(1e-300);
        let mut x = x0.map_or_else(|| vec![0.0f64; n], <[f64]>::to_vec);
        let mut ax = vec![0.0f64; n];
        let mut residual = 1.0;
        for it in 1..=self.max_iterations {
            if self.cancelled() {
                return (x, it, residual);
            }
            // Red then black cells: each half updates from the other's values only.
            for colour in 0..2 {
                for k in 0..nz {
                    for j in 0..ny {
                        for i in ((j + k + colour) % 2..nx).step_by(2) {
                            let c = (k * ny + j) * nx + i;
                            let mut s = b[c];
                            if i + 1 < nx {
                                s += a.cx[c] * x[c + 1];
                            }
                            if i > 0 {
                                s += a.cx[c - 1] * x[c - 1];
                            }
                            if j + 1 < ny {
                                s += a.cy[c] * x[c + nx];
                            }
                            if j > 0 {
                                s += a.cy[c - nx] * x[c - nx];
                            }
                            if k + 1 < nz {
                                s += a.cz[c] * x[c + nx * ny];
                            }
                            if k > 0 {
                                s += a.cz[c - nx * ny] * x[c - nx * ny];
                            }
                            x[c] += omega * (s / a.diag[c] - x[c]);
                        }
                    }
                }
            }
            if it % 10 == 0 || it == self.max_iterations {
                a.apply(&x, &mut ax);
                let r: f64 = ax.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum();
                residual = r.sqrt() / b_norm;
                if residual <= tolerance {
                    return (x, it, residual);
                }
            }
        }
        (x, self.max_iterations, residual)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pressure projection's system (crates/sim/src/pressure.rs): the 7-point
    /// Laplacian on `n` cells with walls on every side (homogeneous Neumann), a
    /// mean-free right-hand side.
    fn neumann_poisson(n: [usize; 3]) -> (Operator, Vec<f64>) {
        let [nx, ny, nz] = n;
        let cells = nx * ny * nz;
        let coupling = |len: usize, i: usize| if i + 1 < len { 1.0 } else { 0.0 };
        let (mut cx, mut cy, mut cz) = (vec![0.0; cells], vec![0.0; cells], vec![0.0; cells]);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let c = (k * ny + j) * nx + i;
                    cx[c] = coupling(nx, i);
                    cy[c] = coupling(ny, j);
                    cz[c] = coupling(nz, k);
                }
            }
        }
        let mut diag = vec![0.0; cells];
        for c in 0..cells {
            diag[c] += cx[c] + cy[c] + cz[c];
            if c % nx > 0 {
                diag[c] += cx[c - 1];
            }
            if (c / nx) % ny > 0 {
                diag[c] += cy[c - nx];
            }
            if c / (nx * ny) > 0 {
                diag[c] += cz[c - nx * ny];
            }
        }
        let mut b: Vec<f64> = (0..cells)
            .map(|c| ((c as f64 * 0.618_034).fract() - 0.5) * 2.0)
            .collect();
        let mean = b.iter().sum::<f64>() / cells as f64;
        b.iter_mut().for_each(|v| *v -= mean);
        let a = Operator {
            dims: n,
            diag,
            cx,
            cy,
            cz,
        };
        (a, b)
    }

    /// Whether P1's multigrid could serve the pressure projection too: its
    /// multigrid-preconditioned CG on the projection's system, to the projection's
    /// tolerance (1e-6). A measurement, not a check (docs/PERFORMANCE.md, "One multigrid
    /// for P1 and the pressure projection?"):
    /// `cargo test --release -p voltrace-render --lib -- --ignored --nocapture poisson`.
    #[test]
    #[ignore]
    fn p1_multigrid_on_the_pressure_poisson_system() {
        let never = AtomicBool::new(false);
        let solver = Solver {
            kind: P1Solver::Multigrid,
            max_iterations: 1000,
            cancel: &never,
        };
        for n in [[32, 32, 32], [64, 64, 48], [128, 128, 96]] {
            let (a, b) = neumann_poisson(n);
            let start = std::time::Instant::now();
            let (_, it, residual) = solver.solve_checked(&a, &b, None, 1e-6).unwrap();
            println!(
                "{n:?}: {it} iterations, relative residual {residual:.2e}, {:.3} s",
                start.elapsed().as_secs_f64()
            );
        }
    }
}
