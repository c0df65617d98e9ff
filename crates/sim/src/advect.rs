//! Advection, `dF/dt = -V . grad F`, for every field of the MAC grid.
//!
//! - [`semi_lagrangian`] (Stam 1999, "Stable Fluids"): the value at a sample point is
//!   the old field at the point the flow brings there in one step, traced back with a
//!   second-order Runge-Kutta (midpoint) step and interpolated trilinearly. Stable
//!   for any `dt`; it smooths (numerical diffusion) and does not conserve integrals
//!   exactly.
//! - [`maccormack`] (Selle, Fedkiw, Kim, Liu & Rossignac 2008, "An unconditionally
//!   stable MacCormack method"), [`maccormack_mac`] for a whole MAC state: a
//!   semi-Lagrangian step forward, its result carried back by another (`-dt`), and half
//!   the difference between that and the start added to the forward result, which
//!   cancels the interpolation's leading error; the limiter clamps each value to the
//!   eight old samples the forward step interpolated, so there are no new extrema and
//!   it is stable for any `dt`. Carried once round a solid-body rotation a blob keeps
//!   0.86 of its peak against 0.24 under the other two schemes (docs/CUMULUS.md);
//!   clamping adds a little to integrals.
//! - [`upwind`]: the paper's forward differencing, first-order upwind differences
//!   with a forward-Euler step, stable only while `dt <= cfl_limit`
//!   (`1 / (max|u| / h + max|v| / h + max|w| / h)`), which the solver checks before
//!   every step.
//!
//! All write new fields and read only old ones, so the result does not depend on the
//! order or the number of threads.

use crate::field::min_layers;
use crate::field::{velocity_at, Domain, Field};

use rayon::prelude::*;

/// The velocity components, each on its own faces.
#[derive(Clone, Copy, Debug)]
pub struct Velocity<'a> {
    /// x component, on x faces.
    pub u: &'a Field,
    /// y component, on y faces.
    pub v: &'a Field,
    /// z component, on z faces.
    pub w: &'a Field,
}

impl Velocity<'_> {
    /// The velocity at `p`, m/s.
    #[inline]
    pub fn at(&self, domain: &Domain, p: [f64; 3]) -> [f64; 3] {
        velocity_at(domain, self.u, self.v, self.w, p)
    }

    /// Where the flow that reaches `p` after `dt` started (midpoint rule).
    #[inline]
    pub fn backtrace(&self, domain: &Domain, p: [f64; 3], dt: f64) -> [f64; 3] {
        let v1 = self.at(domain, p);
        let mid = [0, 1, 2].map(|a| p[a] - 0.5 * dt * v1[a]);
        let v2 = self.at(domain, mid);
        [0, 1, 2].map(|a| p[a] - dt * v2[a])
    }

    /// Largest |u|, |v|, |w|, m/s.
    pub fn max_speed(&self) -> [f64; 3] {
        [self.u.max_abs(), self.v.max_abs(), self.w.max_abs()]
    }
}

/// The upwind scheme's stable time step for these velocities, s (infinite when
/// still): `1 / (max|u| / h + max|v| / h + max|w| / h)`.
pub fn cfl_limit(domain: &Domain, vel: &Velocity<'_>) -> f64 {
    let rate: f64 = vel.max_speed().iter().sum::<f64>() / domain.h;
    if rate > 0.0 {
        1.0 / rate
    } else {
        f64::INFINITY
    }
}

/// Semi-Lagrangian advection of `sources`, all sampled at the same points (so one
/// backtrace serves them all), by `vel` over `dt`.
pub fn semi_lagrangian(
    domain: &Domain,
    vel: &Velocity<'_>,
    sources: &[&Field],
    dt: f64,
) -> Vec<Field> {
    let mut out: Vec<Field> = sources.iter().map(|s| (*s).clone()).collect();
    let mut refs: Vec<&mut Field> = out.iter_mut().collect();
    semi_lagrangian_into(domain, vel, sources, dt, &mut refs);
    out
}

/// One axis of a trilinear interpolation: the two sample indices and the weight of
/// the second.
#[derive(Clone, Copy, Debug)]
struct Axis {
    i0: usize,
    i1: usize,
    t: f64,
}

