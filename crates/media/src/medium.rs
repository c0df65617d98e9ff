//! Participating media (paper §2): extinction sigma_t = kappa * rho(x), scattering
//! sigma_s = albedo * sigma_t, a phase function, and emission j_e = sigma_a Le with
//! sigma_a = (1 - albedo) sigma_t (media that absorb and emit: flames).
//!
//! Scene file:
//! ```toml
//! [[medium]]
//! kappa = 64.0                      # extinction per unit density, inverse scene units
//! albedo = 0.9                      # or [r, g, b]
//! phase = { type = "hg", g = 0.85 }
//! density = { type = "npy", file = "cloud.npy" }
//! ```

use glam::{Affine3A, Vec3};
use std::sync::Arc;
use voltrace_core::blackbody::BlackbodyTable;
use voltrace_core::{Bounds3, DensityGrid, PhaseFunction, Ray, Rgb};

use crate::region::{Intervals, Region};
use crate::{AlbedoGrid, AnalyticMedium};

/// Invalid medium parameters.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MediumError {
    /// `kappa` is negative or not finite.
    #[error("kappa = {0}: extinction per unit density must be finite and >= 0")]
    Kappa(f32),
    /// An albedo channel outside [0, 1].
    #[error("albedo {0:?}: each channel must lie in [0, 1]")]
    Albedo(Rgb),
    /// Blackbody scale negative or not finite.
    #[error("blackbody_scale = {0}: must be finite and >= 0")]
    BlackbodyScale(f32),
    /// Emission negative or not finite.
    #[error("emission {0:?}: must be finite and >= 0")]
    Emission(Rgb),
    /// An extinction or emitted radiance so large that the film's sums would overflow.
    #[error(
        "{what} reaches {value:e}: above {MAX_STRENGTH:e}, beyond which a pixel's sums overflow"
    )]
    TooStrong {
        /// What: "kappa x the density's maximum", "emission x the emission grid's maximum", ...
        what: &'static str,
        /// Its value (infinite where the product overflows f32).
        value: f32,
    },
    /// A per-voxel albedo above 1.
    #[error("the albedo grid reaches {0}: albedo values must lie in [0, 1]")]
    AlbedoGrid(f32),
    /// The channels of an RGB albedo grid differ in resolution or box.
    #[error(
        "an RGB albedo grid's channels must share their resolution and box: red {:?} over {:?} to {:?}, another {:?} over {:?} to {:?}",
        red.0, red.1.min.to_array(), red.1.max.to_array(), other.0, other.1.min.to_array(), other.1.max.to_array()
    )]
    AlbedoChannels {
        /// The red channel's resolution and box.
        red: ([usize; 3], Bounds3),
        /// The channel that differs: its resolution and box.
        other: ([usize; 3], Bounds3),
    },
    /// The transform cannot be inverted.
    #[error("the medium transform is singular (zero scale?)")]
    SingularTransform,
    /// A velocity that is not finite.
    #[error("velocity {0:?}: must be finite (scene units per frame)")]
    Velocity(Vec3),
    /// An analytic medium's box is empty or not finite.
    #[error("bounds min {0:?}, max {1:?}: the box must be finite with max > min on every axis")]
    Bounds(Vec3, Vec3),
    /// A height fog scale height that is not positive.
    #[error("scale_height = {0}: must be finite and > 0")]
    ScaleHeight(f32),
    /// A height fog box spanning too many scale heights.
    #[error("the fog box spans {scale_heights:.1} scale heights from its base (limit {limit}): sigma_t would overflow; raise scale_height or move base")]
    FogRange {
        /// |z - base| / H at the farthest box face.
        scale_heights: f32,
        /// The limit.
        limit: f32,
    },
    /// A region's shape is not valid (not closed, degenerate, not finite).
    #[error("the medium's region: {0}")]
    Region(String),
}

/// The largest extinction (per unit length) or emitted radiance a medium may have:
/// beyond it the squares and sums of a pixel's samples leave f32's range.
pub const MAX_STRENGTH: f32 = 1e15;

/// `value` if finite and at most [`MAX_STRENGTH`], else [`MediumError::TooStrong`].
fn within_strength(what: &'static str, value: f32) -> Result<f32, MediumError> {
    if value.is_finite() && value <= MAX_STRENGTH {
        Ok(value)
    } else {
        Err(MediumError::TooStrong { what, value })
    }
}

