//! # voltrace-geometry
//!
//! The surfaces that share a scene with the density (paper §1, §3.2): spheres, boxes,
//! infinite planes, triangle meshes (OBJ and PLY files, height-field terrain), gathered into
//! one [`Geometry`] whose bounded primitives sit in a [`Bvh`], and the materials that
//! shade them ([`Material`]: Lambertian, mirror, conductors, glass, plastic; smooth or
//! rough).
//!
//! # Example
//! ```
//! use voltrace_core::{Ray, Vec3};
//! use voltrace_geometry::GeometryBuilder;
//! let mut b = GeometryBuilder::default();
//! b.sphere(Vec3::new(0.0, 0.0, 3.0), 1.0, 0)?;
//! b.plane(Vec3::ZERO, Vec3::Z, 1)?;
//! let g = b.build();
//! let hit = g.intersect(&Ray::new(Vec3::new(0.0, 0.0, 10.0), -Vec3::Z), f32::INFINITY).unwrap();
//! assert!((hit.t - 6.0).abs() < 1e-5 && hit.surface == 0);
//! # Ok::<(), voltrace_geometry::GeometryError>(())
//! ```
#![deny(missing_docs)]

mod bvh;
mod conductors;
mod fresnel;
mod material;
mod mesh;
mod microfacet;
mod plastic;
mod ply;
mod rough;
mod shape;
mod texture;

pub use bvh::Bvh;
pub use conductors::{named_conductor, CONDUCTORS};
pub use fresnel::{fresnel_conductor, fresnel_dielectric, fresnel_diffuse_reflectance};
pub use material::{BsdfSample, Material};
pub use mesh::{MeshError, ObjError, TriangleMesh};
pub use microfacet::{Microfacet, MicrofacetKind, ALPHA_RANGE};
pub use plastic::Plastic;
pub use ply::PlyError;
pub use shape::{Plane, Prim, PrimHit, PrimKind, T_EPSILON};
pub use texture::{Bitmap, Texture, TextureFilter, TextureKind, WrapMode};

use glam::{Affine3A, Vec2, Vec3};
use std::path::PathBuf;
use voltrace_core::Ray;

/// Invalid geometry.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// A shape parameter out of range.
    #[error("{0}")]
    Invalid(String),
    /// A triangle mesh that fails [`TriangleMesh::validate`].
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// An OBJ file that cannot be read.
    #[error("{path}: {message}")]
    Obj {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A PLY file that cannot be read.
    #[error("{path}: {message}")]
    Ply {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mesh file of neither known kind ([`TriangleMesh::load_mesh`]).
    #[error("{path}: {message}")]
    MeshFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Where a ray meets the nearest surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceHit {
    /// Ray parameter (distance for unit directions).
    pub t: f32,
    /// The point.
    pub p: Vec3,
    /// Geometric unit normal, as the shape defines it (not flipped toward the ray).
    pub n: Vec3,
    /// Shading normal.
    pub shading_n: Vec3,
    /// Surface coordinates ([`PrimHit::uv`]).
    pub uv: Vec2,
    /// Index of the surface (its material) in the scene.
    pub surface: u32,
}

/// Every surface of a scene, ready for ray queries.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    bvh: Bvh,
    planes: Vec<(Plane, u32)>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
}

impl Geometry {
    /// Whether there is no surface at all.
    pub fn is_empty(&self) -> bool {
        self.bvh.is_empty() && self.planes.is_empty()
    }

    /// Bounded primitives held (triangles, spheres, boxes).
    pub fn primitives(&self) -> usize {
        self.bvh.len()
    }

    fn nearest(&self, ray: &Ray, t_max: f32, any: bool) -> Option<(PrimHit, u32)> {
        let mut best = self
            .bvh
            .intersect(ray, T_EPSILON, t_max, &self.normals, &self.uvs, any);
        for (plane, surface) in &self.planes {
            if any && best.is_some() {
                break;
            }
            let limit = best.map_or(t_max, |(h, _)| h.t);
            if let Some(h) = plane.intersect(ray, T_EPSILON, limit) {
                best = Some((h, *surface));
            }
        }
        best
    }

    /// The nearest surface along `ray` (unit direction) before `t_max`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<SurfaceHit> {
        if self.is_empty() {
            return None;
        }
        self.nearest(ray, t_max, false)
            .map(|(h, surface)| SurfaceHit {
                t: h.t,
                p: ray.at(h.t),
                n: h.n,
                shading_n: h.shading_n,
                uv: h.uv,
                surface,
            })
    }

    /// Whether any surface lies along `ray` before `t_max` (shadow rays).
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        !self.is_empty() && self.nearest(ray, t_max, true).is_some()
    }
}

