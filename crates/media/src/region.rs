//! The region a medium fills inside its box: the inside of a closed shape (a sphere, a
//! box under any affine placement, a closed triangle mesh), less the insides of other
//! shapes (its holes: nested media, glass or empty shapes standing in it). Mitsuba 3's
//! media bounded by shapes (`interior` / `exterior`; docs/MITSUBA.md), as regions
//! (docs/THEORY.md §7, "Media in regions").
//!
//! Along a ray the region is a sorted list of intervals. A mesh's inside is known by the
//! orientation of its crossings, as Mitsuba knows a ray's medium: a crossing against the
//! geometric normal (`d . n < 0`, the normal by the triangle's winding) enters, one
//! along it leaves, so a ray starts inside where its first crossing leaves. A point is
//! inside where a ray from it leaves first.

use glam::{Affine3A, Vec3};
use smallvec::SmallVec;
use std::sync::Arc;
use voltrace_core::{Bounds3, Ray};
use voltrace_geometry::{Bvh, Prim, PrimKind, TriangleMesh};

use crate::MediumError;

/// Intervals of a ray, sorted and disjoint.
pub type Intervals = SmallVec<[(f32, f32); 4]>;

/// Most crossings of one mesh followed along one ray (a closed mesh crossed more often
/// is taken to end at the last crossing followed).
const MAX_CROSSINGS: usize = 256;

/// A closed shape.
#[derive(Clone, Debug)]
pub enum Solid {
    /// A ball.
    Sphere {
        /// Centre (world).
        center: Vec3,
        /// Radius (> 0).
        radius: f32,
    },
    /// The cube `[-1, 1]^3` placed by an affine map (a box turned, scaled or sheared).
    Cube {
        /// The cube's coordinates from world points.
        local_from_world: Affine3A,
        /// World bounding box.
        bounds: Bounds3,
    },
    /// A closed triangle mesh, outward by its winding.
    Mesh(Arc<SolidMesh>),
}

/// A closed triangle mesh and its hierarchy.
#[derive(Debug)]
pub struct SolidMesh {
    bvh: Bvh,
    bounds: Bounds3,
}

impl Solid {
    /// A ball, validated.
    pub fn sphere(center: Vec3, radius: f32) -> Result<Self, MediumError> {
        if !(center.is_finite() && radius.is_finite() && radius > 0.0) {
            return Err(MediumError::Region(format!(
                "a sphere needs a finite centre and a radius > 0, not {center} and {radius}"
            )));
        }
        Ok(Solid::Sphere { center, radius })
    }

    /// The cube `[-1, 1]^3` placed by `world_from_local`, which must be invertible.
    pub fn cube(world_from_local: Affine3A) -> Result<Self, MediumError> {
        let det = world_from_local.matrix3.determinant();
        if !(det.is_finite() && det.abs() > 0.0 && world_from_local.translation.is_finite()) {
            return Err(MediumError::Region(
                "a cube's placement must be finite and invertible".into(),
            ));
        }
        Ok(Solid::Cube {
            local_from_world: world_from_local.inverse(),
            bounds: Bounds3::new(Vec3::NEG_ONE, Vec3::ONE).transformed(&world_from_local),
        })
    }

