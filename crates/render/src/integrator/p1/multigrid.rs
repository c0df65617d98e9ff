//! A multigrid V-cycle for the P1 diffusion system (docs/THEORY.md §5.6), used as the
//! preconditioner of conjugate gradients (`p1_solver = "mg"`).
//!
//! Coarsening by aggregation: every 2 x 2 x 2 block of cells is one coarse cell, the
//! prolongation P copies a coarse value to its cells, restriction is P^T (sums), and the
//! coarse operator is the Galerkin product P^T A P, again a 7-point operator: its
//! diagonal is the block's diagonals minus twice the conductances inside the block, its
//! conductances the sums of those crossing each block face. Smoothing is red-black
//! Gauss-Seidel, red then black before the coarse correction and black then red after,
//! so the cycle is a symmetric operator, as conjugate gradients needs. Each half-sweep
//! updates one colour from the other only, so it runs in place, in parallel over z-slabs,
//! and its result does not depend on the thread count (tested). The coarse correction
//! is scaled by a constant (`COARSE_SCALE`), which keeps the cycle symmetric.
//!
//! Cost: the levels are stored and smoothed in f32 (`Hierarchy::<f32>`: half the memory
//! traffic; conjugate gradients around it stays f64, and the cycle is symmetric to f32
//! rounding, tested); the residual is computed row by row and restricted in the same
//! pass; no copies of the iterate are made.

use super::operator::Operator;
use rayon::prelude::*;
use std::ops::{Add, Mul, Sub};

/// Coarsening stops when no axis has more cells than this.
const COARSEST: usize = 4;
/// Gauss-Seidel sweeps before and after the coarse correction.
const SMOOTHING: usize = 2;
/// The coarse correction is scaled by this: piecewise-constant aggregation
/// under-corrects smooth errors, and a constant factor keeps the cycle symmetric
/// (chosen by the iteration counts in docs/PERFORMANCE.md).
const COARSE_SCALE: f64 = 1.6;
/// Symmetric sweeps that stand in for a solve on the coarsest level.
const COARSEST_SWEEPS: usize = 16;

/// The number type the cycle smooths in: f64 (exact tests) or f32 (the solver's
/// preconditioner: half the memory traffic; conjugate gradients itself stays f64).
pub(super) trait Real:
    Copy + Send + Sync + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + 'static
{
    const ZERO: Self;
    fn from_f64(v: f64) -> Self;
    fn to_f64(self) -> f64;
}
impl Real for f64 {
    const ZERO: Self = 0.0;
    #[inline]
    fn from_f64(v: f64) -> Self {
        v
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
}
impl Real for f32 {
    const ZERO: Self = 0.0;
    #[inline]
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

/// One level's 7-point operator in the cycle's number type, with its inverse diagonal.
struct Level<T> {
    dims: [usize; 3],
    inv_diag: Vec<T>,
    diag: Vec<T>,
    cx: Vec<T>,
    cy: Vec<T>,
    cz: Vec<T>,
}

impl<T: Real> Level<T> {
    fn new(a: &Operator) -> Self {
        let conv = |v: &[f64]| -> Vec<T> { v.par_iter().map(|&x| T::from_f64(x)).collect() };
        Self {
            dims: a.dims,
            inv_diag: a.diag.par_iter().map(|&d| T::from_f64(1.0 / d)).collect(),
            diag: conv(&a.diag),
            cx: conv(&a.cx),
            cy: conv(&a.cy),
            cz: conv(&a.cz),
        }
    }
}

/// The operators of every level, in the cycle's number type, and the work vectors.
pub(super) struct Hierarchy<T> {
    levels: Vec<Level<T>>,
    smoothing: usize,
    scale: f64,
}

impl<T: Real> Hierarchy<T> {
    pub(super) fn new(fine: &Operator) -> Self {
        let mut ops: Vec<Operator> = Vec::new();
        let mut levels = vec![Level::new(fine)];
        loop {
            let top = ops.last().unwrap_or(fine);
            if top.dims.iter().all(|&n| n <= COARSEST) {
                break;
            }
            let next = galerkin(top);
            levels.push(Level::new(&next));
            ops.push(next);
        }
        Self {
            levels,
            smoothing: SMOOTHING,
            scale: COARSE_SCALE,
        }
    }

