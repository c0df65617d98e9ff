//! `type = "vdb"` densities: a float grid of an OpenVDB file over its active voxels,
//! placed by the file's transform, stored dense or as bricks on the file's leaves.

use super::density::{Fill, GridSource};
use crate::checks::vec3;
use crate::desc::Layout;
use crate::error::{SceneError, Source};
use glam::{Affine3A, DAffine3, DMat3, DVec3};
use rayon::prelude::*;
use std::path::Path;
use voltrace_core::grid::{check_dims, try_zeroed, SparseGrid, SparseGridBuilder};
use voltrace_core::{Bounds3, DenseGrid, DensityGrid, GridError};
use voltrace_vdb::{GridTopology, IndexBounds, Leaf, LeafDecoder, VdbError, VdbFile, LEAF_VOXELS};

/// An OpenVDB grid's voxels and placement, which its side grids must share.
#[derive(Clone, Debug)]
pub(crate) struct VdbPlacement {
    /// The voxels the grid holds: the active box grown by one voxel of background.
    voxels: IndexBounds,
    /// Index to medium space (the file's "world").
    world_from_index: DAffine3,
    /// `"file" grid "name"`, for messages.
    name: String,
}

/// The box of index `voxels` and the map from it to medium space, for an OpenVDB
/// grid with transform `world_from_index`. Voxel centres must land where the file
/// puts them. When the map's axes are orthogonal (every map but a sheared affine),
/// the box is scaled by the voxel size and only a rotation (or a reflection) is left
/// over, or nothing at all for scale-translate maps, whose box is then directly in
/// medium space (integrators that refuse scaling transforms, such as `p1`, accept
/// those). A sheared map stays whole, with the box in index space.
fn vdb_box(voxels: &IndexBounds, world_from_index: &DAffine3) -> (Bounds3, Option<Affine3A>) {
    let lo = DVec3::from(voxels.min.map(|v| v as f64)) - 0.5;
    let hi = DVec3::from(voxels.max.map(|v| v as f64)) + 0.5;
    let m = &world_from_index.matrix3;
    let cols = [m.x_axis, m.y_axis, m.z_axis];
    let s = cols.map(|c| c.length());
    let orthogonal =
        (0..3).all(|i| (0..3).all(|j| i == j || cols[i].dot(cols[j]).abs() <= 1e-9 * s[i] * s[j]));
    let f32_affine = |m: DMat3, t: DVec3| {
        Affine3A::from_cols(
            m.x_axis.as_vec3().into(),
            m.y_axis.as_vec3().into(),
            m.z_axis.as_vec3().into(),
            t.as_vec3().into(),
        )
    };
    if !orthogonal
        || s.iter()
            .any(|v| v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater))
    {
        let b = Bounds3::new(lo.as_vec3(), hi.as_vec3());
        return (b, Some(f32_affine(*m, world_from_index.translation)));
    }
    let scale = DVec3::from(s);
    let rotation = DMat3::from_cols(cols[0] / s[0], cols[1] / s[1], cols[2] / s[2]);
    if rotation.abs_diff_eq(DMat3::IDENTITY, 1e-12) {
        // Scale and translate: the box itself lies in medium space
        let t = world_from_index.translation;
        let b = Bounds3::new((lo * scale + t).as_vec3(), (hi * scale + t).as_vec3());
        return (b, None);
    }
    let b = Bounds3::new((lo * scale).as_vec3(), (hi * scale).as_vec3());
    (b, Some(f32_affine(rotation, world_from_index.translation)))
}

/// With `layout = "auto"`, an OpenVDB grid is stored sparse when its box holds more
/// than this many voxels (a 16 MiB dense copy, 161^3) and its leaves and tiles cover
/// less than half of the box, or when a dense copy would exceed the voxel limit. Below
/// it, dense lookups keep single scattering at 128^3 20 times faster than OpenVDB's
/// `vdb_render` (docs/PERFORMANCE.md); above it, sparse holds the density in OpenVDB's
/// footprint.
const AUTO_SPARSE_VOXELS: u64 = 1 << 22;

