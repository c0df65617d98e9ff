//! Incompressibility, `div V = 0`, by pressure projection (Chorin 1968): solve the
//! Poisson equation `lap phi = div V` for the cell-centred potential `phi` (m^2/s;
//! the pressure is `p = rho phi / dt`), then `V -= grad phi` on every interior face.
//! With the discrete divergence and gradient of the MAC grid the result's divergence
//! is the solve's residual, so a relative residual `|r| / |b| <= tolerance` means
//! `|div V_after| <= tolerance |div V_before|` (2-norms over cells). Walls keep their
//! zero normal velocity (a homogeneous Neumann condition on `phi`); periodic sides
//! wrap. Both make the system singular (constants), so the right-hand side is made
//! mean-free and `phi` is returned with zero mean.
//!
//! The system `A phi = -h^2 div V`, `A` the 7-point Laplacian (times `-h^2`), is solved
//! by conjugate gradients, preconditioned either by the diagonal (Jacobi) or by one
//! geometric multigrid V-cycle (MGPCG, as McAdams et al. 2010): cell-centred levels
//! coarsened by 2 along every axis with an even count (at least 4), restriction by
//! averaging the children's residuals (computed and restricted in one pass),
//! prolongation by injection, the 7-point stencil rediscretised on every level (each
//! axis's coupling divided by 4 per halving, as `h^2` grows; the Galerkin operator of
//! these transfers would halve it, making the coarse corrections half as large as they
//! should be), two red-black Gauss-Seidel sweeps before (red, black) and after (black,
//! red: the adjoint) or, on a level where a periodic axis has an odd count, two
//! weighted-Jacobi sweeps (omega = 6/7), and Jacobi sweeps on the coarsest level. The
//! V-cycle is a fixed symmetric linear
//! operator, so CG's theory holds. Work is split into z layers, and every reduction
//! adds per-layer partial sums in order: the same bits for any thread count.

use crate::config::PressureSolver;
use crate::field::{min_layers, MIN_LEN};
use crate::field::{ordered_sum, Domain, Field};
use rayon::prelude::*;

/// Weighted-Jacobi damping of the multigrid smoother.
const OMEGA: f64 = 6.0 / 7.0;
/// Weighted-Jacobi sweeps before and after each coarse correction (levels where the
/// red-black colouring does not hold).
const SWEEPS: usize = 2;
/// Red-black Gauss-Seidel sweeps (a red and a black half each) before and after.
const RB_SWEEPS: usize = 2;

/// What one projection did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProjectionStats {
    /// CG iterations.
    pub iterations: usize,
    /// Relative residual reached, `|r| / |b|` (0 when the field was already
    /// divergence-free).
    pub residual: f64,
    /// Whether it reached the tolerance.
    pub converged: bool,
    /// RMS divergence before, 1/s.
    pub divergence_before: f64,
    /// RMS divergence after, 1/s.
    pub divergence_after: f64,
}

/// One level of the multigrid hierarchy (level 0 is the simulation grid).
#[derive(Clone, Debug)]
struct Level {
    n: [usize; 3],
    /// Coupling per axis (1 on the finest level).
    weight: [f64; 3],
    /// Coarsening factor to the next level, per axis (1 or 2).
    factor: [usize; 3],
    periodic: [bool; 3],
    /// Whether the red-black colouring is consistent (no periodic axis of odd length),
    /// so red-black Gauss-Seidel can smooth; else weighted Jacobi.
    red_black: bool,
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
}

impl Level {
    fn new(n: [usize; 3], weight: [f64; 3], periodic: [bool; 3]) -> Self {
        let len = n[0] * n[1] * n[2];
        Self {
            n,
            weight,
            factor: [1; 3],
            periodic,
            red_black: (0..3).all(|a| !periodic[a] || n[a].is_multiple_of(2)),
            x: vec![0.0; len],
            y: vec![0.0; len],
            b: vec![0.0; len],
        }
    }
}