    /// The mesh placed by `transform`; degenerate triangles are left out.
    pub fn mesh(mesh: &TriangleMesh, transform: &Affine3A) -> Result<Self, MediumError> {
        mesh.validate()
            .map_err(|e| MediumError::Region(e.to_string()))?;
        let p: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|&v| transform.transform_point3(v))
            .collect();
        let prims: Vec<Prim> = mesh
            .indices
            .chunks_exact(3)
            .filter_map(|tri| {
                let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| p[i as usize]);
                let (e1, e2) = (b - a, c - a);
                (e1.cross(e2).length_squared() > 0.0).then_some(Prim {
                    kind: PrimKind::Triangle {
                        p0: a,
                        e1,
                        e2,
                        normals: u32::MAX,
                        uvs: u32::MAX,
                    },
                    surface: 0,
                })
            })
            .collect();
        if prims.len() < 4 {
            return Err(MediumError::Region(format!(
                "a mesh bounding a medium must be closed: it has {} non-degenerate triangles",
                prims.len()
            )));
        }
        let bvh = Bvh::new(prims);
        let bounds = bvh.bounds().expect("a mesh of triangles has bounds");
        Ok(Solid::Mesh(Arc::new(SolidMesh { bvh, bounds })))
    }

    /// World bounding box.
    pub fn bounds(&self) -> Bounds3 {
        match self {
            Solid::Sphere { center, radius } => Bounds3::new(
                *center - Vec3::splat(*radius),
                *center + Vec3::splat(*radius),
            ),
            Solid::Cube { bounds, .. } => *bounds,
            Solid::Mesh(m) => m.bounds,
        }
    }

    /// Appends to `out` the parts of `[a, b]` of `ray` inside the shape, in order.
    pub fn intervals(&self, ray: &Ray, a: f32, b: f32, out: &mut Intervals) {
        let mut push = |s: f32, e: f32| {
            let (s, e) = (s.max(a), e.min(b));
            if e > s {
                out.push((s, e));
            }
        };
        match self {
            Solid::Sphere { center, radius } => {
                let d2 = ray.d.length_squared();
                let oc = ray.o - *center;
                let half_b = oc.dot(ray.d);
                let c = oc.length_squared() - radius * radius;
                let disc = half_b * half_b - d2 * c;
                if disc < 0.0 {
                    return;
                }
                // The stable pair of roots of d2 t^2 + 2 half_b t + c = 0.
                let q = -(half_b + half_b.signum() * disc.sqrt());
                if q == 0.0 {
                    return;
                }
                let (t0, t1) = (q / d2, c / q);
                push(t0.min(t1), t0.max(t1));
            }
            Solid::Cube {
                local_from_world, ..
            } => {
                let local = ray.transformed(local_from_world);
                if let Some((s, e)) = Bounds3::new(Vec3::NEG_ONE, Vec3::ONE).intersect(&local, a, b)
                {
                    push(s, e);
                }
            }
            Solid::Mesh(m) => {
                // Every crossing after a, in order; the state at a is the first's.
                let mut crossings: SmallVec<[(f32, bool); 8]> = SmallVec::new();
                m.bvh.for_each_hit(ray, a, f32::INFINITY, |t, prim| {
                    if let PrimKind::Triangle { e1, e2, .. } = prim.kind {
                        crossings.push((t, e1.cross(e2).dot(ray.d) < 0.0));
                    }
                });
                crossings.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut open = match crossings.first() {
                    Some(&(_, entering)) if !entering => Some(a),
                    _ => None,
                };
                for &(t, entering) in crossings.iter().take(MAX_CROSSINGS) {
                    if entering {
                        open.get_or_insert(t);
                    } else if let Some(s) = open.take() {
                        push(s, t);
                    }
                    if t >= b {
                        break;
                    }
                }
                if let Some(s) = open {
                    push(s, b);
                }
            }
        }
    }

    /// Whether `p` is inside.
    pub fn contains(&self, p: Vec3) -> bool {
        match self {
            Solid::Sphere { center, radius } => (p - *center).length_squared() <= radius * radius,
            Solid::Cube {
                local_from_world, ..
            } => local_from_world
                .transform_point3(p)
                .abs()
                .cmple(Vec3::ONE)
                .all(),
            Solid::Mesh(m) => {
                if !m.bounds.contains(p) {
                    return false;
                }
                // Off the axes, so that the probe meets edges and vertices rarely.
                let d = Vec3::new(0.5773, 0.5774, 0.5775).normalize();
                m.bvh
                    .intersect(&Ray::new(p, d), 0.0, f32::INFINITY, &[], &[], false)
                    .is_some_and(|(hit, _)| hit.n.dot(d) > 0.0)
            }
        }
    }
}

/// Where a medium exists inside its box: inside `inside` (or the whole box), outside
/// every hole.
#[derive(Clone, Debug)]
pub struct Region {
    /// The shape the medium fills; `None`: its whole box.
    pub inside: Option<Solid>,
    /// Shapes cut out of it.
    pub holes: Vec<Solid>,
}

impl Region {
    /// The region inside `inside` (or the box), less `holes`.
    pub fn new(inside: Option<Solid>, holes: Vec<Solid>) -> Self {
        Self { inside, holes }
    }

    /// The parts of `[a, b]` of `ray` in the region, in order, into `out` (cleared).
    pub fn intervals(&self, ray: &Ray, a: f32, b: f32, out: &mut Intervals) {
        out.clear();
        match &self.inside {
            Some(s) => s.intervals(ray, a, b, out),
            None => {
                if b > a {
                    out.push((a, b));
                }
            }
        }
        let mut hole = Intervals::new();
        for h in &self.holes {
            if out.is_empty() {
                return;
            }
            hole.clear();
            h.intervals(ray, a, b, &mut hole);
            if !hole.is_empty() {
                subtract(out, &hole);
            }
        }
    }

    /// Whether the point `p` (inside the medium's box) is in the region.
    pub fn contains(&self, p: Vec3) -> bool {
        self.inside.as_ref().is_none_or(|s| s.contains(p))
            && !self.holes.iter().any(|h| h.contains(p))
    }

    /// A box around the region, given the medium's box.
    pub fn bounds(&self, medium_box: Bounds3) -> Bounds3 {
        match &self.inside {
            None => medium_box,
            Some(s) => {
                let b = s.bounds();
                Bounds3::new(b.min.max(medium_box.min), b.max.min(medium_box.max))
            }
        }
    }
}

/// The parts of a medium's box interval `interval` of `ray` in its `region` (all of it
/// without one), into `out` (cleared).
#[inline]
pub(crate) fn clip(
    region: Option<&Region>,
    ray: &Ray,
    interval: Option<(f32, f32)>,
    out: &mut Intervals,
) {
    out.clear();
    if let Some((a, b)) = interval {
        match region {
            None => out.push((a, b)),
            Some(r) => r.intervals(ray, a, b, out),
        }
    }
}