/// Reads grid `name` of the OpenVDB file `file` (default: `"density"`, else the
/// first float grid) as a density over its active voxels grown by one voxel of
/// background, in index space, so that trilinear sampling falls to the background
/// across the outer voxels as OpenVDB's `BoxSampler` does. A side grid is read over
/// the density's voxels instead, and must share its transform.
pub(crate) fn vdb_density(
    file: &Path,
    name: Option<&str>,
    layout: Layout,
    fill: Fill,
    src: &Source,
    at: &str,
    bounds_key: &str,
) -> Result<GridSource, SceneError> {
    let file_key = format!("{at}.file");
    let grid_key = format!("{at}.grid");
    let like = match fill {
        Fill::Medium(Some(_)) => {
            return Err(src.error(
                bounds_key,
                "an OpenVDB grid fills its own voxels, placed by the file's transform: \
                 move it with transform, not bounds",
            ))
        }
        Fill::Medium(None) => None,
        Fill::Side(_, Some(p)) => Some(p),
        Fill::Side(_, None) => {
            return Err(src.error(
                &format!("{at}.type"),
                "an OpenVDB side grid is read on the voxels of the medium's density, \
                 which must come from an OpenVDB file too (density type \"vdb\")",
            ))
        }
    };
    // Open the file and pick the grid
    let vdb_err = |e: VdbError| match e {
        VdbError::UnknownGrid { .. } => src.error(&grid_key, e.to_string()),
        e => src.error(&file_key, e.to_string()),
    };
    let f = VdbFile::open(file).map_err(vdb_err)?;
    let name = match name {
        Some(n) => n.to_owned(),
        None => default_vdb_grid(&f).ok_or_else(|| {
            let list: Vec<String> = f
                .grids
                .iter()
                .map(|g| format!("\"{}\" ({})", g.name, g.grid_type))
                .collect();
            src.error(
                &file_key,
                format!(
                    "{}: no float grid to use as a density (grids present: {})",
                    file.display(),
                    if list.is_empty() {
                        "none".into()
                    } else {
                        list.join(", ")
                    }
                ),
            )
        })?,
    };
    let g = f.read_topology(&name).map_err(vdb_err)?;
    let what = format!("{}: grid \"{}\"", file.display(), g.name);
    let bad = |m: String| src.error(&file_key, format!("{what}: {m}"));
    if g.class() == Some("level set") {
        return Err(bad(
            "is a level set (signed distances), not a density; convert it \
             to a fog volume first (Houdini: VDB Convert; OpenVDB: sdfToFogVolume)"
                .into(),
        ));
    }
    // The voxels to hold, and the placement
    let voxels = match like {
        None => {
            if g.background() != 0.0 {
                return Err(bad(format!(
                    "has background {}: a density's background must be 0 (the density \
                     is zero outside the grid)",
                    g.background()
                )));
            }
            let Some(b) = g.active_bounds() else {
                return Err(bad("has no active voxels".into()));
            };
            let grow = |v: i32, by: i32| v.checked_add(by);
            match (0..3)
                .map(|a| Some((grow(b.min[a], -1)?, grow(b.max[a], 1)?)))
                .collect::<Option<Vec<_>>>()
            {
                Some(r) => IndexBounds {
                    min: [r[0].0, r[1].0, r[2].0],
                    max: [r[0].1, r[1].1, r[2].1],
                },
                None => {
                    return Err(bad(format!(
                        "active box {b:?} is at the end of index space"
                    )))
                }
            }
        }
        Some(p) => {
            let (a, b) = (&p.world_from_index, &g.transform.world_from_index);
            let scale = a
                .matrix3
                .to_cols_array()
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            if !a.abs_diff_eq(*b, 1e-6 * scale.max(1e-30)) {
                return Err(bad(format!(
                    "its transform differs from that of the density ({}): a side grid is \
                     read on the density's voxels, so both must share one index space",
                    p.name
                )));
            }
            p.voxels
        }
    };
    // Every value in the box must be a density: finite and >= 0
    let bad_voxel = |ijk: [i32; 3], v: f32| {
        bad(format!(
            "voxel {ijk:?} is {v}: values must be finite and >= 0"
        ))
    };
    let check = |ijk: [i32; 3], v: f32| -> Result<(), SceneError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(bad_voxel(ijk, v))
        }
    };
    for t in g.tiles() {
        let hi = t.origin.map(|o| o.saturating_add(t.dim as i32 - 1));
        if (0..3).all(|a| t.origin[a] <= voxels.max[a] && hi[a] >= voxels.min[a]) {
            check(t.origin, t.value)?;
        }
    }
    if !(g.background().is_finite() && g.background() >= 0.0) {
        return Err(bad(format!(
            "has background {}: values must be finite and >= 0",
            g.background()
        )));
    }
    // A side grid fills the density's box; a density gets its box from the voxels
    let (bounds, medium_from_grid) = match fill {
        Fill::Side(b, _) => (Bounds3::new(vec3(b.min), vec3(b.max)), None),
        Fill::Medium(_) => vdb_box(&voxels, &g.transform.world_from_index),
    };
    // Dense, or bricks on the file's leaves
    let box_voxels = voxels
        .dims()
        .iter()
        .fold(1u64, |a, &n| a.saturating_mul(n as u64));
    let sparse = match layout {
        Layout::Dense => false,
        Layout::Sparse => true,
        Layout::Auto => {
            box_voxels
                > voltrace_core::grid::max_voxels()
                    .map_err(|e| src.error(&file_key, e.to_string()))?
                || (box_voxels > AUTO_SPARSE_VOXELS && 2 * stored_voxels(&g, &voxels) < box_voxels)
        }
    };
    // The leaves decoded straight into the grid; the first bad voxel or corrupt
    // leaf in the leaves' order is the error
    let problem = |p: LeafProblem| match p {
        LeafProblem::Bad(ijk, v) => bad_voxel(ijk, v),
        LeafProblem::File(e) => src.error(&file_key, e.to_string()),
        LeafProblem::Grid(e) => bad(e.to_string()),
    };
    let grid: DensityGrid = if sparse {
        vdb_sparse(&g, &voxels, bounds).map_err(problem)?.into()
    } else {
        let data = vdb_dense(&g, &voxels).map_err(|p| match p {
            LeafProblem::Grid(e @ (GridError::TooLarge { .. } | GridError::OutOfMemory { .. })) => {
                bad(format!(
                    "{e}; layout = \"sparse\" stores only the bricks present"
                ))
            }
            p => problem(p),
        })?;
        DenseGrid::new(voxels.dims(), data, bounds)
            .map_err(|e| src.error(&file_key, format!("{what}: {e}")))?
            .into()
    };
    Ok(GridSource {
        grid,
        medium_from_grid,
        vdb: Some(VdbPlacement {
            voxels,
            world_from_index: g.transform.world_from_index,
            name: what,
        }),
    })
}

