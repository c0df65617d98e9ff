//! Cameras: a perspective or orthographic projection, optionally through a thin lens
//! (depth of field) and moving over a shutter interval (motion blur). The eye may sit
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
//! # aperture = 0.02           # lens radius, scene units (0: pinhole)
//! # focus_distance = 2.1      # distance of the plane in focus (default: to look_at)
//! ```
//!
//! The thin lens is pbrt-v4's (`lensradius`, `focaldistance`): a ray through film point
//! (u, v) leaves a point of the lens disk (radius `aperture`) toward the point the
//! pinhole ray through (u, v) meets on the plane of focus, a plane perpendicular to the
//! viewing direction at `focus_distance` from the eye. A point at depth z (along the
//! viewing direction) is then imaged as a disk, the circle of confusion, of radius
//! `aperture * |1/z - 1/focus_distance|` in the film's tangent units (perspective; so
//! `height / (2 tan(fov/2))` times that in pixels), `aperture * |1 - z/focus_distance|`
//! in scene units (orthographic).
//!
use glam::{Vec2, Vec3};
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
    /// Lens radius negative or not finite.
    #[error("aperture = {0}: the lens radius must be finite and >= 0 (0: a pinhole)")]
    Aperture(f32),
    /// Focus distance not positive.
    #[error("focus_distance = {0}: must be finite and > 0")]
    FocusDistance(f32),
}

/// A thin lens: its radius and the distance of the plane in focus.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThinLens {
    radius: f32,
    focus_distance: Option<f32>,
}

impl ThinLens {
    /// No lens: a pinhole camera, everything in focus.
    pub const PINHOLE: ThinLens = ThinLens {
        radius: 0.0,
        focus_distance: None,
    };

    /// A lens of `radius` (scene units, >= 0; 0 is a pinhole) focused at
    /// `focus_distance` (scene units along the viewing direction, > 0; `None`: the
    /// distance from the eye to the camera's look-at point).
    pub fn new(radius: f32, focus_distance: Option<f32>) -> Result<Self, CameraError> {
        if !(radius >= 0.0 && radius.is_finite()) {
            return Err(CameraError::Aperture(radius));
        }
        if let Some(f) = focus_distance {
            if !(f > 0.0 && f.is_finite()) {
                return Err(CameraError::FocusDistance(f));
            }
        }
        Ok(Self {
            radius,
            focus_distance,
        })
    }

    /// The lens radius (0: a pinhole).
    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// The focus distance given (`None`: the look-at point's distance).
    pub fn focus_distance(&self) -> Option<f32> {
        self.focus_distance
    }
}

/// Camera poses across the shutter interval: the camera at [`MOTION_KNOTS`] evenly
/// spaced times, open to close, between which a sample's camera is interpolated.
pub const MOTION_KNOTS: usize = 9;

/// Where the camera is and what it sees at one time: its frame, the film's half height
/// (tangent or scene units) and the distance to its look-at point.
#[derive(Clone, Copy, Debug, PartialEq)]
struct View {
    position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    half_h: f32,
    look_distance: f32,
}

impl View {
    /// The view a fraction `t` of the way from `self` to `b`: positions, half heights
    /// and look-at distances linear, the frame's directions blended and made orthonormal
    /// again.
    fn lerp(&self, b: &View, t: f32) -> View {
        let forward = self
            .forward
            .lerp(b.forward, t)
            .try_normalize()
            .unwrap_or(self.forward);
        let right = forward
            .cross(self.up.lerp(b.up, t))
            .try_normalize()
            .unwrap_or(self.right);
        View {
            position: self.position.lerp(b.position, t),
            forward,
            right,
            up: right.cross(forward),
            half_h: self.half_h + (b.half_h - self.half_h) * t,
            look_distance: self.look_distance + (b.look_distance - self.look_distance) * t,
        }
    }
}

/// The view at shutter time `time` in [0, 1], linear between the knots around it.
fn view_at(knots: &[View; MOTION_KNOTS], time: f32) -> View {
    let s = time.clamp(0.0, 1.0) * (MOTION_KNOTS - 1) as f32;
    let i = (s as usize).min(MOTION_KNOTS - 2);
    knots[i].lerp(&knots[i + 1], s - i as f32)
}

/// A camera: a projection, an orthonormal frame, a thin lens (radius 0: a pinhole) and,
/// for a camera that moves while the shutter is open, its poses over the shutter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (the lens centre; with motion, at the frame's own time).
    pub position: Vec3,
    /// The projection.
    pub projection: Projection,
    view: View,
    aspect: f32,
    lens: ThinLens,
    /// Poses from shutter open to close; `None` for a camera still over the shutter.
    motion: Option<[View; MOTION_KNOTS]>,
    /// The shutter's open and close times, frames from the frame's own time (equal: an
    /// instant).
    shutter: [f32; 2],
}