    /// z = M^-1 r for the V-cycle's symmetric operator M ~ A.
    pub(super) fn v_cycle(&self, r: &[f64], z: &mut [f64]) {
        let rt: Vec<T> = r.par_iter().map(|&v| T::from_f64(v)).collect();
        let mut zt = vec![T::ZERO; r.len()];
        self.cycle(0, &rt, &mut zt);
        z.par_iter_mut()
            .zip(&zt)
            .for_each(|(z, &v)| *z = v.to_f64());
    }

    fn cycle(&self, l: usize, r: &[T], z: &mut [T]) {
        let a = &self.levels[l];
        z.par_iter_mut().for_each(|v| *v = T::ZERO);
        if l + 1 == self.levels.len() {
            for _ in 0..COARSEST_SWEEPS {
                gauss_seidel(a, r, z, [0, 1]);
                gauss_seidel(a, r, z, [1, 0]);
            }
            return;
        }
        for _ in 0..self.smoothing {
            gauss_seidel(a, r, z, [0, 1]);
        }
        let c = &self.levels[l + 1];
        let rc = restrict_residual(a, c.dims, r, z);
        let mut zc = vec![T::ZERO; rc.len()];
        self.cycle(l + 1, &rc, &mut zc);
        let s = T::from_f64(self.scale);
        zc.par_iter_mut().for_each(|v| *v = *v * s);
        prolong_add(a.dims, c.dims, &zc, z);
        for _ in 0..self.smoothing {
            gauss_seidel(a, r, z, [1, 0]);
        }
    }
}

/// P^T (r - A z): the residual of each fine cell, summed over its 2 x 2 x 2 block, in one
/// pass, in parallel over coarse z-slabs (each sums its two fine slabs in a fixed order).
fn restrict_residual<T: Real>(a: &Level<T>, cdims: [usize; 3], r: &[T], z: &[T]) -> Vec<T> {
    let [nx, ny, nz] = a.dims;
    let slab = nx * ny;
    let cslab = cdims[0] * cdims[1];
    let mut rc = vec![T::ZERO; cslab * cdims[2]];
    rc.par_chunks_mut(cslab).enumerate().for_each(|(kc, rcs)| {
        let mut row = vec![T::ZERO; nx];
        for k in 2 * kc..(2 * kc + 2).min(nz) {
            for j in 0..ny {
                residual_row(a, r, z, j, k, &mut row);
                let out = &mut rcs[(j / 2) * cdims[0]..(j / 2 + 1) * cdims[0]];
                for (i, v) in row.iter().enumerate() {
                    out[i / 2] = out[i / 2] + *v;
                }
            }
        }
        let _ = slab;
    });
    rc
}

/// One row (j, k) of r - A z.
#[inline]
fn residual_row<T: Real>(a: &Level<T>, r: &[T], z: &[T], j: usize, k: usize, out: &mut [T]) {
    let [nx, ny, nz] = a.dims;
    let slab = nx * ny;
    let b = k * slab + j * nx;
    let zr = &z[b..b + nx];
    let rr = &r[b..b + nx];
    let d = &a.diag[b..b + nx];
    let cx = &a.cx[b..b + nx];
    for i in 0..nx {
        out[i] = rr[i] - d[i] * zr[i];
    }
    for i in 0..nx - 1 {
        let f = cx[i] * zr[i + 1];
        let g = cx[i] * zr[i];
        out[i] = out[i] + f;
        out[i + 1] = out[i + 1] + g;
    }
    // y neighbours: +y with this row's cy, -y with the row below's.
    if j + 1 < ny {
        let (c, zn) = (&a.cy[b..b + nx], &z[b + nx..b + 2 * nx]);
        for i in 0..nx {
            out[i] = out[i] + c[i] * zn[i];
        }
    }
    if j > 0 {
        let (c, zn) = (&a.cy[b - nx..b], &z[b - nx..b]);
        for i in 0..nx {
            out[i] = out[i] + c[i] * zn[i];
        }
    }
    if k + 1 < nz {
        let (c, zn) = (&a.cz[b..b + nx], &z[b + slab..b + slab + nx]);
        for i in 0..nx {
            out[i] = out[i] + c[i] * zn[i];
        }
    }
    if k > 0 {
        let (c, zn) = (&a.cz[b - slab..b - slab + nx], &z[b - slab..b - slab + nx]);
        for i in 0..nx {
            out[i] = out[i] + c[i] * zn[i];
        }
    }
}

/// z += P zc (each coarse value added to its 2 x 2 x 2 cells), in parallel over fine slabs.
fn prolong_add<T: Real>(dims: [usize; 3], cdims: [usize; 3], zc: &[T], z: &mut [T]) {
    let [nx, ny, _] = dims;
    let cslab = cdims[0] * cdims[1];
    z.par_chunks_mut(nx * ny).enumerate().for_each(|(k, zs)| {
        for j in 0..ny {
            let src = &zc[(k / 2) * cslab + (j / 2) * cdims[0]..][..cdims[0]];
            for (i, v) in zs[j * nx..(j + 1) * nx].iter_mut().enumerate() {
                *v = *v + src[i / 2];
            }
        }
    });
}

/// Calls `f(cell index, coarse cell coordinates)` for every cell of a `dims` grid.
fn for_each_cell(dims: [usize; 3], mut f: impl FnMut(usize, [usize; 3])) {
    let [nx, ny, nz] = dims;
    let mut cell = 0;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                f(cell, [i / 2, j / 2, k / 2]);
                cell += 1;
            }
        }
    }
}