/// Voxels the leaves and tiles of `g` store inside `voxels` (whole leaves).
fn stored_voxels(g: &GridTopology, voxels: &IndexBounds) -> u64 {
    let overlap = |lo: [i32; 3], dim: i64| -> u64 {
        (0..3)
            .map(|a| {
                let a0 = (lo[a] as i64).max(voxels.min[a] as i64);
                let a1 = (lo[a] as i64 + dim - 1).min(voxels.max[a] as i64);
                (a1 - a0 + 1).max(0) as u64
            })
            .product()
    };
    let leaves = g
        .leaves()
        .iter()
        .filter(|l| overlap(l.origin, 8) > 0)
        .count() as u64
        * 512;
    let tiles: u64 = g
        .tiles()
        .iter()
        .map(|t| overlap(t.origin, t.dim as i64))
        .sum();
    leaves.saturating_add(tiles)
}

/// Why the leaves could not fill a grid.
enum LeafProblem {
    /// An invalid value at an index coordinate inside the box.
    Bad([i32; 3], f32),
    /// A leaf buffer that does not decode.
    File(VdbError),
    /// The grid itself (too large, out of memory).
    Grid(GridError),
}

/// Decodes leaf `i` into `out` and checks its values inside `voxels`: the first
/// problem, if any.
fn decode_checked(
    d: &mut LeafDecoder,
    g: &GridTopology,
    i: usize,
    voxels: &IndexBounds,
    out: &mut [f32; LEAF_VOXELS],
) -> Option<LeafProblem> {
    if let Err(e) = d.decode(i, out) {
        return Some(LeafProblem::File(e));
    }
    let valid = |v: f32| v.is_finite() && v >= 0.0;
    if out.iter().all(|&v| valid(v)) {
        return None;
    }
    let o = g.leaves()[i].origin;
    out.iter().enumerate().find_map(|(n, &v)| {
        let ijk = [
            o[0] + (n >> 6) as i32,
            o[1] + ((n >> 3) & 7) as i32,
            o[2] + (n & 7) as i32,
        ];
        let inside = (0..3).all(|a| ijk[a] >= voxels.min[a] && ijk[a] <= voxels.max[a]);
        (inside && !valid(v)).then_some(LeafProblem::Bad(ijk, v))
    })
}

/// The first problem by leaf index among `(leaf, problem)` pairs.
fn first_problem(found: impl Iterator<Item = (usize, LeafProblem)>) -> Result<(), LeafProblem> {
    match found.min_by_key(|(i, _)| *i) {
        Some((_, p)) => Err(p),
        None => Ok(()),
    }
}

