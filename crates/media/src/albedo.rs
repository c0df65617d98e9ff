//! A grid medium's per-voxel albedo factor: one channel (grey, the same factor for R,
//! G and B) or three (RGB), each a [`DensityGrid`] sampled trilinearly over the same
//! box. Mitsuba's 3-channel `gridvolume` albedo is the RGB case: trilinear per channel.

use glam::Vec3;
use voltrace_core::grid::SparseGrid;
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, Rgb};

use crate::MediumError;

/// A per-voxel albedo factor in [0, 1]: what [`GridMedium::albedo_at`] multiplies the
/// medium's albedo by.
///
/// [`GridMedium::albedo_at`]: crate::GridMedium::albedo_at
#[derive(Clone, Debug)]
// The grey grid stays inline, read without an indirection as before; the RGB one is
// boxed so that a medium does not carry three grids' worth of header inline.
#[allow(clippy::large_enum_variant)]
pub enum AlbedoGrid {
    /// One factor for every channel.
    Grey(DensityGrid),
    /// One grid per channel, red, green, blue, all of the same box and resolution
    /// (three times the memory of a grey grid).
    Rgb(Box<[DensityGrid; 3]>),
}

impl AlbedoGrid {
    /// An RGB albedo grid of the channels `[r, g, b]`; channels of different boxes or
    /// resolutions are a [`MediumError::AlbedoChannels`].
    pub fn rgb(channels: [DensityGrid; 3]) -> Result<Self, MediumError> {
        let [r, g, b] = &channels;
        for c in [g, b] {
            if c.bounds() != r.bounds() || c.dims() != r.dims() {
                return Err(MediumError::AlbedoChannels {
                    red: (r.dims(), r.bounds()),
                    other: (c.dims(), c.bounds()),
                });
            }
        }
        Ok(AlbedoGrid::Rgb(Box::new(channels)))
    }

    /// The factor per channel at a medium-space point: trilinear (per channel), zero
    /// outside the box.
    #[inline]
    pub fn sample(&self, p: Vec3) -> Rgb {
        match self {
            AlbedoGrid::Grey(g) => Vec3::splat(g.sample(p)),
            AlbedoGrid::Rgb(c) => {
                // The channels share their lattice: locate the point once.
                let (scale, offset) = c[0].lattice_from_medium();
                let u = p * scale + offset;
                Vec3::new(
                    c[0].sample_lattice(u),
                    c[1].sample_lattice(u),
                    c[2].sample_lattice(u),
                )
            }
        }
    }

    /// 1 (grey) or 3 (RGB).
    pub fn channels(&self) -> usize {
        match self {
            AlbedoGrid::Grey(_) => 1,
            AlbedoGrid::Rgb(_) => 3,
        }
    }

    /// The grid of channel `c` (0 red, 1 green, 2 blue; a grey grid's for each).
    pub fn channel(&self, c: usize) -> &DensityGrid {
        match self {
            AlbedoGrid::Grey(g) => g,
            AlbedoGrid::Rgb(ch) => &ch[c],
        }
    }

    /// The largest factor in any channel.
    pub fn max_value(&self) -> f32 {
        match self {
            AlbedoGrid::Grey(g) => g.max_value(),
            AlbedoGrid::Rgb(c) => c.iter().map(DensityGrid::max_value).fold(0.0, f32::max),
        }
    }

    /// The box the grid fills (medium space).
    pub fn bounds(&self) -> Bounds3 {
        self.channel(0).bounds()
    }

    /// Lattice resolution `[nx, ny, nz]`.
    pub fn dims(&self) -> [usize; 3] {
        self.channel(0).dims()
    }

    /// `"dense"` or `"sparse"`.
    pub fn layout(&self) -> &'static str {
        self.channel(0).layout()
    }

    /// Bytes the grid holds, all channels.
    pub fn memory_bytes(&self) -> usize {
        match self {
            AlbedoGrid::Grey(g) => g.memory_bytes(),
            AlbedoGrid::Rgb(c) => c.iter().map(DensityGrid::memory_bytes).sum(),
        }
    }
}