impl Camera {
    /// A pinhole camera at `position` looking at `look_at`, for an image of `aspect` =
    /// width / height.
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
            projection,
            view: View {
                position,
                forward,
                right,
                up,
                half_h,
                look_distance: (look_at - position).length(),
            },
            aspect,
            lens: ThinLens::PINHOLE,
            motion: None,
            shutter: [0.0, 0.0],
        })
    }

    /// The camera seen through `lens` (depth of field; [`ThinLens::PINHOLE`]: none).
    pub fn with_lens(mut self, lens: ThinLens) -> Self {
        self.lens = lens;
        self
    }

    /// The camera moving over the shutter through `poses`, the cameras at evenly spaced
    /// times from shutter open to close (their lenses and motion are ignored, this
    /// camera's lens applies to all; none: no motion). A sample at shutter time `t` in
    /// [0, 1] sees the camera interpolated linearly between the two poses around it, so
    /// a path through the poses is followed piecewise linearly over [`MOTION_KNOTS`]
    /// knots. Poses that are all the same leave the camera still (no time is drawn).
    pub fn with_motion(mut self, poses: &[Camera]) -> Self {
        let n = poses.len();
        if n == 0 {
            return self;
        }
        let knots: [View; MOTION_KNOTS] = std::array::from_fn(|k| {
            // The pose at time k / (MOTION_KNOTS - 1), between the given ones.
            let s = k as f32 / (MOTION_KNOTS - 1) as f32 * (n - 1) as f32;
            let i = (s as usize).min(n.saturating_sub(2));
            let a = poses[i].view;
            if n == 1 {
                return a;
            }
            a.lerp(&poses[i + 1].view, s - i as f32)
        });
        self.motion = knots[1..].iter().any(|v| *v != knots[0]).then_some(knots);
        self
    }

    /// The camera with its shutter open from `open` to `close`, frames from the
    /// frame's own time (what moving media are blurred over; the camera's own motion
    /// is given by [`Camera::with_motion`]).
    pub fn with_shutter(mut self, open: f32, close: f32) -> Self {
        self.shutter = [open, close];
        self
    }

    /// The shutter's open and close times, frames from the frame's own time.
    pub fn shutter(&self) -> [f32; 2] {
        self.shutter
    }

    /// The camera over the part `[a, b]` (fractions in [0, 1]) of its shutter: its
    /// shutter that part, its motion the poses between, its own time the middle
    /// (`a == b`: the camera still at that instant).
    pub fn during(&self, a: f32, b: f32) -> Camera {
        let mut c = *self;
        let [open, close] = self.shutter;
        c.shutter = [open + (close - open) * a, open + (close - open) * b];
        if let Some(knots) = &self.motion {
            let sub: [View; MOTION_KNOTS] = std::array::from_fn(|k| {
                view_at(knots, a + (b - a) * k as f32 / (MOTION_KNOTS - 1) as f32)
            });
            c.motion = sub[1..].iter().any(|v| *v != sub[0]).then_some(sub);
            // Its own time (pinhole rays, focus) at the part's middle.
            c.view = view_at(knots, 0.5 * (a + b));
            c.position = c.view.position;
        }
        c
    }

    /// The lens.
    pub fn lens(&self) -> ThinLens {
        self.lens
    }

    /// The distance of the plane in focus from the eye (at the frame's own time).
    pub fn focus_distance(&self) -> f32 {
        self.lens.focus_distance.unwrap_or(self.view.look_distance)
    }

    /// Whether the camera moves over the shutter (its rays take a time sample).
    pub fn moves(&self) -> bool {
        self.motion.is_some()
    }

    /// Whether every ray through a film point is the same: no lens, no motion, so that
    /// [`Camera::ray`] gives all of a sample's rays and no lens or time sample is drawn.
    #[inline]
    pub fn is_pinhole(&self) -> bool {
        self.lens.radius == 0.0 && self.motion.is_none()
    }

    /// The pinhole ray through film point `(u, v)` in [0, 1]^2, u to the right, v
    /// downward, from the lens centre at the frame's own time. Its direction is unit
    /// length.
    #[inline]
    pub fn ray(&self, u: f32, v: f32) -> Ray {
        let c = &self.view;
        let x = (2.0 * u - 1.0) * c.half_h * self.aspect;
        let y = (1.0 - 2.0 * v) * c.half_h;
        match self.projection {
            Projection::Perspective { .. } => {
                Ray::new(c.position, (c.forward + c.right * x + c.up * y).normalize())
            }
            Projection::Orthographic { .. } => {
                Ray::new(c.position + c.right * x + c.up * y, c.forward)
            }
        }
    }

    /// The ray through film point `(u, v)` of a sample with lens sample `lens` in
    /// [0, 1)^2 (mapped to a point of the lens disk; unused without an aperture) and
    /// shutter time `time` in [0, 1] (unused for a camera that does not move). Its
    /// direction is unit length. A pinhole still camera gives [`Camera::ray`].
    #[inline]
    pub fn ray_at(&self, u: f32, v: f32, lens: Vec2, time: f32) -> Ray {
        // The view at the sample's time.
        let c = match &self.motion {
            None => self.view,
            Some(knots) => view_at(knots, time),
        };
        let x = (2.0 * u - 1.0) * c.half_h * self.aspect;
        let y = (1.0 - 2.0 * v) * c.half_h;
        // The pinhole ray: origin and a direction of unit depth along `forward`.
        let (origin, d) = match self.projection {
            Projection::Perspective { .. } => (c.position, c.forward + c.right * x + c.up * y),
            Projection::Orthographic { .. } => (c.position + c.right * x + c.up * y, c.forward),
        };
        if self.lens.radius == 0.0 {
            return Ray::new(origin, d.normalize());
        }
        // Through the lens: from a point of the disk toward where the pinhole ray
        // meets the plane of focus (depth `focus`, since `d` has unit depth).
        let focus = self.lens.focus_distance.unwrap_or(c.look_distance);
        let focus_point = origin + d * focus;
        let p = concentric_disk(lens) * self.lens.radius;
        let from = origin + c.right * p.x + c.up * p.y;
        Ray::new(from, (focus_point - from).normalize())
    }

    /// The viewing direction (at the frame's own time).
    pub fn forward(&self) -> Vec3 {
        self.view.forward
    }
}