/// The grid's values over `voxels`, x fastest: tiles, then leaves decoded into their
/// place, by slabs of eight planes (one row of leaves) in parallel.
fn vdb_dense(g: &GridTopology, voxels: &IndexBounds) -> Result<Vec<f32>, LeafProblem> {
    let dims = voxels.dims();
    let n = check_dims(dims).map_err(LeafProblem::Grid)?;
    let mut data = try_zeroed(n).map_err(LeafProblem::Grid)?;
    let plane = dims[0] * dims[1];
    // Slab k holds planes z in [base + 8k, base + 8k + 8) of the box
    let base = voxels.min[2] as i64 - voxels.min[2].rem_euclid(8) as i64;
    let slab_of = |z: i64| ((z - base) / 8) as usize;
    let slab_count = slab_of(voxels.max[2] as i64) + 1;
    let mut leaves_of: Vec<Vec<usize>> = vec![Vec::new(); slab_count];
    for (i, l) in g.leaves().iter().enumerate() {
        let (lo, hi) = (l.origin, l.origin.map(|o| o as i64 + 7));
        if (0..3).all(|a| hi[a] >= voxels.min[a] as i64 && lo[a] as i64 <= voxels.max[a] as i64) {
            leaves_of[slab_of(lo[2] as i64)].push(i);
        }
    }
    let mut slabs = Vec::with_capacity(slab_count);
    let mut rest = data.as_mut_slice();
    for k in 0..slab_count {
        let z0 = (base + 8 * k as i64).max(voxels.min[2] as i64);
        let z1 = (base + 8 * k as i64 + 7).min(voxels.max[2] as i64);
        let (slab, tail) = rest.split_at_mut((z1 - z0 + 1) as usize * plane);
        slabs.push((z0, z1, slab));
        rest = tail;
    }
    let background = g.background();
    let found = slabs
        .into_par_iter()
        .zip(leaves_of)
        .map_init(
            || g.decoder(),
            |d, ((z0, z1, slab), leaves)| {
                let box_z = IndexBounds {
                    min: [voxels.min[0], voxels.min[1], z0 as i32],
                    max: [voxels.max[0], voxels.max[1], z1 as i32],
                };
                let at = |x: i32, y: i32, z: i32| {
                    ((z as i64 - z0) as usize * dims[1] + (y - voxels.min[1]) as usize) * dims[0]
                        + (x - voxels.min[0]) as usize
                };
                if background != 0.0 {
                    slab.fill(background);
                }
                for t in g.tiles() {
                    let Some(b) = box_z.intersect(&t.bounds()) else {
                        continue;
                    };
                    for z in b.min[2]..=b.max[2] {
                        for y in b.min[1]..=b.max[1] {
                            slab[at(b.min[0], y, z)..=at(b.max[0], y, z)].fill(t.value);
                        }
                    }
                }
                let mut values = [0.0f32; LEAF_VOXELS];
                let mut problem = None;
                for i in leaves {
                    if let Some(p) = decode_checked(d, g, i, voxels, &mut values) {
                        problem = Some((i, p));
                        break;
                    }
                    let o = g.leaves()[i].origin;
                    let leaf = IndexBounds {
                        min: o,
                        max: o.map(|v| v + 7),
                    };
                    let Some(b) = box_z.intersect(&leaf) else {
                        continue;
                    };
                    for z in b.min[2]..=b.max[2] {
                        for y in b.min[1]..=b.max[1] {
                            let row = at(b.min[0], y, z);
                            for x in b.min[0]..=b.max[0] {
                                slab[row + (x - b.min[0]) as usize] = values[Leaf::offset(
                                    (x - o[0]) as usize,
                                    (y - o[1]) as usize,
                                    (z - o[2]) as usize,
                                )];
                            }
                        }
                    }
                }
                problem
            },
        )
        .flatten()
        .collect::<Vec<_>>();
    first_problem(found.into_iter())?;
    Ok(data)
}