/// Collects shapes, then builds the [`Geometry`] (the BVH) once.
#[derive(Clone, Debug, Default)]
pub struct GeometryBuilder {
    prims: Vec<Prim>,
    planes: Vec<(Plane, u32)>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
}

impl GeometryBuilder {
    /// A sphere of `surface`.
    pub fn sphere(&mut self, center: Vec3, radius: f32, surface: u32) -> Result<(), GeometryError> {
        if !(center.is_finite() && radius.is_finite() && radius > 0.0) {
            return Err(GeometryError::Invalid(format!(
                "sphere at {center:?} of radius {radius}: needs a finite centre and radius > 0"
            )));
        }
        self.prims.push(Prim {
            kind: PrimKind::Sphere { center, radius },
            surface,
        });
        Ok(())
    }

    /// An axis-aligned box.
    pub fn cuboid(&mut self, min: Vec3, max: Vec3, surface: u32) -> Result<(), GeometryError> {
        if !(min.is_finite() && max.is_finite() && max.cmpgt(min).all()) {
            return Err(GeometryError::Invalid(format!(
                "box min {min:?}, max {max:?}: needs max > min on every axis"
            )));
        }
        self.prims.push(Prim {
            kind: PrimKind::Cuboid { min, max },
            surface,
        });
        Ok(())
    }

    /// An infinite plane through `point` facing `normal`.
    pub fn plane(&mut self, point: Vec3, normal: Vec3, surface: u32) -> Result<(), GeometryError> {
        let Some(normal) = normal.try_normalize().filter(|_| point.is_finite()) else {
            return Err(GeometryError::Invalid(format!(
                "plane through {point:?} with normal {normal:?}: needs a finite point and a non-zero normal"
            )));
        };
        self.planes.push((Plane { point, normal }, surface));
        Ok(())
    }

    /// Every triangle of `mesh`, placed by `transform`.
    pub fn mesh(
        &mut self,
        mesh: &TriangleMesh,
        transform: &Affine3A,
        surface: u32,
    ) -> Result<(), GeometryError> {
        mesh.validate()?;
        let p: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|&v| transform.transform_point3(v))
            .collect();
        // Normals transform by the inverse transpose.
        let normal_matrix = transform.matrix3.inverse().transpose();
        let smooth = !mesh.normals.is_empty();
        let textured = !mesh.texcoords.is_empty();
        self.prims.reserve(mesh.triangles());
        for tri in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
            let (e1, e2) = (p[b] - p[a], p[c] - p[a]);
            if e1.cross(e2).length_squared() == 0.0 {
                continue; // degenerate: never hit
            }
            let normals = if smooth {
                let k = (self.normals.len() / 3) as u32;
                self.normals.extend(
                    [a, b, c].map(|i| (normal_matrix * mesh.normals[i]).normalize_or_zero()),
                );
                k
            } else {
                u32::MAX
            };
            let uvs = if textured {
                let k = (self.uvs.len() / 3) as u32;
                self.uvs.extend([a, b, c].map(|i| mesh.texcoords[i]));
                k
            } else {
                u32::MAX
            };
            self.prims.push(Prim {
                kind: PrimKind::Triangle {
                    p0: p[a],
                    e1,
                    e2,
                    normals,
                    uvs,
                },
                surface,
            });
        }
        Ok(())
    }

    /// Builds the BVH.
    pub fn build(self) -> Geometry {
        Geometry {
            bvh: Bvh::new(self.prims),
            planes: self.planes,
            normals: self.normals,
            uvs: self.uvs,
        }
    }
}