#[inline]
fn coarse_index(dims: [usize; 3], [i, j, k]: [usize; 3]) -> usize {
    (k * dims[1] + j) * dims[0] + i
}

/// The Galerkin coarse operator P^T A P of 2 x 2 x 2 aggregation.
fn galerkin(a: &Operator) -> Operator {
    let [nx, ny, nz] = a.dims;
    let dims = [nx.div_ceil(2), ny.div_ceil(2), nz.div_ceil(2)];
    let n = dims[0] * dims[1] * dims[2];
    let mut c = Operator {
        dims,
        diag: vec![0.0; n],
        cx: vec![0.0; n],
        cy: vec![0.0; n],
        cz: vec![0.0; n],
    };
    let slab = nx * ny;
    for_each_cell(a.dims, |cell, coarse| {
        let ci = coarse_index(dims, coarse);
        let (i, j, k) = (cell % nx, (cell / nx) % ny, cell / slab);
        c.diag[ci] += a.diag[cell];
        // Each conductance to a +neighbour: inside the block (from an even index) it adds
        // -2c to the coarse diagonal (both off-diagonal entries), across a block face it
        // joins the coarse conductance.
        if i + 1 < nx {
            if i % 2 == 0 {
                c.diag[ci] -= 2.0 * a.cx[cell];
            } else {
                c.cx[ci] += a.cx[cell];
            }
        }
        if j + 1 < ny {
            if j % 2 == 0 {
                c.diag[ci] -= 2.0 * a.cy[cell];
            } else {
                c.cy[ci] += a.cy[cell];
            }
        }
        if k + 1 < nz {
            if k % 2 == 0 {
                c.diag[ci] -= 2.0 * a.cz[cell];
            } else {
                c.cz[ci] += a.cz[cell];
            }
        }
    });
    c
}

/// A raw pointer shared by the workers of one half-sweep (see `gauss_seidel`).
///
/// Invariant: while the workers hold it, each element of the slice it points into is
/// written by at most one worker, and an element one worker writes is read by no
/// other (a half-sweep writes the cells of one colour and reads only the other's).
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
// SAFETY: moving the pointer to another thread lets that thread read and write `T`
// values in place, which needs `T: Send + Sync`; the disjointness invariant above
// (kept by `gauss_seidel`, the only user) rules out data races.
unsafe impl<T: Send + Sync> Send for Shared<T> {}
// SAFETY: as for `Send`: shared copies only ever touch disjoint elements for writing
// (the invariant above), and `T: Send + Sync` allows the accesses from several threads.
unsafe impl<T: Send + Sync> Sync for Shared<T> {}
impl<T> Shared<T> {
    /// The pointer (a method, so that closures capture the whole `Sync` wrapper).
    #[inline]
    fn ptr(self) -> *mut T {
        self.0
    }
}