/// Interpolation along one axis of a lattice of `n` samples at `s` (in samples):
/// periodic axes wrap, wall axes hold the end samples (`n >= 2`).
#[inline(always)]
fn axis(s: f64, n: usize, periodic: bool) -> Axis {
    if periodic {
        let t0 = s as i64 as f64;
        let f = if t0 > s { t0 - 1.0 } else { t0 };
        let mut i0 = f as i64;
        let ni = n as i64;
        if i0 < 0 || i0 >= ni {
            i0 = i0.rem_euclid(ni);
        }
        let i0 = i0 as usize;
        let i1 = if i0 + 1 == n { 0 } else { i0 + 1 };
        Axis { i0, i1, t: s - f }
    } else {
        let s = s.clamp(0.0, (n - 1) as f64);
        let i0 = (s as usize).min(n - 2);
        Axis {
            i0,
            i1: i0 + 1,
            t: s - i0 as f64,
        }
    }
}

/// Trilinear interpolation of `d` (x fastest, rows of `nx`, layers of `nx * ny`)
/// with the weights of [`axis`] for a lattice of `nx * ny * nz` samples (`nz` the
/// length of `d` over `nx * ny`).
#[inline(always)]
fn trilinear(d: &[f64], nx: usize, ny: usize, x: Axis, y: Axis, z: Axis) -> f64 {
    let r00 = (z.i0 * ny + y.i0) * nx;
    let r10 = (z.i0 * ny + y.i1) * nx;
    let r01 = (z.i1 * ny + y.i0) * nx;
    let r11 = (z.i1 * ny + y.i1) * nx;
    // The largest index read; `axis` keeps every index below its lattice's count. Every
    // row start counts: on a periodic axis `i1` wraps to 0 below `i0`, so `r00` can be
    // the largest (when the y and z axes both wrap)
    let top = r00.max(r11).max(r10).max(r01) + x.i0.max(x.i1);
    assert!(top < d.len());
    // SAFETY: every index read is a row start r00, r10, r01 or r11 plus x.i0 or x.i1,
    // so at most `top`, which the assert above keeps below `d.len()`
    let g = |i: usize| unsafe { *d.get_unchecked(i) };
    let lerp = |a: f64, b: f64, t: f64| a + t * (b - a);
    let c00 = lerp(g(r00 + x.i0), g(r00 + x.i1), x.t);
    let c10 = lerp(g(r10 + x.i0), g(r10 + x.i1), x.t);
    let c01 = lerp(g(r01 + x.i0), g(r01 + x.i1), x.t);
    let c11 = lerp(g(r11 + x.i0), g(r11 + x.i1), x.t);
    lerp(lerp(c00, c10, y.t), lerp(c01, c11, y.t), z.t)
}

/// The MAC lattices of one domain, for fast interpolation: the weights of a point
/// are found once per axis for the face and the centre lattice and shared by every
/// field sampled there.
#[derive(Clone, Copy, Debug)]
struct Lattices {
    /// Cells per axis (the centre lattice).
    n: [usize; 3],
    /// Samples per axis of the faces normal to it.
    nf: [usize; 3],
    periodic: [bool; 3],
    inv_h: f64,
}

impl Lattices {
    fn new(d: &Domain) -> Self {
        let periodic = [0, 1, 2].map(|a| d.periodic_axis(a));
        Self {
            n: d.n,
            nf: [0, 1, 2].map(|a| d.n[a] + usize::from(!periodic[a])),
            periodic,
            inv_h: 1.0 / d.h,
        }
    }

    /// Per axis, the weights on the face lattice and on the centre lattice at `p` (m).
    #[inline(always)]
    fn weights(&self, p: [f64; 3]) -> ([Axis; 3], [Axis; 3]) {
        let (sx, sy, sz) = (p[0] * self.inv_h, p[1] * self.inv_h, p[2] * self.inv_h);
        let [px, py, pz] = self.periodic;
        (
            [
                axis(sx, self.nf[0], px),
                axis(sy, self.nf[1], py),
                axis(sz, self.nf[2], pz),
            ],
            [
                axis(sx - 0.5, self.n[0], px),
                axis(sy - 0.5, self.n[1], py),
                axis(sz - 0.5, self.n[2], pz),
            ],
        )
    }

