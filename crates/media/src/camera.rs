//! Cameras: a perspective pinhole and an orthographic projection. The eye may sit
//! anywhere, inside the density included.
//!
//! ```toml
//! [camera]
//! type = "perspective"        # or "orthographic"
//! position = [0.5, -1.6, 0.25]
//! look_at = [0.5, 0.5, 0.25]
//! up = [0.0, 0.0, 1.0]
//! fov = 40.0                  # vertical field of view, degrees (perspective)
//! # height = 1.2              # height of the view, scene units (orthographic)
//! ```

use glam::Vec3;
use voltrace_core::Ray;

/// How film points map to rays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Pinhole with a vertical field of view (radians).
    Perspective {
        /// Vertical field of view in radians, in (0, pi).
        fov_y: f32,
    },
    /// Parallel rays; the view is `height` scene units tall.
    Orthographic {
        /// Height of the view in scene units.
        height: f32,
    },
}

/// Invalid camera parameters.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum CameraError {
    /// `look_at` equals `position`.
    #[error("look_at equals position: the camera has no viewing direction")]
    NoDirection,
    /// `up` is parallel to the viewing direction.
    #[error("up is parallel to the viewing direction")]
    UpParallel,
    /// Field of view outside (0, 180) degrees.
    #[error("fov = {0} degrees: must lie in (0, 180)")]
    Fov(f32),
    /// Orthographic height not positive.
    #[error("height = {0}: must be > 0")]
    Height(f32),
}

/// A camera: a projection and an orthonormal frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// The projection.
    pub projection: Projection,
    half_h: f32,
    aspect: f32,
}

impl Camera {
    /// A camera at `position` looking at `look_at`, for an image of `aspect` = width /
    /// height.
    pub fn new(
        position: Vec3,
        look_at: Vec3,
        up: Vec3,
        projection: Projection,
        aspect: f32,
    ) -> Result<Self, CameraError> {
        let forward = (look_at - position).normalize_or_zero();
        if forward == Vec3::ZERO {
            return Err(CameraError::NoDirection);
        }
        let right = forward.cross(up).normalize_or_zero();
        if right == Vec3::ZERO || forward.cross(up.normalize_or_zero()).length() < 1e-6 {
            return Err(CameraError::UpParallel);
        }
        let up = right.cross(forward);
        let half_h = match projection {
            Projection::Perspective { fov_y } => {
                let deg = fov_y.to_degrees();
                if !(deg > 0.0 && deg < 180.0) {
                    return Err(CameraError::Fov(deg));
                }
                (0.5 * fov_y).tan()
            }
            Projection::Orthographic { height } => {
                if !(height > 0.0 && height.is_finite()) {
                    return Err(CameraError::Height(height));
                }
                0.5 * height
            }
        };
        Ok(Self {
            position,
            forward,
            right,
            up,
            projection,
            half_h,
            aspect,
        })
    }

    /// The ray through film point `(u, v)` in [0, 1]^2, u to the right, v downward.
    /// Its direction is unit length.
    #[inline]
    pub fn ray(&self, u: f32, v: f32) -> Ray {
        let x = (2.0 * u - 1.0) * self.half_h * self.aspect;
        let y = (1.0 - 2.0 * v) * self.half_h;
        match self.projection {
            Projection::Perspective { .. } => Ray::new(
                self.position,
                (self.forward + self.right * x + self.up * y).normalize(),
            ),
            Projection::Orthographic { .. } => {
                Ray::new(self.position + self.right * x + self.up * y, self.forward)
            }
        }
    }

    /// The viewing direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_target_and_fov_spans_image() {
        let cam = Camera::new(
            Vec3::ZERO,
            Vec3::Y,
            Vec3::Z,
            Projection::Perspective {
                fov_y: 90f32.to_radians(),
            },
            1.0,
        )
        .unwrap();
        assert!((cam.ray(0.5, 0.5).d - Vec3::Y).length() < 1e-6);
        // Top edge at 45 degrees up, image right is +x.
        let top = cam.ray(0.5, 0.0).d;
        assert!((top.z - top.y).abs() < 1e-6 && top.z > 0.0);
        assert!(cam.ray(1.0, 0.5).d.x > 0.0);
        let e = Camera::new(
            Vec3::ZERO,
            Vec3::Z,
            Vec3::Z,
            Projection::Orthographic { height: 1.0 },
            1.0,
        );
        assert_eq!(e.unwrap_err(), CameraError::UpParallel);
    }
}
