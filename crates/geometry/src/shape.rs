//! Ray intersection of the primitive shapes (paper §1: "other procedural objects" ray
//! traced with the density): spheres, axis-aligned boxes, triangles (Möller-Trumbore)
//! and infinite planes.

use glam::{Vec2, Vec3};
use voltrace_core::{Bounds3, Ray};

/// Where a ray meets a primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PrimHit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Geometric unit normal (outward for spheres and boxes, by winding for triangles).
    pub n: Vec3,
    /// Shading normal (interpolated vertex normals where a mesh has them).
    pub shading_n: Vec3,
    /// Surface coordinates, as Mitsuba defines them: a sphere's (phi / 2 pi,
    /// theta / pi) about +z, a triangle's interpolated texture coordinates or else its
    /// barycentric (b1, b2); zero on boxes and planes.
    pub uv: Vec2,
}

/// A bounded primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimKind {
    /// A sphere.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius (> 0).
        radius: f32,
    },
    /// An axis-aligned box.
    Cuboid {
        /// Lower corner.
        min: Vec3,
        /// Upper corner.
        max: Vec3,
    },
    /// A triangle `p0, p0 + e1, p0 + e2`.
    Triangle {
        /// First vertex.
        p0: Vec3,
        /// Second vertex minus the first.
        e1: Vec3,
        /// Third vertex minus the first.
        e2: Vec3,
        /// Index of the vertex normals in [`crate::Geometry`]'s normal table, or
        /// `u32::MAX` for a flat triangle.
        normals: u32,
        /// Index of the vertex texture coordinates in [`crate::Geometry`]'s table, or
        /// `u32::MAX` for none.
        uvs: u32,
    },
}

/// A primitive and the surface (material) it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prim {
    /// Its shape.
    pub kind: PrimKind,
    /// Index of its surface in the scene.
    pub surface: u32,
}

/// Hits closer than this fraction of the ray's scale are ignored (self-intersection).
pub const T_EPSILON: f32 = 1e-4;

impl PrimKind {
    /// World bounding box.
    pub fn bounds(&self) -> Bounds3 {
        match *self {
            PrimKind::Sphere { center, radius } => {
                Bounds3::new(center - Vec3::splat(radius), center + Vec3::splat(radius))
            }
            PrimKind::Cuboid { min, max } => Bounds3::new(min, max),
            PrimKind::Triangle { p0, e1, e2, .. } => {
                let (p1, p2) = (p0 + e1, p0 + e2);
                Bounds3::new(p0.min(p1).min(p2), p0.max(p1).max(p2))
            }
        }
    }

    /// The nearest hit with `t` in `(t_min, t_max)`; shading normals and texture
    /// coordinates of triangles are looked up in `normals` and `uvs` (three per
    /// triangle).
    #[inline]
    pub fn intersect(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        normals: &[Vec3],
        uvs: &[Vec2],
    ) -> Option<PrimHit> {
        self.hit(ray, t_min, t_max)
            .map(|(t, b)| self.surface_at(ray, t, b, normals, uvs))
    }

    /// The ray parameter of the nearest hit in `(t_min, t_max)` and, for a triangle,
    /// its barycentric coordinates (b1, b2): the cheap part of [`intersect`](Self::intersect),
    /// which the BVH runs on every candidate.
    #[inline]
    pub fn hit(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, Vec2)> {
        match *self {
            PrimKind::Sphere { center, radius } => {
                // |o + t d - c|^2 = r^2 with |d| = 1; the half-b form, stable for far rays.
                let oc = ray.o - center;
                let b = oc.dot(ray.d);
                let c = oc.length_squared() - radius * radius;
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                let q = if b > 0.0 { -b - sq } else { -b + sq };
                let (mut t0, mut t1) = (q, c / q);
                if t0 > t1 {
                    std::mem::swap(&mut t0, &mut t1);
                }
                let t = if t0 > t_min { t0 } else { t1 };
                (t > t_min && t < t_max).then_some((t, Vec2::ZERO))
            }
            PrimKind::Cuboid { min, max } => {
                let inv = ray.d.recip();
                let t_lo = (min - ray.o) * inv;
                let t_hi = (max - ray.o) * inv;
                let t0 = t_lo.min(t_hi).max_element();
                let t1 = t_lo.max(t_hi).min_element();
                if t0 > t1 {
                    return None;
                }
                let t = if t0 > t_min { t0 } else { t1 };
                (t > t_min && t < t_max).then_some((t, Vec2::ZERO))
            }
            PrimKind::Triangle { p0, e1, e2, .. } => {
                let pvec = ray.d.cross(e2);
                let det = e1.dot(pvec);
                if det.abs() < 1e-12 {
                    return None;
                }
                let inv_det = 1.0 / det;
                let tvec = ray.o - p0;
                let u = tvec.dot(pvec) * inv_det;
                if !(0.0..=1.0).contains(&u) {
                    return None;
                }
                let qvec = tvec.cross(e1);
                let v = ray.d.dot(qvec) * inv_det;
                if v < 0.0 || u + v > 1.0 {
                    return None;
                }
                let t = e2.dot(qvec) * inv_det;
                (t > t_min && t < t_max).then_some((t, Vec2::new(u, v)))
            }
        }
    }

