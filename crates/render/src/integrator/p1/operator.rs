//! The 7-point finite-volume operator of the P1 system (docs/THEORY.md §5.4): a
//! symmetric positive definite matrix stored as its diagonal and the conductances to
//! the +x, +y, +z neighbours, and the thread-count independent dot product the solvers
//! use.

use rayon::prelude::*;

/// The 7-point operator: diagonal and the conductances to the +x, +y, +z neighbours.
pub(crate) struct Operator {
    pub(crate) dims: [usize; 3],
    pub(crate) diag: Vec<f64>,
    pub(crate) cx: Vec<f64>,
    pub(crate) cy: Vec<f64>,
    pub(crate) cz: Vec<f64>,
}

impl Operator {
    /// y = A x, row by row over slices (no per-cell branches), in parallel over z-slabs.
    pub(crate) fn apply(&self, x: &[f64], y: &mut [f64]) {
        let [nx, ny, nz] = self.dims;
        let slab = nx * ny;
        assert!(x.len() == slab * nz && y.len() == x.len() && self.diag.len() == x.len());
        y.par_chunks_mut(slab).enumerate().for_each(|(k, ys)| {
            for j in 0..ny {
                let b = k * slab + j * nx;
                let out = &mut ys[j * nx..(j + 1) * nx];
                let xr = &x[b..b + nx];
                let (d, cx) = (&self.diag[b..b + nx], &self.cx[b..b + nx]);
                for i in 0..nx {
                    out[i] = d[i] * xr[i];
                }
                for i in 0..nx - 1 {
                    out[i] -= cx[i] * xr[i + 1];
                    out[i + 1] -= cx[i] * xr[i];
                }
                let mut couple = |c: &[f64], xn: &[f64]| {
                    for i in 0..nx {
                        out[i] -= c[i] * xn[i];
                    }
                };
                if j + 1 < ny {
                    couple(&self.cy[b..b + nx], &x[b + nx..b + 2 * nx]);
                }
                if j > 0 {
                    couple(&self.cy[b - nx..b], &x[b - nx..b]);
                }
                if k + 1 < nz {
                    couple(&self.cz[b..b + nx], &x[b + slab..b + slab + nx]);
                }
                if k > 0 {
                    couple(
                        &self.cz[b - slab..b - slab + nx],
                        &x[b - slab..b - slab + nx],
                    );
                }
            }
        });
    }
}

/// A dot product whose summation order does not depend on the thread count.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let partial: Vec<f64> = a
        .par_chunks(4096)
        .zip(b.par_chunks(4096))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum())
        .collect();
    partial.iter().sum()
}