/// Blackbody emission from a temperature grid.
#[derive(Clone, Debug)]
pub struct Temperature {
    /// Temperature in kelvin (medium space, same box as the density).
    pub grid: DensityGrid,
    /// sRGB of Planck's law against the CIE matching functions, by temperature.
    pub table: BlackbodyTable,
    /// Radiance per W / (sr m^2) of blackbody radiance.
    pub scale: f32,
}

/// The closed set of media. Deliberately exhaustive: a new variant is a compiler-guided
/// edit of every integrator.
#[derive(Clone, Debug)]
// A scene holds a handful of media, read in the hottest loops: no boxing indirection.
#[allow(clippy::large_enum_variant)]
pub enum Medium {
    /// A density grid scaled by kappa.
    Grid(GridMedium),
    /// Extinction by a closed form (homogeneous or height fog), exact transmittance.
    Analytic(AnalyticMedium),
}

impl Medium {
    /// Extinction at a world point.
    #[inline]
    pub fn sigma_t(&self, p: Vec3) -> f32 {
        match self {
            Medium::Grid(m) => m.sigma_t(p),
            Medium::Analytic(m) => m.sigma_t(p),
        }
    }

    /// Extinction at a world point known to lie in the medium's region (its box test
    /// kept, its region's shape test left out).
    #[inline]
    pub fn sigma_t_inside(&self, p: Vec3) -> f32 {
        match self {
            Medium::Grid(m) => m.kappa * m.density.sample(m.to_medium(p)),
            Medium::Analytic(m) => m.sigma_t_in_box(p),
        }
    }

    /// World-space bounding box.
    pub fn world_bounds(&self) -> Bounds3 {
        match self {
            Medium::Grid(m) => m.world_bounds(),
            Medium::Analytic(m) => m.bounds,
        }
    }

    /// Where a world ray is inside the medium's box, clipped to `[t_min, t_max]`.
    #[inline]
    pub fn interval(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        match self {
            Medium::Grid(m) => m.interval(ray, t_min, t_max),
            Medium::Analytic(m) => m.interval(ray, t_min, t_max),
        }
    }

    /// Where a world ray is in the medium (its box, and its region), clipped to
    /// `[t_min, t_max]`, into `out` (cleared).
    #[inline]
    pub fn intervals(&self, ray: &Ray, t_min: f32, t_max: f32, out: &mut Intervals) {
        match self {
            Medium::Grid(m) => m.intervals(ray, t_min, t_max, out),
            Medium::Analytic(m) => m.intervals(ray, t_min, t_max, out),
        }
    }

    /// Where in its box the medium exists; `None`: the whole box.
    #[inline]
    pub fn region(&self) -> Option<&Region> {
        match self {
            Medium::Grid(m) => m.region(),
            Medium::Analytic(m) => m.region(),
        }
    }

    /// The phase function.
    #[inline]
    pub fn phase(&self) -> &PhaseFunction {
        match self {
            Medium::Grid(m) => &m.phase,
            Medium::Analytic(m) => &m.phase,
        }
    }

    /// The single-scattering albedo at a world point.
    #[inline]
    pub fn albedo_at(&self, p: Vec3) -> Rgb {
        match self {
            Medium::Grid(m) => m.albedo_at(m.to_medium(p)),
            Medium::Analytic(m) => m.albedo,
        }
    }

    /// Whether the medium emits.
    #[inline]
    pub fn emits(&self) -> bool {
        match self {
            Medium::Grid(m) => m.emits(),
            Medium::Analytic(m) => m.emission != Vec3::ZERO,
        }
    }

    /// The emitted radiance Le at a world point.
    #[inline]
    pub fn le_at(&self, p: Vec3) -> Rgb {
        match self {
            Medium::Grid(m) => m.le_at(m.to_medium(p)),
            Medium::Analytic(m) => m.emission,
        }
    }

    /// How far the medium moves per frame (analytic media stand still).
    pub fn velocity(&self) -> Vec3 {
        match self {
            Medium::Grid(m) => m.velocity(),
            Medium::Analytic(_) => Vec3::ZERO,
        }
    }

    /// The medium where it is at time `time` (frames; see [`GridMedium::at_time`]).
    pub fn at_time(self, time: f32) -> Self {
        match self {
            Medium::Grid(m) => Medium::Grid(m.at_time(time)),
            analytic => analytic,
        }
    }

