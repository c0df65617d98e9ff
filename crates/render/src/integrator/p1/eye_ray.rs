//! The P1 field scattered toward the eye along one eye ray (docs/THEORY.md §5.9): the
//! multiply scattered source per unit sigma_s of pass 2, `P1Solution::in_scattered`.
//!
//! At a point the field's fluence and flux are trilinear between cell centres, and the
//! source toward `wo` is
//!
//! - the once-scattered light by its moments to degree 3,
//!   `(phi1 + 3 g* E1 . wo) / (4 pi) + sum_l g*^l sum_m M_lm Y_lm(wo)`, a linear function
//!   of a cell's values;
//! - the rest of the field (and all of it without the moments) as the
//!   Henyey-Greenstein lobe `phi HG(|E| / phi)` about E of the interpolated
//!   `(phi, E) - (phi1, E1)`: a positive distribution with both moments, which p*
//!   scatters into `phi HG(g* |E| / phi)` (Legendre coefficients multiply), whose
//!   first-order expansion is P1's `(phi + 3 g* E . wo) / (4 pi)`;
//! - `phi / (4 pi)` where g* = 0.
//!
//! Along a ray wo is fixed, so the linear part's weights are computed once, and the
//! eight cells around a sample are read once for all the samples between the same
//! cell centres (an eye ray takes several samples a P1 cell): only the trilinear
//! weights and the lobe are evaluated per sample. The result is the pointwise
//! evaluation's, whatever the order of the samples.

use super::harmonics::{higher_harmonics, HIGHER};
use super::{
    corner_cell, corner_cells, trilinear_weights, ChannelField, ChannelFields, P1Solution,
};
use glam::{Vec3, Vec4};
use std::f32::consts::PI;
use voltrace_core::Rgb;

/// [`P1Solution::in_scattered`] along one eye ray.
pub(crate) struct P1Ray<'a> {
    solution: &'a P1Solution,
    /// The scattered field's evaluation.
    field: FieldRay<'a>,
    /// With a uniform sky taken as ambient, its deficit's.
    deficit: Option<FieldRay<'a>>,
}

impl<'a> P1Ray<'a> {
    /// The evaluation of `solution` toward `wo_medium` (unit, medium space).
    pub(crate) fn new(solution: &'a P1Solution, wo_medium: Vec3) -> Self {
        let field = FieldRay::new(solution, &solution.fields, wo_medium);
        let deficit = solution
            .ambient
            .as_ref()
            .and_then(|a| a.deficit.as_ref())
            .map(|d| FieldRay::new(solution, d, wo_medium));
        Self {
            solution,
            field,
            deficit,
        }
    }

    /// The multiply scattered source per unit sigma_s per RGB channel at the
    /// medium-space point `p_medium`; a uniform sky taken as ambient adds its radiance
    /// less the deficit's field scattered the same way.
    #[inline]
    pub(crate) fn in_scattered(&mut self, p_medium: Vec3) -> Rgb {
        let scattered = self.field.scattered(self.solution, p_medium);
        match &self.solution.ambient {
            None => scattered,
            Some(a) => {
                let deficit = self
                    .deficit
                    .as_mut()
                    .map_or(Vec3::ZERO, |d| d.scattered(self.solution, p_medium));
                (scattered + a.radiance - deficit).max(Vec3::ZERO)
            }
        }
    }
}

/// No corner cell read yet.
const NO_CORNER: usize = usize::MAX;

/// One [`ChannelFields`]' evaluation toward a fixed direction, with the eight cells of
/// the last sample's corner.
struct FieldRay<'a> {
    fields: &'a ChannelFields,
    wo: Vec3,
    /// Whether the once-scattered light is kept apart (p* anisotropic).
    apart: bool,
    /// (1, 3 g* wo) / (4 pi): the once-scattered (phi1, E1) toward the eye.
    once_weights: Vec4,
    /// g*^l Y_lm(wo) for l = 2, 3: the once-scattered moments toward the eye.
    higher_weights: [f32; HIGHER],
    /// The lower corner cell whose eight cells `cells` holds.
    corner: usize,
    /// Per field (one, or one per RGB channel) and corner cell: the field less the
    /// once-scattered light (all of it without the moments), and the once-scattered
    /// light toward the eye.
    cells: [[(Vec4, f32); 8]; 3],
}

