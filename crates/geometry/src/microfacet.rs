//! Microfacet distributions of rough surfaces (Walter et al. 2007, "Microfacet Models
//! for Refraction through Rough Surfaces"; pbrt-v4 §9.6): the Beckmann and GGX
//! (Trowbridge-Reitz) distributions of microfacet normals D(m), Smith's masking G1 (in
//! closed form for both: erf for Beckmann), and the sampling of microfacet normals,
//! the visible normals for GGX (Heitz 2018, "Sampling the GGX Distribution of Visible
//! Normals") and D(m) cos theta_m for Beckmann. Vectors are in world space around the
//! macro normal `n`, which callers orient toward the view `wo`.

use glam::Vec3;
use std::f32::consts::PI;

/// The closed set of microfacet normal distributions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicrofacetKind {
    /// exp(-tan^2 / alpha^2) / (pi alpha^2 cos^4): Mitsuba's default.
    Beckmann,
    /// Trowbridge-Reitz: longer tails than Beckmann.
    Ggx,
}

/// An isotropic microfacet distribution of roughness `alpha` (the RMS slope for
/// Beckmann; the same parameter as Mitsuba's and pbrt-v4's `alpha`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    /// Which distribution.
    pub kind: MicrofacetKind,
    /// Roughness, in [`ALPHA_RANGE`].
    pub alpha: f32,
}

/// The roughness a distribution takes: below it the f32 lobes are too sharp to
/// evaluate (use a smooth material), above it the surface is rougher than any
/// distribution here describes.
pub const ALPHA_RANGE: std::ops::RangeInclusive<f32> = 1e-4..=2.0;

impl Microfacet {
    /// The distribution, or an error saying why `alpha` is out of [`ALPHA_RANGE`].
    pub fn new(kind: MicrofacetKind, alpha: f32) -> Result<Self, String> {
        if !ALPHA_RANGE.contains(&alpha) {
            return Err(format!(
                "{alpha}: alpha must lie in [{}, {}] (0 is a smooth surface: leave alpha out)",
                ALPHA_RANGE.start(),
                ALPHA_RANGE.end()
            ));
        }
        Ok(Self { kind, alpha })
    }

    /// The density of microfacet normals m per unit solid angle (projected onto `n` it
    /// integrates to 1: int D(m) (m.n) dm = 1).
    pub fn d(&self, m: Vec3, n: Vec3) -> f32 {
        let c = m.dot(n);
        if c <= 0.0 {
            return 0.0;
        }
        let c2 = c * c;
        let a2 = self.alpha * self.alpha;
        let tan2 = (1.0 - c2).max(0.0) / c2;
        match self.kind {
            MicrofacetKind::Beckmann => (-tan2 / a2).exp() / (PI * a2 * c2 * c2),
            MicrofacetKind::Ggx => {
                let t = 1.0 + tan2 / a2;
                1.0 / (PI * a2 * c2 * c2 * t * t)
            }
        }
    }

    /// Smith's masking of direction `v` by microfacets of normal `m` (0 where `v` sees
    /// the back of `m`, or lies on the other side of `n` from `m`'s front).
    pub fn g1(&self, v: Vec3, m: Vec3, n: Vec3) -> f32 {
        let c = v.dot(n);
        if v.dot(m) * c <= 0.0 {
            return 0.0;
        }
        let c2 = c * c;
        let tan2 = (1.0 - c2).max(0.0) / c2;
        if tan2 == 0.0 {
            return 1.0;
        }
        match self.kind {
            MicrofacetKind::Ggx => 2.0 / (1.0 + (1.0 + self.alpha * self.alpha * tan2).sqrt()),
            MicrofacetKind::Beckmann => {
                let a = 1.0 / (self.alpha * tan2.sqrt());
                if a > 8.0 {
                    return 1.0; // Lambda < 1e-29
                }
                let lambda = 0.5 * (libm::erff(a) - 1.0)
                    + (-a * a).exp() / (2.0 * a * std::f32::consts::PI.sqrt());
                1.0 / (1.0 + lambda)
            }
        }
    }