/// The grid's values over `voxels` as 8³ bricks on its 8-aligned leaves (tiles as
/// constant bricks), over `bounds`; the leaves decoded into their bricks in parallel.
fn vdb_sparse(
    g: &GridTopology,
    voxels: &IndexBounds,
    bounds: Bounds3,
) -> Result<SparseGrid, LeafProblem> {
    use voltrace_core::grid::sparse::brick_offset;
    let shift = voxels.min.map(|m| m.rem_euclid(8) as u32);
    let mut b = SparseGridBuilder::new(voxels.dims(), bounds, g.background(), shift)
        .map_err(LeafProblem::Grid)?;
    let bd = b.brick_dims();
    // Brick cell of index coordinate c along axis a: (c - floor8(min)) / 8
    let origin = voxels.min.map(|m| m as i64 - m.rem_euclid(8) as i64);
    let cell_of = |c: i64, a: usize| (c - origin[a]).div_euclid(8);
    for t in g.tiles() {
        let lo = [0, 1, 2].map(|a| cell_of(t.origin[a] as i64, a).max(0));
        let hi = [0, 1, 2]
            .map(|a| cell_of(t.origin[a] as i64 + t.dim as i64 - 1, a).min(bd[a] as i64 - 1));
        if (0..3).any(|a| lo[a] > hi[a]) {
            continue;
        }
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    b.fill([x as usize, y as usize, z as usize], t.value)
                        .map_err(LeafProblem::Grid)?;
                }
            }
        }
    }
    let (cells, leaves): (Vec<[usize; 3]>, Vec<usize>) = g
        .leaves()
        .iter()
        .enumerate()
        .filter_map(|(i, l)| {
            let c = [0, 1, 2].map(|a| cell_of(l.origin[a] as i64, a));
            (0..3)
                .all(|a| c[a] >= 0 && c[a] < bd[a] as i64)
                .then(|| (c.map(|v| v as usize), i))
        })
        .unzip();
    let bricks = b.add_bricks(&cells).map_err(LeafProblem::Grid)?;
    let found = bricks
        .par_iter_mut()
        .zip(leaves)
        .map_init(
            || g.decoder(),
            |d, (brick, i)| {
                let mut values = [0.0f32; LEAF_VOXELS];
                if let Some(p) = decode_checked(d, g, i, voxels, &mut values) {
                    return Some((i, p));
                }
                // OpenVDB leaves run z fastest, bricks x fastest
                for z in 0..8 {
                    for y in 0..8 {
                        for x in 0..8 {
                            brick[brick_offset(x, y, z)] = values[Leaf::offset(x, y, z)];
                        }
                    }
                }
                None
            },
        )
        .flatten()
        .collect::<Vec<_>>();
    first_problem(found.into_iter())?;
    b.build().map_err(LeafProblem::Grid)
}

/// The grid a `vdb` density reads by default: `"density"`, else the first float grid.
fn default_vdb_grid(f: &VdbFile) -> Option<String> {
    let float = |t: &str| t.starts_with("Tree_float_") || t.starts_with("Tree_double_");
    f.grids
        .iter()
        .find(|g| g.name == "density" && float(&g.grid_type))
        .or_else(|| f.grids.iter().find(|g| float(&g.grid_type)))
        .map(|g| g.name.clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, Vec3};

    /// Voxels 0..=1 on each axis: the box runs from -0.5 to 1.5 in index space.
    const VOXELS: IndexBounds = IndexBounds {
        min: [0, 0, 0],
        max: [1, 1, 1],
    };

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn scale_translate_maps_put_the_box_in_medium_space() {
        let map = DAffine3::from_scale_rotation_translation(
            DVec3::splat(2.0),
            DQuat::IDENTITY,
            DVec3::new(1.0, 0.0, 0.0),
        );
        let (b, rest) = vdb_box(&VOXELS, &map);
        assert!(rest.is_none());
        assert!(
            close(b.min, Vec3::new(0.0, -1.0, -1.0)) && close(b.max, Vec3::new(4.0, 3.0, 3.0)),
            "{b:?}"
        );
    }

    #[test]
    fn rotated_maps_keep_the_rotation_and_sheared_maps_the_whole_map() {
        let rotation = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        let map =
            DAffine3::from_scale_rotation_translation(DVec3::splat(0.5), rotation, DVec3::ZERO);
        let (b, rest) = vdb_box(&VOXELS, &map);
        assert!(
            close(b.min, Vec3::splat(-0.25)) && close(b.max, Vec3::splat(0.75)),
            "{b:?}"
        );
        let rest = rest.expect("a rotation left over");
        // The voxel centre (1, 0, 0) lands where the file puts it: (0, 0.5, 0)
        let centre = rest.transform_point3(Vec3::new(0.5, 0.0, 0.0));
        assert!(close(centre, Vec3::new(0.0, 0.5, 0.0)), "{centre}");
        let shear = DAffine3::from_cols_array(&[
            1.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ]);
        let (b, rest) = vdb_box(&VOXELS, &shear);
        assert!(
            close(b.min, Vec3::splat(-0.5)) && close(b.max, Vec3::splat(1.5)),
            "{b:?}"
        );
        let p = rest
            .expect("the whole map")
            .transform_point3(Vec3::new(0.0, 1.0, 0.0));
        assert!(close(p, Vec3::new(0.5, 1.0, 0.0)), "{p}");
    }
}