    /// The weights of the lattice `face` (None: centres) from both sets.
    #[inline(always)]
    fn pick(face: Option<usize>, f: &[Axis; 3], c: &[Axis; 3]) -> [Axis; 3] {
        match face {
            Some(0) => [f[0], c[1], c[2]],
            Some(1) => [c[0], f[1], c[2]],
            Some(2) => [c[0], c[1], f[2]],
            _ => *c,
        }
    }

    /// The velocity at `p`, m/s.
    #[inline(always)]
    fn velocity(&self, u: &[f64], v: &[f64], w: &[f64], p: [f64; 3]) -> [f64; 3] {
        let (f, c) = self.weights(p);
        let [nx, ny, _] = self.n;
        [
            trilinear(u, self.nf[0], ny, f[0], c[1], c[2]),
            trilinear(v, nx, self.nf[1], c[0], f[1], c[2]),
            trilinear(w, nx, ny, c[0], c[1], f[2]),
        ]
    }

    /// Where the flow that reaches `p` after `dt` started (midpoint rule), m.
    #[inline(always)]
    fn backtrace(&self, u: &[f64], v: &[f64], w: &[f64], p: [f64; 3], dt: f64) -> [f64; 3] {
        let v1 = self.velocity(u, v, w, p);
        let mid = [0, 1, 2].map(|a| p[a] - 0.5 * dt * v1[a]);
        let v2 = self.velocity(u, v, w, mid);
        [0, 1, 2].map(|a| p[a] - dt * v2[a])
    }
}

/// Where the flow that reaches sample `c` of the faces normal to axis `a` started, m:
/// the face moves back by the mean displacement (`disp`, one per axis, cell-centred)
/// of the two cells beside it, the one cell at a wall (`periodic`: axis `a` wraps).
#[inline(always)]
fn face_departure(
    n: [usize; 3],
    h: f64,
    periodic: bool,
    disp: [&[f64]; 3],
    a: usize,
    c: [usize; 3],
) -> [f64; 3] {
    let [nx, ny, _] = n;
    let na = n[a];
    // The cells below and above the face along a
    let (lo, hi) = match c[a] {
        0 if periodic => (na - 1, 0),
        0 => (0, 0),
        x if x == na => (na - 1, na - 1),
        x => (x - 1, x),
    };
    let (mut cl, mut ch) = (c, c);
    cl[a] = lo;
    ch[a] = hi;
    let il = (cl[2] * ny + cl[1]) * nx + cl[0];
    let ih = (ch[2] * ny + ch[1]) * nx + ch[0];
    let mut p = c.map(|x| x as f64 + 0.5);
    p[a] -= 0.5;
    [0, 1, 2].map(|b| p[b] * h - 0.5 * (disp[b][il] + disp[b][ih]))
}

/// [`semi_lagrangian`] into `outs` (fields of the same shape as `sources`, whose
/// values are overwritten): no allocation.
pub fn semi_lagrangian_into(
    domain: &Domain,
    vel: &Velocity<'_>,
    sources: &[&Field],
    dt: f64,
    outs: &mut [&mut Field],
) {
    let first = sources[0];
    assert!(sources
        .iter()
        .all(|s| s.dims == first.dims && s.face == first.face));
    assert!(outs.len() == sources.len() && outs.iter().all(|o| o.dims == first.dims));
    let [nx, ny, _] = first.dims;
    let face = first.face;
    let lat = Lattices::new(domain);
    let (u, v, w) = (&vel.u.data[..], &vel.v.data[..], &vel.w.data[..]);
    let h = domain.h;
    // Sample positions: (i + o) h with o = 0 on the face axis, 1/2 elsewhere
    let off = [0, 1, 2].map(|a| if face == Some(a) { 0.0 } else { 0.5 });
    let srcs: Vec<&[f64]> = sources.iter().map(|s| &s.data[..]).collect();
    // Layers as units of work: layer k of every output together
    let slab = nx * ny;
    let work = layers(
        outs.iter_mut().map(|o| &mut o.data[..]),
        first.dims[2],
        slab,
    );
    work.into_par_iter()
        .with_min_len(min_layers(slab))
        .enumerate()
        .for_each(|(k, mut layer)| {
            let z = (k as f64 + off[2]) * h;
            for j in 0..ny {
                let y = (j as f64 + off[1]) * h;
                let row = j * nx;
                for i in 0..nx {
                    let p = [(i as f64 + off[0]) * h, y, z];
                    let x = lat.backtrace(u, v, w, p, dt);
                    let (f, c) = lat.weights(x);
                    let [wx, wy, wz] = Lattices::pick(face, &f, &c);
                    for (o, src) in layer.iter_mut().zip(&srcs) {
                        o[row + i] = trilinear(src, nx, ny, wx, wy, wz);
                    }
                }
            }
        });
}