    /// Samples a microfacet normal for a view `wo` on `n`'s side; returns it with its
    /// density per solid angle ([`pdf`](Self::pdf)). `u` is uniform in [0, 1)^2.
    pub fn sample(&self, wo: Vec3, n: Vec3, u: [f32; 2]) -> Vec3 {
        let (t, b) = n.any_orthonormal_pair();
        let a = self.alpha;
        let local = match self.kind {
            MicrofacetKind::Beckmann => {
                // tan^2 theta = -alpha^2 ln(1 - u): density D(m) cos theta_m.
                let tan2 = -a * a * (1.0 - u[0]).max(f32::MIN_POSITIVE).ln();
                let cos = 1.0 / (1.0 + tan2).sqrt();
                let sin = (1.0 - cos * cos).max(0.0).sqrt();
                let phi = 2.0 * PI * u[1];
                Vec3::new(sin * phi.cos(), sin * phi.sin(), cos)
            }
            MicrofacetKind::Ggx => {
                // Stretch the view to the unit-roughness configuration, sample the
                // projected disk of visible normals there, unstretch.
                let v = Vec3::new(a * wo.dot(t), a * wo.dot(b), wo.dot(n).max(0.0)).normalize();
                let len2 = v.x * v.x + v.y * v.y;
                let t1 = if len2 > 0.0 {
                    Vec3::new(-v.y, v.x, 0.0) / len2.sqrt()
                } else {
                    Vec3::X
                };
                let t2 = v.cross(t1);
                let r = u[0].sqrt();
                let phi = 2.0 * PI * u[1];
                let p1 = r * phi.cos();
                let s = 0.5 * (1.0 + v.z);
                let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
                let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * v;
                Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-7)).normalize()
            }
        };
        (t * local.x + b * local.y + n * local.z).normalize()
    }

    /// The density per solid angle of [`sample`](Self::sample) choosing `m` for `wo`:
    /// G1(wo, m) |wo.m| D(m) / |wo.n| (GGX's visible normals), D(m) (m.n) (Beckmann).
    pub fn pdf(&self, wo: Vec3, m: Vec3, n: Vec3) -> f32 {
        match self.kind {
            MicrofacetKind::Beckmann => self.d(m, n) * m.dot(n).max(0.0),
            MicrofacetKind::Ggx => {
                let c = wo.dot(n).abs();
                if c == 0.0 {
                    return 0.0;
                }
                self.g1(wo, m, n) * wo.dot(m).abs() * self.d(m, n) / c
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_core::quadrature::integrate;

    fn dists() -> Vec<Microfacet> {
        let mut v = Vec::new();
        for kind in [MicrofacetKind::Beckmann, MicrofacetKind::Ggx] {
            for alpha in [0.05, 0.2, 0.6, 1.2] {
                v.push(Microfacet::new(kind, alpha).unwrap());
            }
        }
        v
    }

    /// int over the hemisphere of f(m) dm, by Gauss-Legendre in cos theta (split at
    /// 1 - 0.05 where sharp lobes live) and the midpoint rule in phi.
    fn hemisphere(f: impl Fn(Vec3) -> f64) -> f64 {
        let ring = |c: f64| {
            let s = (1.0 - c * c).max(0.0).sqrt();
            let k = 256;
            (0..k)
                .map(|j| {
                    let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / k as f64;
                    f(Vec3::new(
                        (s * phi.cos()) as f32,
                        (s * phi.sin()) as f32,
                        c as f32,
                    ))
                })
                .sum::<f64>()
                * 2.0
                * std::f64::consts::PI
                / k as f64
        };
        let pieces = [0.0, 0.5, 0.9, 0.99, 0.999, 1.0];
        pieces.windows(2).map(|w| integrate(ring, w[0], w[1])).sum()
    }

    #[test]
    fn projected_normals_integrate_to_one() {
        for d in dists() {
            let total = hemisphere(|m| d.d(m, Vec3::Z) as f64 * m.z as f64);
            assert!((total - 1.0).abs() < 2e-3, "{d:?}: {total}");
        }
    }

    #[test]
    fn masking_projects_the_visible_normals_onto_the_view() {
        // Smith's G1 is exactly what makes int G1(v, m) max(0, v.m) D(m) dm = v.n: the
        // visible microfacets' projected area is the macro surface's.
        for d in dists() {
            for cos in [0.1f32, 0.5, 0.95] {
                let v = Vec3::new((1.0 - cos * cos).sqrt(), 0.0, cos);
                let total = hemisphere(|m| {
                    (d.g1(v, m, Vec3::Z) * v.dot(m).max(0.0) * d.d(m, Vec3::Z)) as f64
                });
                assert!(
                    (total - cos as f64).abs() < 3e-3 * cos as f64,
                    "{d:?} {cos}: {total}"
                );
            }
        }
    }

    #[test]
    fn sampled_normals_follow_the_pdf() {
        // Chi-square-like check on cos theta_m: bins of the sampled normals' cosine
        // against the pdf integrated over each bin, 40000 samples of a lattice.
        let n = Vec3::new(0.0, 0.6, 0.8);
        let (t, _) = n.any_orthonormal_pair();
        for d in dists() {
            let wo = (0.5 * t + n).normalize();
            let bins = 20;
            let mut count = vec![0f64; bins];
            let k = 200;
            let mut total = 0;
            for i in 0..k {
                for j in 0..k {
                    // A rank-1 lattice: every sample its own stratum of u[0].
                    let s = (i * k + j) as f64;
                    let u = [
                        ((s + 0.5) / (k * k) as f64) as f32,
                        (s * 0.618_033_988_749_894_9).fract() as f32,
                    ];
                    let m = d.sample(wo, n, u);
                    assert!((m.length() - 1.0).abs() < 1e-4 && m.dot(n) > 0.0);
                    let p = d.pdf(wo, m, n);
                    assert!(p.is_finite() && p > 0.0, "{d:?} {m} {p}");
                    // Bin by the angle, as (1 - cos) spread over the lobe's width.
                    let x = ((1.0 - m.dot(n))
                        / (1.0 - 1.0 / (1.0 + 9.0 * d.alpha * d.alpha).sqrt()))
                    .min(0.9999);
                    count[(x * bins as f32) as usize] += 1.0;
                    total += 1;
                }
            }
            // Expected counts from the pdf, integrated in the local frame of n.
            let (e1, e2) = n.any_orthonormal_pair();
            let width = (1.0 - 1.0 / (1.0 + 9.0 * d.alpha * d.alpha).sqrt()) as f64;
            for (bin, &c) in count.iter().enumerate() {
                let lo = 1.0 - width * (bin as f64 + 1.0) / bins as f64;
                let hi = 1.0 - width * bin as f64 / bins as f64;
                let lo = if bin == bins - 1 { 0.0 } else { lo.max(0.0) };
                let want = integrate(
                    |c| {
                        let s = (1.0 - c * c).max(0.0).sqrt();
                        let k = 256;
                        (0..k)
                            .map(|j| {
                                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / k as f64;
                                let m = e1 * (s * phi.cos()) as f32
                                    + e2 * (s * phi.sin()) as f32
                                    + n * c as f32;
                                d.pdf(wo, m, n) as f64
                            })
                            .sum::<f64>()
                            * 2.0
                            * std::f64::consts::PI
                            / k as f64
                    },
                    lo,
                    hi,
                ) * total as f64;
                let sigma = want.sqrt().max(1.0);
                assert!(
                    (c - want).abs() < 5.0 * sigma + 2e-3 * total as f64,
                    "{d:?} bin {bin}: {c} sampled, {want:.1} expected"
                );
            }
        }
    }

    #[test]
    fn alpha_is_validated() {
        assert!(Microfacet::new(MicrofacetKind::Ggx, 0.0).is_err());
        assert!(Microfacet::new(MicrofacetKind::Ggx, f32::NAN).is_err());
        assert!(Microfacet::new(MicrofacetKind::Beckmann, 3.0).is_err());
        assert!(Microfacet::new(MicrofacetKind::Beckmann, 0.1).is_ok());
    }
}