impl<'a> FieldRay<'a> {
    fn new(solution: &P1Solution, fields: &'a ChannelFields, wo: Vec3) -> Self {
        let g = solution.g_star;
        let y = higher_harmonics(wo);
        let higher_weights = std::array::from_fn(|i| {
            if i < 5 {
                g * g * y[i]
            } else {
                g * g * g * y[i]
            }
        });
        Self {
            fields,
            wo,
            apart: g != 0.0,
            once_weights: Vec4::new(1.0, 3.0 * g * wo.x, 3.0 * g * wo.y, 3.0 * g * wo.z)
                / (4.0 * PI),
            higher_weights,
            corner: NO_CORNER,
            cells: [[(Vec4::ZERO, 0.0); 8]; 3],
        }
    }

    /// The fields' channels, in order.
    fn channels(&self) -> &'a [ChannelField] {
        match self.fields {
            ChannelFields::Shared { field, .. } => std::slice::from_ref(field),
            ChannelFields::PerChannel(fields) => fields,
        }
    }

    /// The source toward the eye at `p` (medium space) per RGB channel.
    #[inline]
    fn scattered(&mut self, s: &P1Solution, p: Vec3) -> Rgb {
        let (corner, steps, f) = corner_cell(s.dims, s.bounds.min, s.inv_cell, p);
        if corner != self.corner {
            self.read_corner(corner, steps);
        }
        let weights = trilinear_weights(f);
        let channels = self.channels().len();
        let mut out = [0.0f32; 3];
        for (out, cells) in out.iter_mut().zip(&self.cells).take(channels) {
            let (mut rest, mut once) = (Vec4::ZERO, 0.0f32);
            for (&w, (r, o)) in weights.iter().zip(cells) {
                rest += w * *r;
                once += w * o;
            }
            *out = if s.g_star == 0.0 {
                (rest.x / (4.0 * PI)).max(0.0)
            } else {
                (super::lobe(rest, s.g_star, self.wo) + once).max(0.0)
            };
        }
        match self.fields {
            ChannelFields::Shared { colour, .. } => *colour * out[0],
            ChannelFields::PerChannel(_) => Vec3::from_array(out),
        }
    }

    /// Reads the eight cells of lower corner `corner` (neighbours `steps` away).
    fn read_corner(&mut self, corner: usize, steps: [usize; 3]) {
        let index = corner_cells(corner, steps);
        let (once_weights, higher_weights) = (self.once_weights, self.higher_weights);
        let channels = self.channels();
        for (cells, field) in self.cells.iter_mut().zip(channels) {
            for (cell, &i) in cells.iter_mut().zip(&index) {
                *cell = if !self.apart || field.once.is_empty() {
                    (field.total[i], 0.0)
                } else {
                    let once = field.once[i];
                    let higher: f32 = field.higher[i]
                        .iter()
                        .zip(&higher_weights)
                        .map(|(m, w)| m * w)
                        .sum();
                    (field.total[i] - once, once.dot(once_weights) + higher)
                };
            }
        }
        self.corner = corner;
    }
}

#[cfg(test)]
mod tests {
    use super::super::harmonics::scattered_higher;
    use super::super::{lobe, sample_cell_centred, DirectSplit};
    use super::*;
    use voltrace_core::Bounds3;

    /// A field of pseudo-random cells: phi in (1, 2), |E| < phi / 2, moments in
    /// (-0.1, 0.1), the once-scattered part a fraction of the whole.
    fn field(cells: usize, seed: u64, with_once: bool) -> ChannelField {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut lobe_of = |scale: f32| {
            let phi = scale * (1.0 + next());
            let e = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * 0.5 * phi;
            Vec4::new(phi, e.x, e.y, e.z)
        };
        let total: Vec<Vec4> = (0..cells).map(|_| lobe_of(1.0)).collect();
        if !with_once {
            return ChannelField {
                total,
                once: Vec::new(),
                higher: Vec::new(),
            };
        }
        let once = (0..cells).map(|_| lobe_of(0.4)).collect();
        let higher = (0..cells)
            .map(|_| std::array::from_fn(|_| 0.2 * (next() - 0.5)))
            .collect();
        ChannelField {
            total,
            once,
            higher,
        }
    }