/// Shirley and Chiu's concentric map of the unit square onto the unit disk (area
/// preserving, so uniform samples stay uniform), as pbrt-v4's
/// `SampleUniformDiskConcentric`.
fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, std::f32::consts::FRAC_PI_4 * (o.y / o.x))
    } else {
        (
            o.y,
            std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (o.x / o.y),
        )
    };
    r * Vec2::new(theta.cos(), theta.sin())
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
    fn perspective(position: Vec3) -> Camera {
        Camera::new(
            position,
            position + Vec3::new(0.0, 4.0, 0.0),
            Vec3::Z,
            Projection::Perspective {
                fov_y: 40f32.to_radians(),
            },
            1.5,
        )
        .unwrap()
    }

    /// Lens samples over a grid of the unit square.
    fn lens_grid() -> impl Iterator<Item = Vec2> {
        (0..16).flat_map(|i| (0..16).map(move |j| Vec2::new(i as f32 + 0.5, j as f32 + 0.5) / 16.0))
    }

    #[test]
    fn a_pinhole_still_camera_ignores_lens_and_time_samples() {
        let cam = perspective(Vec3::ZERO);
        assert!(cam.is_pinhole());
        for (u, v) in [(0.1, 0.7), (0.5, 0.5), (0.93, 0.02)] {
            for lens in lens_grid().step_by(37) {
                assert_eq!(cam.ray_at(u, v, lens, 0.3), cam.ray(u, v));
            }
        }
    }

    /// Every ray of a film point leaves the lens disk (radius `aperture`, in the plane
    /// through the eye perpendicular to the view) and meets the pinhole ray on the plane
    /// of focus; the lens samples fill the disk out to its rim.
    #[test]
    fn lens_rays_leave_the_disk_and_meet_on_the_plane_of_focus() {
        for projection in [
            Projection::Perspective { fov_y: 0.7 },
            Projection::Orthographic { height: 2.0 },
        ] {
            let (eye, at) = (Vec3::new(1.0, -2.0, 0.5), Vec3::new(1.0, 3.0, 0.5));
            let lens = ThinLens::new(0.25, Some(3.0)).unwrap();
            let cam = Camera::new(eye, at, Vec3::Z, projection, 1.0)
                .unwrap()
                .with_lens(lens);
            assert!(!cam.is_pinhole() && cam.focus_distance() == 3.0);
            // The default focus is the look-at point's distance.
            let default = cam.with_lens(ThinLens::new(0.25, None).unwrap());
            assert!((default.focus_distance() - 5.0).abs() < 1e-6);
            for (u, v) in [(0.2, 0.8), (0.5, 0.5), (0.9, 0.1)] {
                let pin = cam.ray(u, v);
                // The pinhole ray at depth 3 along the view (y here).
                let target = pin.o + pin.d * ((3.0 - (pin.o.y - eye.y)) / pin.d.y);
                let mut rim = 0.0f32;
                for s in lens_grid() {
                    let r = cam.ray_at(u, v, s, 0.5);
                    let off = r.o - pin.o;
                    assert!(off.y.abs() < 1e-5 && off.length() <= 0.25 + 1e-5, "{off}");
                    rim = rim.max(off.length());
                    let t = (target.y - r.o.y) / r.d.y;
                    assert!((r.o + r.d * t - target).length() < 1e-4, "{u} {v} {s}");
                    assert!((r.d.length() - 1.0).abs() < 1e-5);
                }
                assert!(rim > 0.25 * 0.9, "lens samples reach {rim} of 0.25");
            }
        }
    }

    #[test]
    fn lens_parameters_are_checked() {
        assert_eq!(
            ThinLens::new(-0.1, None).unwrap_err(),
            CameraError::Aperture(-0.1)
        );
        assert!(ThinLens::new(f32::NAN, None).is_err());
        assert_eq!(
            ThinLens::new(0.1, Some(0.0)).unwrap_err(),
            CameraError::FocusDistance(0.0)
        );
        assert!(ThinLens::new(0.1, Some(f32::INFINITY)).is_err());
        assert_eq!(ThinLens::new(0.0, None).unwrap(), ThinLens::PINHOLE);
    }

    /// The camera over part of its shutter follows that part of its path, with the
    /// shutter times to match.
    #[test]
    fn part_of_the_shutter_follows_that_part_of_the_path() {
        let poses: Vec<Camera> = (0..5)
            .map(|k| perspective(Vec3::new(k as f32 * 0.25, 0.0, 0.0)))
            .collect();
        let cam = perspective(Vec3::new(0.5, 0.0, 0.0))
            .with_motion(&poses)
            .with_shutter(-0.5, 0.5);
        let part = cam.during(0.25, 0.5);
        assert_eq!(part.shutter(), [-0.25, 0.0]);
        for t in [0.0, 0.3, 1.0] {
            let r = part.ray_at(0.3, 0.6, Vec2::splat(0.5), t);
            let want = cam.ray_at(0.3, 0.6, Vec2::splat(0.5), 0.25 + 0.25 * t);
            assert!((r.o - want.o).length() < 1e-6, "time {t}: {}", r.o);
        }
        // A still camera stays still; only its shutter is cut.
        let still = perspective(Vec3::ZERO)
            .with_shutter(0.0, 2.0)
            .during(0.5, 1.0);
        assert!(!still.moves() && still.shutter() == [1.0, 2.0]);
        // An instant of the shutter: the camera still, where the path is then.
        let instant = cam.during(0.75, 0.75);
        let want = cam.ray_at(0.3, 0.6, Vec2::splat(0.5), 0.75);
        assert!(!instant.moves() && (instant.ray(0.3, 0.6).o - want.o).length() < 1e-6);
    }

    /// A camera moving along a line is at the open pose at time 0, the close pose at 1
    /// and in between at the interpolated one; still poses leave it still.
    #[test]
    fn a_moving_camera_follows_its_poses_over_the_shutter() {
        let still = perspective(Vec3::ZERO).with_motion(&[perspective(Vec3::ZERO); 3]);
        assert!(!still.moves() && still.is_pinhole());
        let poses: Vec<Camera> = (0..5)
            .map(|k| perspective(Vec3::new(k as f32 * 0.25, 0.0, 0.0)))
            .collect();
        let cam = perspective(Vec3::new(0.5, 0.0, 0.0)).with_motion(&poses);
        assert!(cam.moves() && !cam.is_pinhole());
        for t in [0.0, 0.1, 0.5, 0.77, 1.0] {
            let r = cam.ray_at(0.3, 0.6, Vec2::splat(0.5), t);
            let want = perspective(Vec3::new(t, 0.0, 0.0)).ray(0.3, 0.6);
            assert!((r.o - want.o).length() < 1e-6, "time {t}: {}", r.o);
            assert!((r.d - want.d).length() < 1e-6, "time {t}: {}", r.d);
        }
        // Turning poses: the frame stays orthonormal between them.
        let turn = |a: f32| {
            Camera::new(
                Vec3::ZERO,
                Vec3::new(a.sin(), a.cos(), 0.0),
                Vec3::Z,
                cam.projection,
                1.0,
            )
            .unwrap()
        };
        let cam = turn(0.0).with_motion(&[turn(0.0), turn(0.4)]);
        let mid = cam.ray_at(0.5, 0.5, Vec2::ZERO, 0.5).d;
        assert!((mid - turn(0.2).ray(0.5, 0.5).d).length() < 1e-6, "{mid}");
    }
}