    /// The grid medium, if this is one.
    #[inline]
    pub fn as_grid(&self) -> Option<&GridMedium> {
        match self {
            Medium::Grid(m) => Some(m),
            Medium::Analytic(_) => None,
        }
    }

    /// The analytic medium, if this is one.
    #[inline]
    pub fn as_analytic(&self) -> Option<&AnalyticMedium> {
        match self {
            Medium::Grid(_) => None,
            Medium::Analytic(m) => Some(m),
        }
    }
}

/// A heterogeneous medium defined by a density grid.
#[derive(Clone, Debug)]
pub struct GridMedium {
    /// The density field rho (dimensionless), in medium space; shared, so that media
    /// that differ only in their coefficients (a scaled copy, a frame's) share it.
    pub density: Arc<DensityGrid>,
    /// Extinction per unit density (inverse scene units).
    pub kappa: f32,
    /// Single-scattering albedo per RGB channel, in [0, 1].
    pub albedo: Rgb,
    /// Optional per-voxel albedo factor in [0, 1] (same box), one channel or three
    /// (RGB), multiplying `albedo`.
    pub albedo_grid: Option<AlbedoGrid>,
    /// Emitted radiance Le, RGB: the medium emits j_e = sigma_a Le per unit length
    /// (Kirchhoff: a thick, purely absorbing medium glows at Le). Zero by default.
    pub emission: Rgb,
    /// Optional per-voxel factor (>= 0, same box) multiplying `emission`.
    pub emission_grid: Option<DensityGrid>,
    /// Optional blackbody emission: a temperature grid (kelvin), replacing `emission`.
    pub temperature: Option<Temperature>,
    /// The phase function.
    pub phase: PhaseFunction,
    world_from_medium: Affine3A,
    medium_from_world: Affine3A,
    is_identity: bool,
    world_bounds: Bounds3,
    /// How far the medium moves per frame (scene units), for motion blur and animation.
    velocity: Vec3,
    /// The time (frames) the medium is shown at: it sits at `placement` moved by
    /// `velocity * time`.
    time: f32,
    /// `world_from_medium` at time 0.
    placement: Affine3A,
    /// Where in its box the medium exists (world space); `None`: the whole box.
    region: Option<Arc<Region>>,
}

impl GridMedium {
    /// A grid medium, validated. `world_from_medium` places the grid's box in the world
    /// (identity if `None`).
    pub fn new(
        density: DensityGrid,
        kappa: f32,
        albedo: Rgb,
        phase: PhaseFunction,
        world_from_medium: Option<Affine3A>,
    ) -> Result<Self, MediumError> {
        if !(kappa.is_finite() && kappa >= 0.0) {
            return Err(MediumError::Kappa(kappa));
        }
        if !(albedo.cmpge(Vec3::ZERO).all() && albedo.cmple(Vec3::ONE).all()) {
            return Err(MediumError::Albedo(albedo));
        }
        within_strength("kappa x the density's maximum", kappa * density.max_value())?;
        let world_from_medium = world_from_medium.unwrap_or(Affine3A::IDENTITY);
        let det = world_from_medium.matrix3.determinant();
        if !(det.is_finite() && det.abs() > 1e-12) {
            return Err(MediumError::SingularTransform);
        }
        let medium_from_world = world_from_medium.inverse();
        let is_identity = world_from_medium == Affine3A::IDENTITY;
        let world_bounds = density.bounds().transformed(&world_from_medium);
        Ok(Self {
            density: Arc::new(density),
            kappa,
            albedo,
            albedo_grid: None,
            emission: Vec3::ZERO,
            emission_grid: None,
            temperature: None,
            phase,
            world_from_medium,
            medium_from_world,
            is_identity,
            world_bounds,
            velocity: Vec3::ZERO,
            time: 0.0,
            placement: world_from_medium,
            region: None,
        })
    }

    /// The medium only in `region` of its box. A moving medium takes none (its region
    /// would have to move with it).
    pub fn with_region(mut self, region: Region) -> Result<Self, MediumError> {
        if self.velocity != Vec3::ZERO {
            return Err(MediumError::Region(
                "a moving medium (velocity) cannot be bounded by a shape".into(),
            ));
        }
        self.region = Some(Arc::new(region));
        Ok(self)
    }

    /// Where in its box the medium exists; `None`: the whole box.
    pub fn region(&self) -> Option<&Region> {
        self.region.as_deref()
    }