/// Semi-Lagrangian advection of a whole MAC state in one trace: the departure point
/// of every cell centre is traced back along `vel` with the midpoint rule (the
/// velocity at the centre, exactly the mean of the cell's two faces per component, then
/// at the midpoint, trilinear), and every centred field of `centred` is sampled there
/// into `centred_out`. The faces take the mean displacement of the two cells beside
/// them (the one cell at a wall) and sample the wind component on them there:
/// `vel.u, vel.v, vel.w` into `wind_out`. `disp` (three centred fields) keeps the
/// displacements. About a third of the interpolations of tracing every face on its
/// own ([`semi_lagrangian`]), with the same result for a uniform wind; the
/// displacement is interpolated linearly between the centres, a second-order error
/// like the trilinear interpolation of the wind itself.
pub fn semi_lagrangian_mac(
    domain: &Domain,
    vel: &Velocity<'_>,
    dt: f64,
    centred: &[&Field],
    centred_out: &mut [&mut Field],
    wind_out: [&mut Field; 3],
    disp: &mut [Field; 3],
) {
    let wind = [vel.u, vel.v, vel.w];
    semi_lagrangian_mac_of(domain, vel, dt, centred, centred_out, wind, wind_out, disp);
}

/// [`semi_lagrangian_mac`] carrying the face fields `wind` (one per axis, on its faces)
/// by `vel`, which need not be the same wind (MacCormack's backward step carries the
/// forward step's result by the old wind).
#[allow(clippy::too_many_arguments)]
fn semi_lagrangian_mac_of(
    domain: &Domain,
    vel: &Velocity<'_>,
    dt: f64,
    centred: &[&Field],
    centred_out: &mut [&mut Field],
    wind: [&Field; 3],
    wind_out: [&mut Field; 3],
    disp: &mut [Field; 3],
) {
    let [nx, ny, nz] = domain.n;
    let slab = nx * ny;
    let lat = Lattices::new(domain);
    let (u, v, w) = (&vel.u.data[..], &vel.v.data[..], &vel.w.data[..]);
    let h = domain.h;
    assert!(centred
        .iter()
        .all(|f| f.dims == domain.n && f.face.is_none()));
    assert!(centred_out.len() == centred.len() && centred_out.iter().all(|f| f.dims == domain.n));
    assert!(disp.iter().all(|f| f.dims == domain.n));
    let srcs: Vec<&[f64]> = centred.iter().map(|s| &s.data[..]).collect();
    let nfx = lat.nf[0];
    let nfy = lat.nf[1];

    // The cell centres: trace, sample, keep the displacement
    let work = layers(
        centred_out
            .iter_mut()
            .map(|f| &mut f.data[..])
            .chain(disp.iter_mut().map(|f| &mut f.data[..])),
        nz,
        slab,
    );
    let m = srcs.len();
    work.into_par_iter()
        .with_min_len(min_layers(slab))
        .enumerate()
        .for_each(|(k, mut layer)| {
            let z = (k as f64 + 0.5) * h;
            let (outs, ds) = layer.split_at_mut(m);
            for j in 0..ny {
                let y = (j as f64 + 0.5) * h;
                let row = j * nx;
                let (j1, k1) = (if j + 1 < nfy { j + 1 } else { 0 }, k + 1);
                let ur = &u[(k * ny + j) * nfx..][..nfx];
                let (vr0, vr1) = (
                    &v[(k * nfy + j) * nx..][..nx],
                    &v[(k * nfy + j1) * nx..][..nx],
                );
                let (wr0, wr1) = (
                    &w[(k * ny + j) * nx..][..nx],
                    &w[(k1 * ny + j) * nx..][..nx],
                );
                for i in 0..nx {
                    let i1 = if i + 1 < nfx { i + 1 } else { 0 };
                    let p = [(i as f64 + 0.5) * h, y, z];
                    // The velocity at the centre: the mean of the two faces
                    let v1 = [
                        0.5 * (ur[i] + ur[i1]),
                        0.5 * (vr0[i] + vr1[i]),
                        0.5 * (wr0[i] + wr1[i]),
                    ];
                    let mid = [0, 1, 2].map(|a| p[a] - 0.5 * dt * v1[a]);
                    let v2 = lat.velocity(u, v, w, mid);
                    let dx = v2.map(|c| dt * c);
                    let x = [0, 1, 2].map(|a| p[a] - dx[a]);
                    let (_, c) = lat.weights(x);
                    for (o, src) in outs.iter_mut().zip(&srcs) {
                        o[row + i] = trilinear(src, nx, ny, c[0], c[1], c[2]);
                    }
                    for (d, x) in ds.iter_mut().zip(dx) {
                        d[row + i] = x;
                    }
                }
            }
        });

    // The faces: the mean displacement of their two cells, one lookup each
    let dd = [&disp[0].data[..], &disp[1].data[..], &disp[2].data[..]];
    for (a, out) in wind_out.into_iter().enumerate() {
        let src = wind[a];
        assert!(out.dims == src.dims && src.face == Some(a));
        let [fx, fy, _] = out.dims;
        let periodic = lat.periodic[a];
        let sd = &src.data[..];
        out.data
            .par_chunks_mut(fx * fy)
            .with_min_len(min_layers(fx * fy))
            .enumerate()
            .for_each(|(k, os)| {
                for j in 0..fy {
                    for i in 0..fx {
                        let x = face_departure(domain.n, h, periodic, dd, a, [i, j, k]);
                        let (f, cw) = lat.weights(x);
                        let [wx, wy, wz] = Lattices::pick(Some(a), &f, &cw);
                        os[j * fx + i] = trilinear(sd, fx, fy, wx, wy, wz);
                    }
                }
            });
    }
}