    /// The normals and surface coordinates of the hit [`hit`](Self::hit) found at `t`
    /// (barycentrics `b` for a triangle).
    #[inline]
    pub fn surface_at(
        &self,
        ray: &Ray,
        t: f32,
        b: Vec2,
        normals: &[Vec3],
        uvs: &[Vec2],
    ) -> PrimHit {
        match *self {
            PrimKind::Sphere { center, radius } => {
                let n = (ray.at(t) - center) / radius;
                let phi = n.y.atan2(n.x);
                let phi = if phi < 0.0 {
                    phi + 2.0 * std::f32::consts::PI
                } else {
                    phi
                };
                let uv = Vec2::new(
                    phi * (0.5 * std::f32::consts::FRAC_1_PI),
                    n.z.clamp(-1.0, 1.0).acos() * std::f32::consts::FRAC_1_PI,
                );
                PrimHit {
                    t,
                    n,
                    shading_n: n,
                    uv,
                }
            }
            PrimKind::Cuboid { min, max } => {
                // The face whose slab gives t: the axis where t is the entry (or exit)
                // parameter, the side the point lies nearer.
                let inv = ray.d.recip();
                let t_lo = (min - ray.o) * inv;
                let t_hi = (max - ray.o) * inv;
                let (near, far) = (t_lo.min(t_hi), t_lo.max(t_hi));
                let face_t = if near.max_element() == t { near } else { far };
                let axis = if face_t.x == t {
                    0
                } else if face_t.y == t {
                    1
                } else {
                    2
                };
                let mut n = Vec3::ZERO;
                let p = ray.at(t);
                n[axis] = if (p[axis] - min[axis]).abs() < (p[axis] - max[axis]).abs() {
                    -1.0
                } else {
                    1.0
                };
                PrimHit {
                    t,
                    n,
                    shading_n: n,
                    uv: Vec2::ZERO,
                }
            }
            PrimKind::Triangle {
                e1,
                e2,
                normals: ni,
                uvs: ti,
                ..
            } => {
                let (u, v) = (b.x, b.y);
                let n = e1.cross(e2).normalize();
                let shading_n = if ni == u32::MAX {
                    n
                } else {
                    let k = ni as usize * 3;
                    let s = (1.0 - u - v) * normals[k] + u * normals[k + 1] + v * normals[k + 2];
                    s.try_normalize().unwrap_or(n)
                };
                let uv = if ti == u32::MAX {
                    b
                } else {
                    let k = ti as usize * 3;
                    (1.0 - u - v) * uvs[k] + u * uvs[k + 1] + v * uvs[k + 2]
                };
                PrimHit {
                    t,
                    n,
                    shading_n,
                    uv,
                }
            }
        }
    }
}

/// An infinite plane through `point` with unit normal `normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point on the plane.
    pub point: Vec3,
    /// Unit normal.
    pub normal: Vec3,
}

impl Plane {
    /// The hit with `t` in `(t_min, t_max)`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<PrimHit> {
        let denom = self.normal.dot(ray.d);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = (self.point - ray.o).dot(self.normal) / denom;
        (t > t_min && t < t_max).then_some(PrimHit {
            t,
            n: self.normal,
            shading_n: self.normal,
            uv: Vec2::ZERO,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_hits_front_then_back_from_inside() {
        let s = PrimKind::Sphere {
            center: Vec3::new(0.0, 0.0, 5.0),
            radius: 1.0,
        };
        let ray = Ray::new(Vec3::ZERO, Vec3::Z);
        let h = s.intersect(&ray, 0.0, f32::INFINITY, &[], &[]).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5 && (h.n - -Vec3::Z).length() < 1e-5);
        let inside = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z);
        let h = s.intersect(&inside, 0.0, f32::INFINITY, &[], &[]).unwrap();
        assert!((h.t - 1.0).abs() < 1e-5 && (h.n - Vec3::Z).length() < 1e-5);
        assert!(s.intersect(&ray, 0.0, 3.9, &[], &[]).is_none());
    }