/// Red-black Gauss-Seidel on A z = r: the cells of colour `order[0]`, then `order[1]`
/// (colour = (i + j + k) mod 2), each half-sweep in place and in parallel over z-slabs.
/// A half-sweep writes only cells of its colour and reads only the other colour's (its
/// 7-point neighbours), so the workers never touch a value another one writes and the
/// result does not depend on the thread count or schedule.
fn gauss_seidel<T: Real>(a: &Level<T>, r: &[T], z: &mut [T], order: [usize; 2]) {
    let [nx, ny, nz] = a.dims;
    let slab = nx * ny;
    assert_eq!(z.len(), slab * nz);
    assert!(r.len() == z.len() && a.diag.len() == z.len());
    // The unchecked reads below index these arrays by cell.
    assert!([a.cx.len(), a.cy.len(), a.cz.len(), a.inv_diag.len()]
        .iter()
        .all(|&n| n == z.len()));
    let zp = Shared(z.as_mut_ptr());
    for colour in order {
        (0..nz).into_par_iter().for_each(|k| {
            let zp = zp.ptr();
            for j in 0..ny {
                let b = k * slab + j * nx;
                let (up_y, dn_y, up_z, dn_z) = (j + 1 < ny, j > 0, k + 1 < nz, k > 0);
                let mut i = (j + k + colour) % 2;
                while i < nx {
                    let c = b + i;
                    // SAFETY: c = k * slab + j * nx + i < nz * slab = z.len(), and each
                    // neighbour is read only under the condition that keeps it inside
                    // the grid (i + 1 < nx, i > 0, up_y, ...); r, cx, cy, cz, diag and
                    // inv_diag have z.len() elements (the asserts above). This
                    // half-sweep writes only cells of `colour`, each from the one worker
                    // of its slab k, and reads z only at their neighbours, all of the
                    // other colour (no wrap-around: the grid has walls) and written by
                    // no worker during it; `z` is borrowed mutably for the whole sweep.
                    unsafe {
                        let zr = |c: usize| *zp.add(c);
                        let mut s = *r.get_unchecked(c);
                        if i + 1 < nx {
                            s = s + *a.cx.get_unchecked(c) * zr(c + 1);
                        }
                        if i > 0 {
                            s = s + *a.cx.get_unchecked(c - 1) * zr(c - 1);
                        }
                        if up_y {
                            s = s + *a.cy.get_unchecked(c) * zr(c + nx);
                        }
                        if dn_y {
                            s = s + *a.cy.get_unchecked(c - nx) * zr(c - nx);
                        }
                        if up_z {
                            s = s + *a.cz.get_unchecked(c) * zr(c + slab);
                        }
                        if dn_z {
                            s = s + *a.cz.get_unchecked(c - slab) * zr(c - slab);
                        }
                        *zp.add(c) = s * *a.inv_diag.get_unchecked(c);
                    }
                    i += 2;
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random symmetric M-matrix on a `dims` grid: conductances in (0.5, 1.5),
    /// diagonal their sum plus an absorption in (0, 0.1).
    fn operator(dims: [usize; 3]) -> Operator {
        let n = dims.iter().product();
        let mut s = 7u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let [nx, ny, nz] = dims;
        let mut a = Operator {
            dims,
            diag: vec![0.0; n],
            cx: (0..n).map(|_| 0.5 + rnd()).collect(),
            cy: (0..n).map(|_| 0.5 + rnd()).collect(),
            cz: (0..n).map(|_| 0.5 + rnd()).collect(),
        };
        for c in 0..n {
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            let mut d = 0.1 * rnd();
            if i + 1 < nx {
                d += a.cx[c];
            } else {
                a.cx[c] = 0.0;
            }
            if i > 0 {
                d += a.cx[c - 1];
            }
            if j + 1 < ny {
                d += a.cy[c];
            } else {
                a.cy[c] = 0.0;
            }
            if j > 0 {
                d += a.cy[c - nx];
            }
            if k + 1 < nz {
                d += a.cz[c];
            } else {
                a.cz[c] = 0.0;
            }
            if k > 0 {
                d += a.cz[c - nx * ny];
            }
            a.diag[c] = d;
        }
        a
    }

    #[test]
    fn galerkin_operator_equals_pt_a_p() {
        let a = operator([5, 4, 3]);
        let c = galerkin(&a);
        // (P^T A P) x = P^T (A (P x)) for a random coarse x.
        let xc: Vec<f64> = (0..c.diag.len()).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut px = vec![0.0; a.diag.len()];
        for_each_cell(a.dims, |cell, coarse| {
            px[cell] = xc[coarse_index(c.dims, coarse)]
        });
        let mut apx = vec![0.0; px.len()];
        a.apply(&px, &mut apx);
        let mut want = vec![0.0; xc.len()];
        for_each_cell(a.dims, |cell, coarse| {
            want[coarse_index(c.dims, coarse)] += apx[cell]
        });
        let mut got = vec![0.0; xc.len()];
        c.apply(&xc, &mut got);
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() < 1e-12 * w.abs().max(1.0), "{g} vs {w}");
        }
    }

    #[test]
    fn v_cycle_is_symmetric_and_positive() {
        // <u, M^-1 v> = <M^-1 u, v> and <u, M^-1 u> > 0: what conjugate gradients needs.
        let a = operator([9, 7, 6]);
        let h = Hierarchy::<f64>::new(&a);
        let n = a.diag.len();
        let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).cos()).collect();
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 1.37).sin()).collect();
        let (mut mu, mut mv) = (vec![0.0; n], vec![0.0; n]);
        h.v_cycle(&u, &mut mu);
        h.v_cycle(&v, &mut mv);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let (uv, vu) = (dot(&u, &mv), dot(&mu, &v));
        assert!((uv - vu).abs() < 1e-10 * uv.abs().max(1.0), "{uv} vs {vu}");
        assert!(dot(&u, &mu) > 0.0);
    }

    #[test]
    fn f32_v_cycle_is_symmetric_to_its_rounding_and_matches_f64() {
        // The solver's preconditioner smooths in f32: symmetric to f32 rounding (a few
        // 1e-7 relative), and the same operator as the f64 cycle to that precision.
        let a = operator([17, 12, 9]);
        let (h32, h64) = (Hierarchy::<f32>::new(&a), Hierarchy::<f64>::new(&a));
        let n = a.diag.len();
        let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).cos()).collect();
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 1.37).sin()).collect();
        let (mut mu, mut mv, mut mu64) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        h32.v_cycle(&u, &mut mu);
        h32.v_cycle(&v, &mut mv);
        h64.v_cycle(&u, &mut mu64);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let (uv, vu) = (dot(&u, &mv), dot(&mu, &v));
        let scale = dot(&u, &mu).sqrt() * dot(&v, &mv).sqrt();
        assert!(
            (uv - vu).abs() < 1e-5 * scale,
            "{uv} vs {vu} (scale {scale})"
        );
        let diff = mu
            .iter()
            .zip(&mu64)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>();
        assert!(
            diff.sqrt() < 1e-5 * dot(&mu64, &mu64).sqrt(),
            "f32 and f64 cycles differ"
        );
    }

    #[test]
    fn v_cycle_does_not_depend_on_the_thread_count() {
        let a = operator([20, 11, 13]);
        let h = Hierarchy::<f32>::new(&a);
        let n = a.diag.len();
        let u: Vec<f64> = (0..n).map(|i| (i as f64 * 0.29).sin()).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut z = vec![0.0; n];
            pool.install(|| h.v_cycle(&u, &mut z));
            z
        };
        let one = run(1);
        for t in [2, 3, 7] {
            assert!(run(t) == one, "{t} threads differ from one");
        }
    }
}