    /// The medium moving at `velocity` scene units per frame, rigidly, through where it
    /// is now: [`GridMedium::at_time`] places it at another time, and a shutter blurs
    /// it (zero: it stands still where it is).
    pub fn with_velocity(mut self, velocity: Vec3) -> Result<Self, MediumError> {
        if self.region.is_some() && velocity != Vec3::ZERO {
            return Err(MediumError::Region(
                "a medium bounded by a shape cannot move (velocity)".into(),
            ));
        }
        if !velocity.is_finite() {
            return Err(MediumError::Velocity(velocity));
        }
        self.velocity = velocity;
        self.placement = Affine3A::from_translation(-velocity * self.time) * self.world_from_medium;
        Ok(self)
    }

    /// How far the medium moves per frame (scene units; zero: it stands still).
    pub fn velocity(&self) -> Vec3 {
        self.velocity
    }

    /// The time (frames) the medium is shown at.
    pub fn time(&self) -> f32 {
        self.time
    }

    /// The medium where it is at time `time` (frames): its placement moved by
    /// `velocity * time`.
    pub fn at_time(mut self, time: f32) -> Self {
        self.time = time;
        self.world_from_medium = Affine3A::from_translation(self.velocity * time) * self.placement;
        self.medium_from_world = self.world_from_medium.inverse();
        self.is_identity = self.world_from_medium == Affine3A::IDENTITY;
        self.world_bounds = self.density.bounds().transformed(&self.world_from_medium);
        self
    }

    /// Adds a per-voxel albedo factor (values in [0, 1], sampled trilinearly over the
    /// same box as the density): one channel for all three, or three (RGB) each its own.
    pub fn with_albedo_grid(mut self, grid: AlbedoGrid) -> Result<Self, MediumError> {
        if grid.max_value() > 1.0 {
            return Err(MediumError::AlbedoGrid(grid.max_value()));
        }
        self.albedo_grid = Some(grid);
        Ok(self)
    }

    /// The albedo at a medium-space point.
    #[inline]
    pub fn albedo_at(&self, p_medium: Vec3) -> Rgb {
        match &self.albedo_grid {
            None => self.albedo,
            Some(g) => self.albedo * g.sample(p_medium),
        }
    }

    /// Sets the emitted radiance Le and an optional per-voxel factor for it.
    pub fn with_emission(
        mut self,
        le: Rgb,
        grid: Option<DensityGrid>,
    ) -> Result<Self, MediumError> {
        if !(le.is_finite() && le.cmpge(Vec3::ZERO).all()) {
            return Err(MediumError::Emission(le));
        }
        let peak = grid.as_ref().map_or(1.0, DensityGrid::max_value);
        within_strength(
            "emission x the emission grid's maximum",
            le.max_element() * peak,
        )?;
        self.emission = le;
        self.emission_grid = grid;
        Ok(self)
    }