/// The rows beside row `(j, k)` in -y, +y, -z and +z: each its start index and its
/// coupling, 1, or 0 beyond a wall (where the row itself stands in, adding nothing).
/// y wraps when periodic; z always has walls.
#[inline(always)]
fn yz_neighbours(n: [usize; 3], periodic_y: bool, j: usize, k: usize) -> [(usize, f64); 4] {
    let [nx, ny, nz] = n;
    let slab = nx * ny;
    let base = (k * ny + j) * nx;
    let y_minus = if j > 0 {
        (base - nx, 1.0)
    } else if periodic_y {
        (base + (ny - 1) * nx, 1.0)
    } else {
        (base, 0.0)
    };
    let y_plus = if j + 1 < ny {
        (base + nx, 1.0)
    } else if periodic_y {
        (base - (ny - 1) * nx, 1.0)
    } else {
        (base, 0.0)
    };
    let z_minus = if k > 0 {
        (base - slab, 1.0)
    } else {
        (base, 0.0)
    };
    let z_plus = if k + 1 < nz {
        (base + slab, 1.0)
    } else {
        (base, 0.0)
    };
    [y_minus, y_plus, z_minus, z_plus]
}

/// The 7-point operator along the row `(j, k)`: calls `f(i, (A x)_i, 1 / diag_i)` for
/// every `i`. A missing neighbour (beyond a wall) is taken as the cell itself, so it
/// adds nothing to `A x` and is not counted in the diagonal.
#[inline(always)]
fn row(
    x: &[f64],
    n: [usize; 3],
    w: [f64; 3],
    periodic: [bool; 3],
    j: usize,
    k: usize,
    mut f: impl FnMut(usize, f64, f64),
) {
    let [nx, ny, _] = n;
    let base = (k * ny + j) * nx;
    let [(ym, cym), (yp, cyp), (zm, czm), (zp, czp)] = yz_neighbours(n, periodic[1], j, k);
    let d_yz = w[1] * (cym + cyp) + w[2] * (czm + czp);
    let xr = &x[base..base + nx];
    let (xym, xyp) = (&x[ym..ym + nx], &x[yp..yp + nx]);
    let (xzm, xzp) = (&x[zm..zm + nx], &x[zp..zp + nx]);
    let yz = |i: usize| {
        let c2 = 2.0 * xr[i];
        w[1] * (c2 - xym[i] - xyp[i]) + w[2] * (c2 - xzm[i] - xzp[i])
    };
    // The two ends of the row: walls or wrapping
    let px = periodic[0];
    for i in [0, nx - 1] {
        let (l, cl) = if i > 0 {
            (i - 1, 1.0)
        } else if px {
            (nx - 1, 1.0)
        } else {
            (i, 0.0)
        };
        let (r, cr) = if i + 1 < nx {
            (i + 1, 1.0)
        } else if px {
            (0, 1.0)
        } else {
            (i, 0.0)
        };
        let ax = w[0] * (2.0 * xr[i] - xr[l] - xr[r]) + yz(i);
        f(i, ax, 1.0 / (w[0] * (cl + cr) + d_yz));
    }
    // Inside the row
    let inv_diag = 1.0 / (2.0 * w[0] + d_yz);
    for i in 1..nx - 1 {
        let ax = w[0] * (2.0 * xr[i] - xr[i - 1] - xr[i + 1]) + yz(i);
        f(i, ax, inv_diag);
    }
}

/// `sum a b`, deterministic.
fn dot(a: &[f64], b: &[f64], slab: usize) -> f64 {
    ordered_sum(
        a.par_chunks(slab)
            .with_min_len(min_layers(slab))
            .zip(b.par_chunks(slab).with_min_len(min_layers(slab)))
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>())
            .collect(),
    )
}