    #[test]
    fn box_face_normals() {
        let b = PrimKind::Cuboid {
            min: Vec3::ZERO,
            max: Vec3::ONE,
        };
        let ray = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
        let h = b.intersect(&ray, 0.0, f32::INFINITY, &[], &[]).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6 && h.n == -Vec3::Z, "{h:?}");
        let ray = Ray::new(Vec3::new(3.0, 0.5, 0.25), -Vec3::X);
        let h = b.intersect(&ray, 0.0, f32::INFINITY, &[], &[]).unwrap();
        assert!((h.t - 2.0).abs() < 1e-6 && h.n == Vec3::X, "{h:?}");
    }

    #[test]
    fn triangle_barycentric_edges_and_interpolated_normals() {
        let t = PrimKind::Triangle {
            p0: Vec3::ZERO,
            e1: Vec3::X,
            e2: Vec3::Y,
            normals: 0,
            uvs: 0,
        };
        let normals = [Vec3::Z, Vec3::Z, Vec3::new(0.0, 1.0, 1.0).normalize()];
        let uvs = [
            Vec2::new(0.5, 0.5),
            Vec2::new(1.5, 0.5),
            Vec2::new(0.5, -1.5),
        ];
        let down = |x, y| Ray::new(Vec3::new(x, y, 1.0), -Vec3::Z);
        let h = t
            .intersect(&down(0.25, 0.25), 0.0, 10.0, &normals, &uvs)
            .unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!(h.n == Vec3::Z && h.shading_n.y > 0.0);
        // (b1, b2) = (0.25, 0.25): 0.5 uv0 + 0.25 uv1 + 0.25 uv2.
        assert!((h.uv - Vec2::new(0.75, 0.0)).length() < 1e-6, "{}", h.uv);
        assert!(t
            .intersect(&down(0.6, 0.6), 0.0, 10.0, &normals, &uvs)
            .is_none());
        assert!(t
            .intersect(&down(-0.01, 0.5), 0.0, 10.0, &normals, &uvs)
            .is_none());
        // Without texture coordinates: the barycentric coordinates, as Mitsuba's.
        let flat = PrimKind::Triangle {
            p0: Vec3::ZERO,
            e1: Vec3::X,
            e2: Vec3::Y,
            normals: u32::MAX,
            uvs: u32::MAX,
        };
        let h = flat
            .intersect(&down(0.1, 0.3), 0.0, 10.0, &[], &[])
            .unwrap();
        assert!((h.uv - Vec2::new(0.1, 0.3)).length() < 1e-6, "{}", h.uv);
    }

    #[test]
    fn sphere_coordinates_are_mitsubas() {
        let s = PrimKind::Sphere {
            center: Vec3::new(1.0, 2.0, 3.0),
            radius: 2.0,
        };
        // Hit at the point of direction (0, -1, 0) from the centre: phi = 3 pi / 2,
        // theta = pi / 2.
        let ray = Ray::new(Vec3::new(1.0, -5.0, 3.0), Vec3::Y);
        let h = s.intersect(&ray, 0.0, f32::INFINITY, &[], &[]).unwrap();
        assert!((h.uv - Vec2::new(0.75, 0.5)).length() < 1e-6, "{}", h.uv);
        // The north pole: v = 0.
        let ray = Ray::new(Vec3::new(1.0, 2.0, 9.0), Vec3::NEG_Z);
        let h = s.intersect(&ray, 0.0, f32::INFINITY, &[], &[]).unwrap();
        assert!(h.uv.y.abs() < 1e-3, "{}", h.uv);
    }

    #[test]
    fn plane_hit() {
        let p = Plane {
            point: Vec3::ZERO,
            normal: Vec3::Z,
        };
        let ray = Ray::new(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.0, 0.6, -0.8));
        let h = p.intersect(&ray, 0.0, f32::INFINITY).unwrap();
        assert!((ray.at(h.t).z).abs() < 1e-5);
        assert!(p.intersect(&Ray::new(Vec3::Z, Vec3::X), 0.0, 1e9).is_none());
    }
}