    /// Makes the medium a blackbody emitter: Le = `scale` * sRGB(Planck(T)) with T from
    /// `grid` (kelvin, same box).
    pub fn with_temperature(mut self, grid: DensityGrid, scale: f32) -> Result<Self, MediumError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(MediumError::BlackbodyScale(scale));
        }
        let t_max = grid.max_value().max(1.0) * 1.001;
        within_strength(
            "blackbody_scale x the radiance at the temperature grid's maximum",
            scale * voltrace_core::blackbody::blackbody_rgb(t_max as f64).max_element(),
        )?;
        let table = BlackbodyTable::new(t_max, 4096);
        self.temperature = Some(Temperature { grid, table, scale });
        Ok(self)
    }

    /// Whether the medium emits at all.
    #[inline]
    pub fn emits(&self) -> bool {
        self.emission != Vec3::ZERO || self.temperature.is_some()
    }

    /// The emitted radiance Le at a medium-space point.
    #[inline]
    pub fn le_at(&self, p_medium: Vec3) -> Rgb {
        if let Some(t) = &self.temperature {
            return t.scale * t.table.rgb(t.grid.sample(p_medium));
        }
        match &self.emission_grid {
            None => self.emission,
            Some(g) => self.emission * g.sample(p_medium),
        }
    }

    /// Maps world points to medium space.
    pub fn medium_from_world(&self) -> &Affine3A {
        &self.medium_from_world
    }

    /// Maps medium points to the world.
    pub fn world_from_medium(&self) -> &Affine3A {
        &self.world_from_medium
    }

    /// A world point in medium space.
    #[inline]
    pub fn to_medium(&self, p: Vec3) -> Vec3 {
        if self.is_identity {
            p
        } else {
            self.medium_from_world.transform_point3(p)
        }
    }

    /// A world ray in medium space, its parameter `t` still world distance.
    #[inline]
    pub fn to_medium_ray(&self, ray: &Ray) -> Ray {
        if self.is_identity {
            *ray
        } else {
            ray.transformed(&self.medium_from_world)
        }
    }

    /// Extinction sigma_t at a world point (inverse scene units).
    #[inline]
    pub fn sigma_t(&self, p: Vec3) -> f32 {
        if self.region.as_ref().is_some_and(|r| !r.contains(p)) {
            return 0.0;
        }
        self.kappa * self.density.sample(self.to_medium(p))
    }

    /// World-space bounding box of the grid's box.
    pub fn world_bounds(&self) -> Bounds3 {
        self.world_bounds
    }

    /// Where a world ray is inside the grid's box, clipped to `[t_min, t_max]`.
    #[inline]
    pub fn interval(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32)> {
        self.density
            .bounds()
            .intersect(&self.to_medium_ray(ray), t_min, t_max)
    }

    /// Where a world ray is in the medium (its box, and its region), clipped to
    /// `[t_min, t_max]`, into `out` (cleared).
    #[inline]
    pub fn intervals(&self, ray: &Ray, t_min: f32, t_max: f32, out: &mut Intervals) {
        crate::region::clip(self.region(), ray, self.interval(ray, t_min, t_max), out);
    }

    /// The world length of the grid's shortest voxel edge, axes of fewer than
    /// `min_cells` voxels counted as `min_cells`: the natural unit of steps.
    pub fn voxel_length(&self, min_cells: usize) -> f32 {
        let dims = self.density.dims();
        let ext = self.density.bounds().extent();
        let v = Vec3::new(
            ext.x / dims[0].max(min_cells) as f32,
            ext.y / dims[1].max(min_cells) as f32,
            ext.z / dims[2].max(min_cells) as f32,
        );
        let m = &self.world_from_medium.matrix3;
        (m.x_axis * v.x)
            .length()
            .min((m.y_axis * v.y).length())
            .min((m.z_axis * v.z).length())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrace_core::DenseGrid;

    fn unit() -> Bounds3 {
        Bounds3::new(Vec3::ZERO, Vec3::ONE)
    }

    fn medium() -> GridMedium {
        let d = DenseGrid::constant(1.0, unit()).unwrap();
        GridMedium::new(
            d.into(),
            2.0,
            Vec3::new(1.0, 0.8, 0.5),
            PhaseFunction::Isotropic,
            None,
        )
        .unwrap()
    }

    fn ramp(f: fn(Vec3) -> f32) -> DensityGrid {
        DenseGrid::from_fn([8, 6, 4], unit(), f).unwrap().into()
    }

    #[test]
    fn an_rgb_albedo_grid_multiplies_each_channel_of_the_albedo() {
        let (r, g, b) = (
            ramp(|p| 0.9 * p.x),
            ramp(|p| 1.0 - 0.5 * p.y),
            ramp(|_| 0.25),
        );
        let grid = AlbedoGrid::rgb([r.clone(), g.clone(), b.clone()]).unwrap();
        let m = medium().with_albedo_grid(grid).unwrap();
        let world = Medium::Grid(m.clone());
        for p in [Vec3::new(0.3, 0.6, 0.5), Vec3::new(0.9, 0.1, 0.2)] {
            let want = Vec3::new(r.sample(p), 0.8 * g.sample(p), 0.5 * b.sample(p));
            assert_eq!(m.albedo_at(p), want, "{p}");
            assert_eq!(world.albedo_at(p), want, "{p}");
        }
        // A grey grid: the same factor in every channel.
        let m = medium().with_albedo_grid(r.clone().into()).unwrap();
        let p = Vec3::new(0.3, 0.6, 0.5);
        assert_eq!(m.albedo_at(p), Vec3::new(1.0, 0.8, 0.5) * r.sample(p));
    }

    #[test]
    fn an_albedo_grid_above_one_in_any_channel_is_an_error() {
        let (ok, over) = (ramp(|_| 0.5), ramp(|p| 0.5 + p.z));
        let grid = AlbedoGrid::rgb([ok.clone(), ok, over]).unwrap();
        let e = medium().with_albedo_grid(grid).unwrap_err();
        assert!(matches!(e, MediumError::AlbedoGrid(v) if v > 1.0), "{e}");
    }
}
