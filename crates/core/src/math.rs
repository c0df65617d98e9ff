//! Rays, axis-aligned boxes and ray-box intersection (slab method).

use glam::{Affine3A, Vec3};

/// A ray `o + t d`. Integrators keep `d` unit length in world space so that `t` is a
/// distance; transformed into medium space `d` may not be unit, and `t` keeps meaning
/// world distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Origin.
    pub o: Vec3,
    /// Direction.
    pub d: Vec3,
}

impl Ray {
    /// A ray from origin `o` along direction `d`.
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Self { o, d }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }

    /// The same ray expressed in another space (`to_from_this`), parameter preserved.
    pub fn transformed(&self, to_from_this: &Affine3A) -> Ray {
        Ray {
            o: to_from_this.transform_point3(self.o),
            d: to_from_this.transform_vector3(self.d),
        }
    }
}

/// An axis-aligned box `[min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Bounds3 {
    /// A box from its corners (callers ensure `min <= max` componentwise).
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// Edge lengths.
    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    /// Centre point.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Whether `p` lies inside or on the boundary.
    #[inline]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The smallest box holding both.
    pub fn union(&self, other: &Bounds3) -> Bounds3 {
        Bounds3::new(self.min.min(other.min), self.max.max(other.max))
    }

    /// The world-space box holding this box after `transform`.
    pub fn transformed(&self, transform: &Affine3A) -> Bounds3 {
        let mut out = Bounds3::new(Vec3::INFINITY, Vec3::NEG_INFINITY);
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
            let p = transform.transform_point3(corner);
            out.min = out.min.min(p);
            out.max = out.max.max(p);
        }
        out
    }

    /// Entry and exit parameters of `ray` through the box, clipped to `[t_min, t_max]`,
    /// or `None` if it misses. Slab method; robust to zero direction components.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        let mut t0 = t_min;
        let mut t1 = t_max;
        for a in 0..3 {
            let inv = 1.0 / ray.d[a];
            let mut near = (self.min[a] - ray.o[a]) * inv;
            let mut far = (self.max[a] - ray.o[a]) * inv;
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            // A zero direction gives NaN when the origin lies on the slab: treat as inside.
            if near.is_nan() || far.is_nan() {
                if ray.o[a] < self.min[a] || ray.o[a] > self.max[a] {
                    return None;
                }
                continue;
            }
            t0 = t0.max(near);
            t1 = t1.min(far);
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_box_entry_exit() {
        let b = Bounds3::new(Vec3::ZERO, Vec3::ONE);
        let r = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
        let (t0, t1) = b.intersect(&r, 0.0, f32::INFINITY).unwrap();
        assert!((t0 - 1.0).abs() < 1e-6 && (t1 - 2.0).abs() < 1e-6);
        // Origin inside: entry clipped to 0.
        let r = Ray::new(Vec3::splat(0.5), Vec3::X);
        let (t0, t1) = b.intersect(&r, 0.0, f32::INFINITY).unwrap();
        assert!(t0 == 0.0 && (t1 - 0.5).abs() < 1e-6);
        // Parallel miss.
        let r = Ray::new(Vec3::new(2.0, 0.5, 0.5), Vec3::Y);
        assert!(b.intersect(&r, 0.0, f32::INFINITY).is_none());
    }
}
