//! A spot light: a point light whose intensity falls off smoothly toward the edge of a
//! cone (pbrt-v4's `SpotLight`: a smoothstep between the cosines of the cone's edge and
//! of the start of its falloff).

use glam::Vec3;
use voltrace_core::Rgb;

/// A point light in a cone around `axis`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    /// Position (world).
    pub position: Vec3,
    /// Radiant intensity on the axis, RGB.
    pub intensity: Rgb,
    /// Unit direction the spot points to.
    pub axis: Vec3,
    /// Cosine of the cone's half-angle (no light outside it).
    pub cos_edge: f32,
    /// Cosine of the half-angle where the falloff starts (full intensity inside it);
    /// at least `cos_edge`.
    pub cos_falloff_start: f32,
}

impl SpotLight {
    /// The fraction of the axial intensity sent toward the unit direction `w` (away
    /// from the light): 1 inside the inner cone, 0 outside the edge, smoothstep between.
    #[inline]
    pub fn falloff(&self, w: Vec3) -> f32 {
        let c = w.dot(self.axis);
        if c >= self.cos_falloff_start {
            return 1.0;
        }
        if c <= self.cos_edge {
            return 0.0;
        }
        let t = (c - self.cos_edge) / (self.cos_falloff_start - self.cos_edge);
        t * t * (3.0 - 2.0 * t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Light;

    #[test]
    fn the_cone_edge_is_dark_and_the_falloff_smooth() {
        let spot = SpotLight {
            position: Vec3::ZERO,
            intensity: Vec3::ONE,
            axis: Vec3::NEG_Z,
            cos_edge: 30f32.to_radians().cos(),
            cos_falloff_start: 25f32.to_radians().cos(),
        };
        let at = |deg: f32| {
            let w = Vec3::new(deg.to_radians().sin(), 0.0, -deg.to_radians().cos());
            Light::Spot(spot).sample(w * 2.0).irradiance.x * 4.0
        };
        assert!((at(0.0) - 1.0).abs() < 1e-6 && (at(24.9) - 1.0).abs() < 1e-6);
        assert_eq!((at(30.1), at(90.0)), (0.0, 0.0));
        // Halfway in cosine between the two cones: smoothstep(1/2) = 1/2.
        let mid = ((spot.cos_edge + spot.cos_falloff_start) / 2.0)
            .acos()
            .to_degrees();
        assert!((at(mid) - 0.5).abs() < 1e-4, "{}", at(mid));
        let mut last = 1.0;
        for k in 0..=60 {
            let v = at(25.0 + k as f32 / 12.0);
            assert!(v <= last + 1e-6);
            last = v;
        }
    }
}