/// `v -= mean(v)`.
fn remove_mean(v: &mut [f64], slab: usize) {
    let mean = ordered_sum(
        v.par_chunks(slab)
            .with_min_len(min_layers(slab))
            .map(|s| s.iter().sum::<f64>())
            .collect(),
    ) / v.len() as f64;
    v.par_iter_mut()
        .with_min_len(MIN_LEN)
        .for_each(|x| *x -= mean);
}

/// The pressure solver with its multigrid levels and work vectors, reused across steps.
#[derive(Clone, Debug)]
pub struct Projection {
    domain: Domain,
    solver: PressureSolver,
    tolerance: f64,
    max_iterations: usize,
    levels: Vec<Level>,
    b: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl Projection {
    /// A solver for `domain` that stops at relative residual `tolerance` or fails after
    /// `max_iterations`.
    pub fn new(
        domain: &Domain,
        solver: PressureSolver,
        tolerance: f64,
        max_iterations: usize,
    ) -> Self {
        let periodic = [domain.periodic, domain.periodic, false];
        let mut levels = vec![Level::new(domain.n, [1.0; 3], periodic)];
        if solver == PressureSolver::Multigrid {
            // Coarsen every axis with an even count of at least 4, while any can be
            loop {
                let last = levels.last_mut().expect("a level");
                let factor = last.n.map(|n| if n % 2 == 0 && n >= 4 { 2 } else { 1 });
                let cells: usize = last.n.iter().product();
                if factor == [1; 3] || cells <= 64 {
                    break;
                }
                last.factor = factor;
                let n = [0, 1, 2].map(|a| last.n[a] / factor[a]);
                let weight = [0, 1, 2].map(|a| last.weight[a] / (factor[a] * factor[a]) as f64);
                levels.push(Level::new(n, weight, periodic));
            }
        }
        let len = domain.cells();
        Self {
            domain: *domain,
            solver,
            tolerance,
            max_iterations,
            levels,
            b: vec![0.0; len],
            r: vec![0.0; len],
            z: vec![0.0; len],
            p: vec![0.0; len],
            q: vec![0.0; len],
        }
    }

    /// Multigrid levels, finest first (1 for the Jacobi preconditioner).
    pub fn level_dims(&self) -> Vec<[usize; 3]> {
        self.levels.iter().map(|l| l.n).collect()
    }

    /// Makes `(u, v, w)` divergence-free, starting the solve from `phi` (the previous
    /// step's potential) and leaving the new one there.
    pub fn project(
        &mut self,
        u: &mut Field,
        v: &mut Field,
        w: &mut Field,
        phi: &mut Field,
    ) -> ProjectionStats {
        let d = self.domain;
        let h = d.h;
        let slab = d.n[0] * d.n[1];
        let cells = d.cells() as f64;

        // Right-hand side: -h^2 div V, made mean-free
        divergence(&d, u, v, w, &mut self.b);
        let div_before = (dot(&self.b, &self.b, slab) / cells).sqrt();
        self.b
            .par_iter_mut()
            .with_min_len(MIN_LEN)
            .for_each(|x| *x *= -h * h);
        remove_mean(&mut self.b, slab);

        // Solve, then subtract the gradient
        let (iterations, residual, converged) = self.solve(&mut phi.data);
        subtract_gradient(&d, &phi.data, u, v, w);

        divergence(&d, u, v, w, &mut self.r);
        let div_after = (dot(&self.r, &self.r, slab) / cells).sqrt();
        ProjectionStats {
            iterations,
            residual,
            converged,
            divergence_before: div_before,
            divergence_after: div_after,
        }
    }

    /// Preconditioned CG on `A x = b` from the initial guess `x`:
    /// `(iterations, |r| / |b|, converged)`. The vector passes are fused (the
    /// operator with `p . q`, the updates of `x` and `r` with `r . r`, the mean of `z`
    /// with `r . z` and the update of `p`), each a sum of per-layer partial sums in
    /// layer order.
    fn solve(&mut self, x: &mut [f64]) -> (usize, f64, bool) {
        let l0 = &self.levels[0];
        let (n, w, per) = (l0.n, l0.weight, l0.periodic);
        let slab = n[0] * n[1];
        let ml = min_layers(slab);
        let b_norm = dot(&self.b, &self.b, slab).sqrt();
        if b_norm == 0.0 {
            x.par_iter_mut()
                .with_min_len(MIN_LEN)
                .for_each(|v| *v = 0.0);
            return (0, 0.0, true);
        }
        remove_mean(x, slab);
        // r = b - A x
        let rr = ordered_sum(
            self.r
                .par_chunks_mut(slab)
                .with_min_len(ml)
                .zip(self.b.par_chunks(slab).with_min_len(ml))
                .enumerate()
                .map(|(k, (rs, bs))| {
                    let mut sum = 0.0;
                    for j in 0..n[1] {
                        let (rr, br) = (&mut rs[j * n[0]..(j + 1) * n[0]], &bs[j * n[0]..]);
                        row(x, n, w, per, j, k, |i, ax, _| {
                            let v = br[i] - ax;
                            rr[i] = v;
                            sum += v * v;
                        });
                    }
                    sum
                })
                .collect(),
        );
        let mut r_norm = rr.sqrt();
        let target = self.tolerance * b_norm;
        if r_norm <= target {
            return (0, r_norm / b_norm, true);
        }
        self.precondition();
        let mut rz = self.update_direction();
        for it in 1..=self.max_iterations {
            let pq = apply_dot(n, w, per, &self.p, &mut self.q);
            if pq.is_nan() || pq <= 0.0 {
                return (it, r_norm / b_norm, false);
            }
            let alpha = rz / pq;
            let rr = ordered_sum(
                x.par_chunks_mut(slab)
                    .with_min_len(ml)
                    .zip(self.r.par_chunks_mut(slab).with_min_len(ml))
                    .zip(self.p.par_chunks(slab).with_min_len(ml))
                    .zip(self.q.par_chunks(slab).with_min_len(ml))
                    .map(|(((xs, rs), ps), qs)| {
                        let mut sum = 0.0;
                        for (((x, r), p), q) in xs.iter_mut().zip(rs.iter_mut()).zip(ps).zip(qs) {
                            *x += alpha * p;
                            *r -= alpha * q;
                            sum += *r * *r;
                        }
                        sum
                    })
                    .collect(),
            );
            r_norm = rr.sqrt();
            if r_norm <= target {
                remove_mean(x, slab);
                return (it, r_norm / b_norm, true);
            }
            self.precondition();
            let rz_new = self.update_direction_beta(rz);
            rz = rz_new;
        }
        remove_mean(x, slab);
        (self.max_iterations, r_norm / b_norm, false)
    }

    /// `p = (z - mean z)`: the first search direction; returns `r . (z - mean z)`.
    fn update_direction(&mut self) -> f64 {
        let slab = self.levels[0].n[0] * self.levels[0].n[1];
        let (rz, mean) = self.z_moments(slab);
        let ml = min_layers(slab);
        self.p
            .par_chunks_mut(slab)
            .with_min_len(ml)
            .zip(self.z.par_chunks(slab).with_min_len(ml))
            .for_each(|(ps, zs)| {
                for (p, z) in ps.iter_mut().zip(zs) {
                    *p = z - mean;
                }
            });
        rz
    }

    /// `p = (z - mean z) + beta p` with `beta = r . z / rz_old`; returns the new
    /// `r . (z - mean z)`.
    fn update_direction_beta(&mut self, rz_old: f64) -> f64 {
        let slab = self.levels[0].n[0] * self.levels[0].n[1];
        let (rz, mean) = self.z_moments(slab);
        let beta = rz / rz_old;
        let ml = min_layers(slab);
        self.p
            .par_chunks_mut(slab)
            .with_min_len(ml)
            .zip(self.z.par_chunks(slab).with_min_len(ml))
            .for_each(|(ps, zs)| {
                for (p, z) in ps.iter_mut().zip(zs) {
                    *p = (z - mean) + beta * *p;
                }
            });
        rz
    }

    /// `(r . (z - mean z), mean z)` in one pass (`sum z`, `r . z`, `sum r`).
    fn z_moments(&self, slab: usize) -> (f64, f64) {
        let ml = min_layers(slab);
        let parts: Vec<[f64; 3]> = self
            .z
            .par_chunks(slab)
            .with_min_len(ml)
            .zip(self.r.par_chunks(slab).with_min_len(ml))
            .map(|(zs, rs)| {
                let mut s = [0.0; 3];
                for (z, r) in zs.iter().zip(rs) {
                    s[0] += z;
                    s[1] += r * z;
                    s[2] += r;
                }
                s
            })
            .collect();
        let mut t = [0.0; 3];
        for s in &parts {
            for a in 0..3 {
                t[a] += s[a];
            }
        }
        let mean = t[0] / self.z.len() as f64;
        (t[1] - mean * t[2], mean)
    }

    /// `z = M^-1 r` (its mean is taken out where it is used).
    fn precondition(&mut self) {
        let l0 = &self.levels[0];
        match self.solver {
            PressureSolver::Jacobi => {
                let (n, w, per) = (l0.n, l0.weight, l0.periodic);
                let [nx, ny, _] = n;
                let r = &self.r;
                self.z
                    .par_chunks_mut(nx * ny)
                    .with_min_len(min_layers(nx * ny))
                    .enumerate()
                    .for_each(|(k, zs)| {
                        for j in 0..ny {
                            let base = (k * ny + j) * nx;
                            let rr = &r[base..base + nx];
                            let zr = &mut zs[j * nx..(j + 1) * nx];
                            row(r, n, w, per, j, k, |i, _, inv_diag| {
                                zr[i] = rr[i] * inv_diag
                            });
                        }
                    });
            }
            PressureSolver::Multigrid => {
                // The finest level works on r and z in place (no copies)
                std::mem::swap(&mut self.levels[0].b, &mut self.r);
                std::mem::swap(&mut self.levels[0].x, &mut self.z);
                vcycle(&mut self.levels);
                std::mem::swap(&mut self.levels[0].b, &mut self.r);
                std::mem::swap(&mut self.levels[0].x, &mut self.z);
            }
        }
    }
}

/// `q = A p`, returning `p . q` (per-layer sums in order).
fn apply_dot(n: [usize; 3], w: [f64; 3], per: [bool; 3], p: &[f64], q: &mut [f64]) -> f64 {
    let [nx, ny, _] = n;
    let slab = nx * ny;
    ordered_sum(
        q.par_chunks_mut(slab)
            .with_min_len(min_layers(slab))
            .enumerate()
            .map(|(k, qs)| {
                let mut sum = 0.0;
                for j in 0..ny {
                    let base = (k * ny + j) * nx;
                    let pr = &p[base..base + nx];
                    let qr = &mut qs[j * nx..(j + 1) * nx];
                    row(p, n, w, per, j, k, |i, ax, _| {
                        qr[i] = ax;
                        sum += pr[i] * ax;
                    });
                }
                sum
            })
            .collect(),
    )
}

/// One weighted-Jacobi sweep on a level: `x <- x + omega D^-1 (b - A x)`.
fn jacobi(l: &mut Level) {
    let (n, w, per) = (l.n, l.weight, l.periodic);
    let [nx, ny, _] = n;
    let (x, b) = (&l.x, &l.b);
    l.y.par_chunks_mut(nx * ny)
        .with_min_len(min_layers(nx * ny))
        .enumerate()
        .for_each(|(k, ys)| {
            for j in 0..ny {
                let base = (k * ny + j) * nx;
                let (xr, br) = (&x[base..base + nx], &b[base..base + nx]);
                let yr = &mut ys[j * nx..(j + 1) * nx];
                row(x, n, w, per, j, k, |i, ax, inv_diag| {
                    yr[i] = xr[i] + OMEGA * inv_diag * (br[i] - ax);
                });
            }
        });
    std::mem::swap(&mut l.x, &mut l.y);
}

/// A pointer to a level's `x` shared by the tasks of one red-black half-sweep.
///
/// Invariant: while the tasks hold it, each cell is written by at most one task (the
/// one of its layer k), and a cell one task writes is read by no other: a half-sweep
/// writes the cells of one colour and reads, from other layers, only their z
/// neighbours, which are of the other colour because z never wraps (walls at the
/// bottom and top).
#[derive(Clone, Copy)]
struct SharedX(*mut f64);
// SAFETY: f64 is Send and Sync; by the invariant above no two tasks access one value
// where either writes it, so sending the pointer to another task makes no data race.
unsafe impl Send for SharedX {}
// SAFETY: as for `Send`: shared copies write only disjoint cells (the invariant above).
unsafe impl Sync for SharedX {}

/// One Gauss-Seidel half-sweep over the cells `(i, j, k)` with `(i + j + k) % 2 ==
/// colour`, in place: `x_c = (b_c + sum_nb w x_nb) / diag_c`. The cells of one colour
/// neighbour only cells of the other (the level's `red_black` flag), so the result
/// does not depend on the order or on the threads.
fn gauss_seidel_half(l: &mut Level, colour: usize) {
    debug_assert!(l.red_black);
    let (n, w, per) = (l.n, l.weight, l.periodic);
    let [nx, ny, nz] = n;
    let slab = nx * ny;
    let len = l.x.len();
    let xp = SharedX(l.x.as_mut_ptr());
    let b = &l.b;
    (0..nz)
        .into_par_iter()
        .with_min_len(min_layers(slab))
        .for_each(move |k| {
            let xp = xp;
            for j in 0..ny {
                let base = (k * ny + j) * nx;
                let [(ym, cym), (yp, cyp), (zm, czm), (zp, czp)] = yz_neighbours(n, per[1], j, k);
                let d_yz = w[1] * (cym + cyp) + w[2] * (czm + czp);
                let (wy_m, wy_p, wz_m, wz_p) = (w[1] * cym, w[1] * cyp, w[2] * czm, w[2] * czp);
                let start = (colour + j + k) % 2;
                let br = &b[base..base + nx];
                for i in (start..nx).step_by(2) {
                    let (l_i, cl) = if i > 0 {
                        (i - 1, 1.0)
                    } else if per[0] {
                        (nx - 1, 1.0)
                    } else {
                        (i, 0.0)
                    };
                    let (r_i, cr) = if i + 1 < nx {
                        (i + 1, 1.0)
                    } else if per[0] {
                        (0, 1.0)
                    } else {
                        (i, 0.0)
                    };
                    let idx = [base + l_i, base + r_i, ym + i, yp + i, zm + i, zp + i];
                    assert!(idx.iter().all(|&q| q < len) && base + i < len);
                    // SAFETY: every index is inside `x` (`len` is its length; checked
                    // above); the values read are of the other colour (not written in
                    // this half-sweep), or in this task's own rows, or, with a zero
                    // weight, this task's own cell, and the one written is this task's
                    // (see `SharedX`). `l.x` is borrowed mutably for the whole sweep.
                    let v = unsafe {
                        let g = |q: usize| xp.0.add(q).read();
                        w[0] * (cl * g(idx[0]) + cr * g(idx[1]))
                            + wy_m * g(idx[2])
                            + wy_p * g(idx[3])
                            + wz_m * g(idx[4])
                            + wz_p * g(idx[5])
                    };
                    let diag = w[0] * (cl + cr) + d_yz;
                    // SAFETY: base + i < len (checked above) and cell (i, j, k) is
                    // written by this task alone, read by no other (see `SharedX`)
                    unsafe { xp.0.add(base + i).write((br[i] + v) / diag) };
                }
            }
        });
}

/// The pre-smoother from `x = 0`: red-black Gauss-Seidel (red, then black) or
/// weighted Jacobi; [`post_smooth`] is its adjoint (black, then red), which keeps the
/// V-cycle symmetric.
fn pre_smooth(l: &mut Level) {
    if l.red_black {
        for _ in 0..RB_SWEEPS {
            gauss_seidel_half(l, 0);
            gauss_seidel_half(l, 1);
        }
    } else {
        for _ in 0..SWEEPS {
            jacobi(l);
        }
    }
}

/// The adjoint of [`pre_smooth`].
fn post_smooth(l: &mut Level) {
    if l.red_black {
        for _ in 0..RB_SWEEPS {
            gauss_seidel_half(l, 1);
            gauss_seidel_half(l, 0);
        }
    } else {
        for _ in 0..SWEEPS {
            jacobi(l);
        }
    }
}

/// One V-cycle: `levels[0].x = V(levels[0].b)`, from zero.
fn vcycle(levels: &mut [Level]) {
    let (cur, rest) = levels.split_first_mut().expect("a level");
    cur.x.iter_mut().for_each(|v| *v = 0.0);
    if rest.is_empty() {
        // Coarsest: enough sweeps to cross it a few times
        let m = *cur.n.iter().max().expect("3 axes");
        for _ in 0..(2 * m * m).clamp(2 * SWEEPS, 200) {
            jacobi(cur);
        }
        return;
    }
    pre_smooth(cur);
    // The residual b - A x, averaged over the children into the next level's b
    let (n, w, per) = (cur.n, cur.weight, cur.periodic);
    let next = &mut rest[0];
    let f = cur.factor;
    let [cx, cy, _] = next.n;
    let inv = 1.0 / (f[0] * f[1] * f[2]) as f64;
    let (x, b) = (&cur.x, &cur.b);
    next.b
        .par_chunks_mut(cx * cy)
        .with_min_len(min_layers(cx * cy))
        .enumerate()
        .for_each_init(
            || vec![0.0; n[0]],
            |res, (kc, bs)| {
                bs.iter_mut().for_each(|v| *v = 0.0);
                for dk in 0..f[2] {
                    let k = kc * f[2] + dk;
                    for j in 0..n[1] {
                        let base = (k * n[1] + j) * n[0];
                        let br = &b[base..base + n[0]];
                        row(x, n, w, per, j, k, |i, ax, _| res[i] = br[i] - ax);
                        let out = &mut bs[(j / f[1]) * cx..(j / f[1] + 1) * cx];
                        if f[0] == 2 {
                            for (o, pair) in out.iter_mut().zip(res.chunks_exact(2)) {
                                *o += pair[0] + pair[1];
                            }
                        } else {
                            for (o, r) in out.iter_mut().zip(res.iter()) {
                                *o += r;
                            }
                        }
                    }
                }
                bs.iter_mut().for_each(|v| *v *= inv);
            },
        );
    vcycle(rest);
    // Prolong (inject) and correct
    let coarse = &rest[0];
    let cn = coarse.n;
    let [nx, ny, _] = n;
    cur.x
        .par_chunks_mut(nx * ny)
        .with_min_len(min_layers(nx * ny))
        .enumerate()
        .for_each(|(k, xs)| {
            for j in 0..ny {
                let crow = &coarse.x[((k / f[2]) * cn[1] + j / f[1]) * cn[0]..][..cn[0]];
                let xr = &mut xs[j * nx..(j + 1) * nx];
                if f[0] == 2 {
                    for (pair, c) in xr.chunks_exact_mut(2).zip(crow) {
                        pair[0] += *c;
                        pair[1] += *c;
                    }
                } else {
                    for (x, c) in xr.iter_mut().zip(crow) {
                        *x += *c;
                    }
                }
            }
        });
    post_smooth(cur);
}

/// The MAC divergence of `(u, v, w)` at every cell, 1/s.
pub fn divergence(domain: &Domain, u: &Field, v: &Field, w: &Field, out: &mut [f64]) {
    let [nx, ny, _] = domain.n;
    let inv_h = 1.0 / domain.h;
    out.par_chunks_mut(nx * ny)
        .with_min_len(min_layers(nx * ny))
        .enumerate()
        .for_each(|(k, slab)| {
            for j in 0..ny {
                for i in 0..nx {
                    let i1 = if i + 1 < u.dims[0] { i + 1 } else { 0 };
                    let j1 = if j + 1 < v.dims[1] { j + 1 } else { 0 };
                    let du = u.get(i1, j, k) - u.get(i, j, k);
                    let dv = v.get(i, j1, k) - v.get(i, j, k);
                    let dw = w.get(i, j, k + 1) - w.get(i, j, k);
                    slab[j * nx + i] = (du + dv + dw) * inv_h;
                }
            }
        });
}

/// `V -= grad phi` on every face between two cells (wall faces keep zero).
fn subtract_gradient(domain: &Domain, phi: &[f64], u: &mut Field, v: &mut Field, w: &mut Field) {
    let [nx, ny, nz] = domain.n;
    let inv_h = 1.0 / domain.h;
    let cell = |i: usize, j: usize, k: usize| phi[(k * ny + j) * nx + i];
    let periodic = domain.periodic;
    // x faces: face i lies between cells i - 1 and i
    let [ux, uy, _] = u.dims;
    u.data
        .par_chunks_mut(ux * uy)
        .with_min_len(min_layers(ux * uy))
        .enumerate()
        .for_each(|(k, s)| {
            for j in 0..ny {
                for i in 0..ux {
                    let (l, r) = match (i, periodic) {
                        (0, true) => (nx - 1, 0),
                        (0, false) => continue,
                        (i, _) if i == nx => continue,
                        (i, _) => (i - 1, i),
                    };
                    s[j * ux + i] -= (cell(r, j, k) - cell(l, j, k)) * inv_h;
                }
            }
        });
    let [vx, vy, _] = v.dims;
    v.data
        .par_chunks_mut(vx * vy)
        .with_min_len(min_layers(vx * vy))
        .enumerate()
        .for_each(|(k, s)| {
            for j in 0..vy {
                let (l, r) = match (j, periodic) {
                    (0, true) => (ny - 1, 0),
                    (0, false) => continue,
                    (j, _) if j == ny => continue,
                    (j, _) => (j - 1, j),
                };
                for i in 0..nx {
                    s[j * vx + i] -= (cell(i, r, k) - cell(i, l, k)) * inv_h;
                }
            }
        });
    let [wx, wy, _] = w.dims;
    w.data
        .par_chunks_mut(wx * wy)
        .with_min_len(min_layers(wx * wy))
        .enumerate()
        .for_each(|(k, s)| {
            if k == 0 || k == nz {
                return;
            }
            for j in 0..ny {
                for i in 0..nx {
                    s[j * wx + i] -= (cell(i, j, k) - cell(i, j, k - 1)) * inv_h;
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hierarchy_shapes() {
        let d = Domain {
            n: [128, 128, 96],
            h: 50.0,
            periodic: false,
        };
        let p = Projection::new(&d, PressureSolver::Multigrid, 1e-6, 100);
        assert_eq!(
            p.level_dims(),
            vec![
                [128, 128, 96],
                [64, 64, 48],
                [32, 32, 24],
                [16, 16, 12],
                [8, 8, 6],
                [4, 4, 3]
            ]
        );
        let d = Domain {
            n: [10, 10, 20],
            ..d
        };
        let p = Projection::new(&d, PressureSolver::Multigrid, 1e-6, 100);
        assert_eq!(p.level_dims(), vec![[10, 10, 20], [5, 5, 10], [5, 5, 5]]);
    }
}