    fn solution(fields: ChannelFields, g_star: f32) -> P1Solution {
        let dims = [5, 4, 3];
        let bounds = Bounds3::new(Vec3::ZERO, Vec3::new(1.0, 0.8, 0.6));
        P1Solution {
            dims,
            bounds,
            inv_cell: Vec3::new(5.0, 5.0, 5.0),
            fields,
            ambient: None,
            g_star,
            direct: DirectSplit::IDENTITY,
            iterations: 0,
            residual: 0.0,
        }
    }

    /// The source toward `wo` at `p` from each value interpolated on its own.
    fn pointwise(s: &P1Solution, field: &ChannelField, p: Vec3, wo: Vec3) -> f32 {
        let at = |f: &[Vec4]| sample_cell_centred(f, s.dims, s.bounds.min, s.inv_cell, p);
        let total = at(&field.total);
        if s.g_star == 0.0 {
            return (total.x / (4.0 * PI)).max(0.0);
        }
        if field.once.is_empty() {
            return lobe(total, s.g_star, wo);
        }
        let once = at(&field.once);
        let (index, weight) = super::super::cell_weights(s.dims, s.bounds.min, s.inv_cell, p);
        let mut higher = [0.0f32; HIGHER];
        for (&i, &w) in index.iter().zip(&weight) {
            for (h, v) in higher.iter_mut().zip(&field.higher[i]) {
                *h += w * v;
            }
        }
        let g = s.g_star;
        let e1 = Vec3::new(once.y, once.z, once.w);
        let once_toward =
            (once.x + 3.0 * g * e1.dot(wo)) / (4.0 * PI) + scattered_higher(&higher, g, wo);
        (lobe(total - once, g, wo) + once_toward).max(0.0)
    }

    #[test]
    fn the_cached_ray_equals_the_pointwise_evaluation_in_any_order() {
        let cells = 5 * 4 * 3;
        let wo = Vec3::new(0.3, -0.5, 0.81).normalize();
        let cases = [
            (
                ChannelFields::PerChannel([
                    field(cells, 1, true),
                    field(cells, 2, true),
                    field(cells, 3, true),
                ]),
                0.8,
            ),
            (
                ChannelFields::Shared {
                    field: field(cells, 4, true),
                    colour: Vec3::new(1.2, 0.9, 0.9),
                },
                0.6,
            ),
            (
                ChannelFields::Shared {
                    field: field(cells, 5, false),
                    colour: Vec3::ONE,
                },
                0.5,
            ),
            (
                ChannelFields::Shared {
                    field: field(cells, 6, false),
                    colour: Vec3::ONE,
                },
                0.0,
            ),
        ];
        // Points along a ray through the box and beyond it, then the same shuffled.
        let (o, d) = (Vec3::new(-0.1, 0.05, 0.02), Vec3::new(1.2, 0.7, 0.6));
        let mut points: Vec<Vec3> = (0..200).map(|i| o + d * (i as f32 / 199.0)).collect();
        let shuffled: Vec<Vec3> = (0..points.len())
            .map(|i| points[(i * 73) % points.len()])
            .collect();
        points.extend(shuffled);
        for (fields, g) in cases {
            let s = solution(fields, g);
            let mut ray = s.ray(wo);
            for &p in &points {
                let got = ray.in_scattered(p);
                let channel = |c: usize| match &s.fields {
                    ChannelFields::Shared { field, colour } => {
                        colour[c] * pointwise(&s, field, p, wo)
                    }
                    ChannelFields::PerChannel(f) => pointwise(&s, &f[c], p, wo),
                };
                for c in 0..3 {
                    let want = channel(c);
                    assert!(
                        (got[c] - want).abs() <= 1e-5 * want.abs().max(1e-3),
                        "g* {g}, p {p}, channel {c}: {} against {want}",
                        got[c]
                    );
                }
            }
        }
    }
}