impl From<DensityGrid> for AlbedoGrid {
    fn from(g: DensityGrid) -> Self {
        AlbedoGrid::Grey(g)
    }
}

impl From<DenseGrid> for AlbedoGrid {
    fn from(g: DenseGrid) -> Self {
        AlbedoGrid::Grey(g.into())
    }
}

impl From<SparseGrid> for AlbedoGrid {
    fn from(g: SparseGrid) -> Self {
        AlbedoGrid::Grey(g.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Bounds3 {
        Bounds3::new(Vec3::ZERO, Vec3::ONE)
    }

    /// Three channels of different ramps: each is sampled from its own grid,
    /// trilinearly, exactly as that channel alone would be.
    #[test]
    fn each_channel_is_its_own_trilinear_grid() {
        let ramp = |f: fn(Vec3) -> f32| {
            DensityGrid::from(DenseGrid::from_fn([6, 5, 4], unit(), f).unwrap())
        };
        let (r, g, b) = (
            ramp(|p| 0.1 + 0.8 * p.x),
            ramp(|p| 0.9 - 0.7 * p.y),
            ramp(|p| 0.2 + 0.3 * p.z * p.x),
        );
        let grid = AlbedoGrid::rgb([r.clone(), g.clone(), b.clone()]).unwrap();
        assert_eq!(
            (grid.channels(), grid.dims(), grid.bounds()),
            (3, [6, 5, 4], unit())
        );
        for k in 0..200 {
            let t = k as f32 / 200.0;
            let p = Vec3::new(t, (t * 7.3).fract(), (t * 3.1).fract());
            assert_eq!(
                grid.sample(p),
                Vec3::new(r.sample(p), g.sample(p), b.sample(p)),
                "{p}"
            );
        }
        // Between voxel centres: linear per channel (x = 0.5 is halfway between the
        // centres at 5/12 and 7/12).
        let p = Vec3::new(0.5, 0.5, 0.5);
        // Trilinear interpolation reproduces the bilinear x z of the blue channel.
        let want = Vec3::new(0.1 + 0.8 * 0.5, 0.9 - 0.7 * 0.5, 0.2 + 0.3 * 0.25);
        assert!((grid.sample(p) - want).abs().max_element() < 1e-6);
        // Zero outside the box, as a density grid.
        assert_eq!(grid.sample(Vec3::splat(1.5)), Vec3::ZERO);
        assert_eq!(grid.max_value(), r.max_value().max(g.max_value()));
        assert_eq!(grid.memory_bytes(), 3 * r.memory_bytes());
    }

    #[test]
    fn a_grey_grid_gives_every_channel_its_value() {
        let g = DenseGrid::from_fn([4, 4, 4], unit(), |p| 0.25 + 0.5 * p.x).unwrap();
        let one: DensityGrid = g.clone().into();
        let grid = AlbedoGrid::from(g);
        assert_eq!(grid.channels(), 1);
        let p = Vec3::new(0.3, 0.6, 0.2);
        assert_eq!(grid.sample(p), Vec3::splat(one.sample(p)));
    }

    #[test]
    fn channels_of_another_box_or_resolution_are_errors() {
        let c = |dims, max| -> DensityGrid {
            DenseGrid::new(
                dims,
                vec![0.5; dims.iter().product()],
                Bounds3::new(Vec3::ZERO, max),
            )
            .unwrap()
            .into()
        };
        let e = AlbedoGrid::rgb([
            c([2, 2, 2], Vec3::ONE),
            c([2, 2, 2], Vec3::ONE),
            c([2, 2, 3], Vec3::ONE),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("[2, 2, 3]"), "{e}");
        assert!(AlbedoGrid::rgb([
            c([2, 2, 2], Vec3::ONE),
            c([2, 2, 2], Vec3::splat(2.0)),
            c([2, 2, 2], Vec3::ONE)
        ])
        .is_err());
    }
}