/// The range `(min, max)` of the eight samples of `d` that [`trilinear`] with these
/// weights reads: the values an interpolation there can take.
#[inline(always)]
fn stencil_range(d: &[f64], nx: usize, ny: usize, x: Axis, y: Axis, z: Axis) -> (f64, f64) {
    let rows = [(z.i0, y.i0), (z.i0, y.i1), (z.i1, y.i0), (z.i1, y.i1)];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, j) in rows {
        let r = (k * ny + j) * nx;
        for v in [d[r + x.i0], d[r + x.i1]] {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// MacCormack's correction with its limiter, in place: every sample of `outs` (which
/// holds the forward semi-Lagrangian step of `sources`) becomes
/// `forward + (source - backward) / 2`, where `backward` is the forward result carried
/// back over the step, clamped to the range of the `source` samples around the sample's
/// departure point (`departure(i, j, k)`, m). The clamp keeps the result inside the
/// values the semi-Lagrangian step interpolates between, so it makes no new extrema
/// and stays stable at any `dt`.
fn correct_and_limit(
    domain: &Domain,
    sources: &[&Field],
    backward: &[&Field],
    outs: &mut [&mut Field],
    departure: impl Fn(usize, usize, usize) -> [f64; 3] + Sync,
) {
    let first = sources[0];
    let (dims, face) = (first.dims, first.face);
    let same = |f: &Field| f.dims == dims && f.face == face;
    assert!(sources.iter().all(|f| same(f)) && backward.iter().all(|f| same(f)));
    assert!(backward.len() == sources.len() && outs.len() == sources.len());
    assert!(outs.iter().all(|f| same(f)));
    let [nx, ny, nz] = dims;
    let slab = nx * ny;
    let lat = Lattices::new(domain);
    let srcs: Vec<&[f64]> = sources.iter().map(|f| &f.data[..]).collect();
    let backs: Vec<&[f64]> = backward.iter().map(|f| &f.data[..]).collect();
    // Layers as units of work: layer k of every output together
    let work = layers(outs.iter_mut().map(|o| &mut o.data[..]), nz, slab);
    work.into_par_iter()
        .with_min_len(min_layers(slab))
        .enumerate()
        .for_each(|(k, mut layer)| {
            for j in 0..ny {
                for i in 0..nx {
                    let (f, c) = lat.weights(departure(i, j, k));
                    let [wx, wy, wz] = Lattices::pick(face, &f, &c);
                    let at = (k * ny + j) * nx + i;
                    for ((o, src), back) in layer.iter_mut().zip(&srcs).zip(&backs) {
                        let (lo, hi) = stencil_range(src, nx, ny, wx, wy, wz);
                        let forward = o[j * nx + i];
                        let corrected = forward + 0.5 * (src[at] - back[at]);
                        o[j * nx + i] = corrected.clamp(lo, hi);
                    }
                }
            }
        });
}

/// MacCormack advection (Selle, Fedkiw, Kim, Liu & Rossignac 2008) of `sources`, all
/// sampled at the same points, by `vel` over `dt`: a [`semi_lagrangian`] step forward,
/// its result carried back by another (`-dt`), and half the difference between that
/// and the start added to the forward result, which cancels the leading error of the
/// interpolation (second order in space and time where the field is smooth); the
/// limiter of [`correct_and_limit`] keeps every value within the eight samples the
/// forward step interpolated. Two traces and a third pass over the samples.
pub fn maccormack(domain: &Domain, vel: &Velocity<'_>, sources: &[&Field], dt: f64) -> Vec<Field> {
    let mut out = semi_lagrangian(domain, vel, sources, dt);
    let forward: Vec<&Field> = out.iter().collect();
    let backward = semi_lagrangian(domain, vel, &forward, -dt);
    let backward: Vec<&Field> = backward.iter().collect();
    let probe = sources[0];
    let lat = Lattices::new(domain);
    let (u, v, w) = (&vel.u.data[..], &vel.v.data[..], &vel.w.data[..]);
    // The forward step's departure points, traced again
    let departure = |i, j, k| lat.backtrace(u, v, w, probe.position(domain.h, i, j, k), dt);
    let mut refs: Vec<&mut Field> = out.iter_mut().collect();
    correct_and_limit(domain, sources, &backward, &mut refs, departure);
    out
}

/// The work fields of [`maccormack_mac`] for a domain and a number of centred fields:
/// the backward step's results and displacements, made once and reused.
#[derive(Clone, Debug)]
pub struct MacCormackWork {
    /// The forward results carried back, one per centred field.
    centred: Vec<Field>,
    /// The forward wind carried back, one per axis on its faces.
    wind: [Field; 3],
    /// The displacements of the backward trace, m.
    disp: [Field; 3],
}

impl MacCormackWork {
    /// Work fields for `centred` cell-centred fields on `domain`.
    pub fn new(domain: &Domain, centred: usize) -> Self {
        Self {
            centred: (0..centred).map(|_| Field::zeros(domain, None)).collect(),
            wind: [0, 1, 2].map(|a| Field::zeros(domain, Some(a))),
            disp: [0, 1, 2].map(|_| Field::zeros(domain, None)),
        }
    }
}

/// MacCormack advection ([`maccormack`]) of a whole MAC state, built on
/// [`semi_lagrangian_mac`]: the forward step (one trace per cell, the faces moved by
/// the mean displacement of their cells) into `centred_out` and `wind_out` with its
/// displacements in `disp`, the backward step of those results into `work`, then the
/// correction, each sample limited to the samples around its forward departure point
/// (found again from `disp`, no new trace).
#[allow(clippy::too_many_arguments)]
pub fn maccormack_mac(
    domain: &Domain,
    vel: &Velocity<'_>,
    dt: f64,
    centred: &[&Field],
    centred_out: &mut [&mut Field],
    wind_out: [&mut Field; 3],
    disp: &mut [Field; 3],
    work: &mut MacCormackWork,
) {
    assert!(work.centred.len() == centred.len());
    let [ou, ov, ow] = wind_out;
    // Forward
    semi_lagrangian_mac(
        domain,
        vel,
        dt,
        centred,
        centred_out,
        [&mut *ou, &mut *ov, &mut *ow],
        disp,
    );
    // Backward: the forward results carried back by the same wind
    let forward: Vec<&Field> = centred_out.iter().map(|f| &**f).collect();
    let mut backward: Vec<&mut Field> = work.centred.iter_mut().collect();
    let [bu, bv, bw] = &mut work.wind;
    semi_lagrangian_mac_of(
        domain,
        vel,
        -dt,
        &forward,
        &mut backward,
        [&*ou, &*ov, &*ow],
        [bu, bv, bw],
        &mut work.disp,
    );
    // Correct and limit, at the forward departure points
    let h = domain.h;
    let dd = [&disp[0].data[..], &disp[1].data[..], &disp[2].data[..]];
    let [nx, ny, _] = domain.n;
    let centre_departure = |i: usize, j: usize, k: usize| {
        let c = (k * ny + j) * nx + i;
        let p = [i, j, k].map(|x| (x as f64 + 0.5) * h);
        [0, 1, 2].map(|b| p[b] - dd[b][c])
    };
    let backward: Vec<&Field> = work.centred.iter().collect();
    correct_and_limit(domain, centred, &backward, centred_out, centre_departure);
    let wind = [vel.u, vel.v, vel.w];
    for (a, out) in [ou, ov, ow].into_iter().enumerate() {
        let periodic = domain.periodic_axis(a);
        let departure = |i, j, k| face_departure(domain.n, h, periodic, dd, a, [i, j, k]);
        correct_and_limit(domain, &[wind[a]], &[&work.wind[a]], &mut [out], departure);
    }
}

/// First-order upwind advection of `src` by `vel` over `dt` (forward Euler). The
/// caller checks `dt` against [`cfl_limit`].
pub fn upwind(domain: &Domain, vel: &Velocity<'_>, src: &Field, dt: f64) -> Field {
    let [nx, ny, _] = src.dims;
    let n = src.dims;
    let inv_h = 1.0 / domain.h;
    let mut out = src.clone();
    out.data
        .par_chunks_mut(nx * ny)
        .with_min_len(min_layers(nx * ny))
        .enumerate()
        .for_each(|(k, slab)| {
            // Neighbour index along an axis: wrap where periodic, else hold the end
            let nb = |c: usize, a: usize, up: bool| -> usize {
                if up {
                    if c + 1 < n[a] {
                        c + 1
                    } else if domain.periodic_axis(a) {
                        0
                    } else {
                        c
                    }
                } else if c > 0 {
                    c - 1
                } else if domain.periodic_axis(a) {
                    n[a] - 1
                } else {
                    c
                }
            };
            for j in 0..ny {
                for i in 0..nx {
                    let f = src.get(i, j, k);
                    let vel_p = vel.at(domain, src.position(domain.h, i, j, k));
                    let mut tendency = 0.0;
                    for (a, &va) in vel_p.iter().enumerate() {
                        if va == 0.0 {
                            continue;
                        }
                        let c = [i, j, k];
                        let mut o = c;
                        o[a] = nb(c[a], a, va < 0.0);
                        let g = src.get(o[0], o[1], o[2]);
                        // Difference toward the upstream side
                        let d = if va > 0.0 { f - g } else { g - f };
                        tendency += va * d * inv_h;
                    }
                    slab[j * nx + i] = f - dt * tendency;
                }
            }
        });
    out
}

/// The units of parallel work over fields of `nz` layers of `slab` values: layer k of
/// every field, together.
fn layers<'a>(
    fields: impl Iterator<Item = &'a mut [f64]>,
    nz: usize,
    slab: usize,
) -> Vec<Vec<&'a mut [f64]>> {
    let mut work: Vec<Vec<&mut [f64]>> = (0..nz).map(|_| Vec::new()).collect();
    for f in fields {
        for (k, s) in f.chunks_mut(slab).enumerate() {
            work[k].push(s);
        }
    }
    work
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_flow_moves_a_linear_field_exactly() {
        let d = Domain {
            n: [8, 8, 8],
            h: 1.0,
            periodic: false,
        };
        let u = Field::from_fn(&d, Some(0), |_, _, _| 0.5);
        let v = Field::zeros(&d, Some(1));
        let w = Field::zeros(&d, Some(2));
        let vel = Velocity {
            u: &u,
            v: &v,
            w: &w,
        };
        let f = Field::from_fn(&d, None, |i, _, _| i as f64);
        let g = &semi_lagrangian(&d, &vel, &[&f], 2.0)[0];
        // Away from the upstream wall, the field moved by u dt = 1 cell
        assert!((g.get(4, 3, 3) - 3.0).abs() < 1e-12);
        let g = &maccormack(&d, &vel, &[&f], 2.0)[0];
        assert!((g.get(4, 3, 3) - 3.0).abs() < 1e-12);
        let g = upwind(&d, &vel, &f, 1.0);
        assert!((g.get(4, 3, 3) - 3.5).abs() < 1e-12);
        assert!((cfl_limit(&d, &vel) - 2.0).abs() < 1e-12);
    }

    /// A swirling, sheared wind with sharp steps in it.
    fn rough_wind(d: &Domain) -> [Field; 3] {
        let step = |i: usize, j: usize, k: usize| f64::from((i + 2 * j + 3 * k) % 7 < 3);
        [
            Field::from_fn(d, Some(0), |i, j, k| {
                1.5 * (j as f64 * 0.7).sin() + step(i, j, k)
            }),
            Field::from_fn(d, Some(1), |i, j, k| {
                -1.2 * (k as f64 * 0.5).cos() - step(j, k, i)
            }),
            Field::from_fn(d, Some(2), |i, j, k| {
                0.8 * (i as f64 * 0.9).sin() + step(k, i, j)
            }),
        ]
    }

    /// The smallest and largest sample.
    fn range(f: &Field) -> (f64, f64) {
        f.data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    #[test]
    fn maccormack_mac_agrees_with_maccormack_at_the_centres_and_limits_the_wind() {
        for periodic in [false, true] {
            let d = Domain {
                n: [9, 7, 6],
                h: 10.0,
                periodic,
            };
            // Courant numbers up to about 1.3 per axis
            let dt = 5.0;
            let wind = rough_wind(&d);
            let vel = Velocity {
                u: &wind[0],
                v: &wind[1],
                w: &wind[2],
            };
            let theta = Field::from_fn(&d, None, |i, j, k| 300.0 + ((i * j + k) % 5) as f64);
            let q = Field::from_fn(&d, None, |i, j, k| 0.01 * ((i + j * k) as f64 * 0.3).sin());
            let mut out = [theta.clone(), q.clone()];
            let mut wind_out = wind.clone();
            let mut disp = [0, 1, 2].map(|_| Field::zeros(&d, None));
            let mut work = MacCormackWork::new(&d, 2);
            let [o0, o1] = &mut out;
            let [ou, ov, ow] = &mut wind_out;
            maccormack_mac(
                &d,
                &vel,
                dt,
                &[&theta, &q],
                &mut [o0, o1],
                [ou, ov, ow],
                &mut disp,
                &mut work,
            );
            // The centres: the trace is the same (the centre velocity is the mean of
            // the two faces either way), so the same values up to rounding
            let each = maccormack(&d, &vel, &[&theta, &q], dt);
            for (a, b) in out.iter().zip(&each) {
                let worst = a
                    .data
                    .iter()
                    .zip(&b.data)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
                assert!(worst < 1e-9, "periodic {periodic}: differs by {worst:.2e}");
            }
            // The wind: kept within what it was (the correction alone overshoots the
            // steps in it: measured [-1.55, 2.60] from [-1.31, 2.48] for u on walls)
            for (a, (new, old)) in wind_out.iter().zip(&wind).enumerate() {
                let ((lo, hi), (lo0, hi0)) = (range(new), range(old));
                assert!(
                    lo >= lo0 && hi <= hi0,
                    "periodic {periodic}, axis {a}: [{lo}, {hi}] outside [{lo0}, {hi0}]"
                );
                assert!(new != old, "axis {a} did not move");
            }
        }
    }

    #[test]
    fn the_stencil_range_is_that_of_the_eight_samples_read() {
        let d: Vec<f64> = (0..27).map(|i| ((i * 7) % 11) as f64).collect();
        let at = |i0, t| Axis { i0, i1: i0 + 1, t };
        let (lo, hi) = stencil_range(&d, 3, 3, at(1, 0.5), at(0, 0.5), at(1, 0.5));
        // x 1-2, y 0-1, z 1-2 of a 3 x 3 x 3 lattice
        let read = [10, 11, 13, 14, 19, 20, 22, 23].map(|i| d[i]);
        let want = read
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        assert_eq!((lo, hi), want);
        let v = trilinear(&d, 3, 3, at(1, 0.3), at(0, 0.9), at(1, 0.2));
        assert!(lo <= v && v <= hi);
    }
}