/// `out` less the sorted, disjoint intervals `cut`.
fn subtract(out: &mut Intervals, cut: &[(f32, f32)]) {
    let kept: Intervals = out
        .iter()
        .flat_map(|&(s, e)| {
            let mut pieces = Intervals::new();
            let mut start = s;
            for &(cs, ce) in cut {
                if ce <= start || cs >= e {
                    continue;
                }
                if cs > start {
                    pieces.push((start, cs));
                }
                start = start.max(ce);
            }
            if e > start {
                pieces.push((start, e));
            }
            pieces
        })
        .collect();
    *out = kept;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube [-1, 1]^3 as 12 triangles, outward.
    fn cube_mesh() -> TriangleMesh {
        let obj =
            "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
                   f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\n\
                   f 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
        TriangleMesh::parse_obj(obj).unwrap()
    }

    fn intervals(s: &Solid, ray: &Ray, a: f32, b: f32) -> Vec<(f32, f32)> {
        let mut out = Intervals::new();
        s.intervals(ray, a, b, &mut out);
        out.to_vec()
    }

    fn close(got: &[(f32, f32)], want: &[(f32, f32)]) -> bool {
        got.len() == want.len()
            && got
                .iter()
                .zip(want)
                .all(|(g, w)| (g.0 - w.0).abs() < 1e-5 && (g.1 - w.1).abs() < 1e-5)
    }

    #[test]
    fn sphere_cube_and_mesh_intervals_are_the_chords() {
        let ray = Ray::new(Vec3::new(-3.0, 0.0, 0.0), Vec3::X);
        let sphere = Solid::sphere(Vec3::ZERO, 1.0).unwrap();
        let cube = Solid::cube(Affine3A::IDENTITY).unwrap();
        let mesh = Solid::mesh(&cube_mesh(), &Affine3A::IDENTITY).unwrap();
        for s in [&sphere, &cube, &mesh] {
            assert!(
                close(&intervals(s, &ray, 0.0, 10.0), &[(2.0, 4.0)]),
                "{s:?}"
            );
            // Starting inside, and ending inside.
            assert!(close(&intervals(s, &ray, 2.5, 3.5), &[(2.5, 3.5)]), "{s:?}");
            assert!(close(&intervals(s, &ray, 0.0, 3.0), &[(2.0, 3.0)]), "{s:?}");
            assert!(intervals(s, &ray, 4.5, 9.0).is_empty(), "{s:?}");
            assert!(s.contains(Vec3::new(0.2, -0.3, 0.5)) && !s.contains(Vec3::splat(1.2)));
        }
        // A turned cube: 45 degrees about z, its chord along x is 2 sqrt 2.
        let turned = Solid::cube(Affine3A::from_rotation_z(std::f32::consts::FRAC_PI_4)).unwrap();
        let s2 = 2f32.sqrt();
        assert!(close(
            &intervals(&turned, &ray, 0.0, 10.0),
            &[(3.0 - s2, 3.0 + s2)]
        ));
    }

    #[test]
    fn a_torus_mesh_has_two_chords_and_a_hole_cuts_one() {
        // Two cubes side by side stand for a non-convex closed mesh.
        let mut two = cube_mesh();
        let shifted = cube_mesh();
        let base = two.positions.len() as u32;
        two.positions.extend(
            shifted
                .positions
                .iter()
                .map(|p| *p + Vec3::new(3.0, 0.0, 0.0)),
        );
        two.indices.extend(shifted.indices.iter().map(|i| i + base));
        let mesh = Solid::mesh(&two, &Affine3A::IDENTITY).unwrap();
        let ray = Ray::new(Vec3::new(-3.0, 0.2, 0.1), Vec3::X);
        assert!(close(
            &intervals(&mesh, &ray, 0.0, 20.0),
            &[(2.0, 4.0), (5.0, 7.0)]
        ));
        assert!(!mesh.contains(Vec3::new(1.5, 0.0, 0.0)));
        assert!(mesh.contains(Vec3::new(3.5, 0.0, 0.0)));
        let region = Region::new(
            Some(mesh),
            vec![Solid::sphere(Vec3::new(3.0, 0.2, 0.1), 0.5).unwrap()],
        );
        let mut out = Intervals::new();
        region.intervals(&ray, 0.0, 20.0, &mut out);
        assert!(
            close(&out, &[(2.0, 4.0), (5.0, 5.5), (6.5, 7.0)]),
            "{out:?}"
        );
        assert!(!region.contains(Vec3::new(3.0, 0.2, 0.1)));
        assert!(region.contains(Vec3::new(3.8, 0.2, 0.1)));
    }

    #[test]
    fn an_open_mesh_or_a_bad_shape_is_refused() {
        let mut open = cube_mesh();
        open.indices.truncate(9);
        assert!(Solid::mesh(&open, &Affine3A::IDENTITY).is_err());
        assert!(Solid::sphere(Vec3::ZERO, 0.0).is_err());
        assert!(Solid::cube(Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0))).is_err());
    }
}
