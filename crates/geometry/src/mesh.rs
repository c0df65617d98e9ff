//! Triangle meshes: loaded from Wavefront OBJ or Stanford PLY files (ply.rs) or made
//! from a height field (terrain), with optional per-vertex normals, read or computed
//! as Mitsuba 3 computes them ([`TriangleMesh::compute_smooth_normals`]).

use glam::{Vec2, Vec3};
use std::path::Path;

use crate::GeometryError;

/// A triangle mesh that breaks its own rules ([`TriangleMesh::validate`]) or a height
/// field that cannot be meshed ([`TriangleMesh::height_field`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The index count is not a whole number of triangles.
    #[error("{indices} indices: not a multiple of 3")]
    IndexCount {
        /// How many indices the mesh has.
        indices: usize,
    },
    /// An index names no vertex.
    #[error("index {index} out of range ({vertices} vertices)")]
    IndexRange {
        /// The first index out of range.
        index: u32,
        /// How many vertices the mesh has.
        vertices: usize,
    },
    /// Normals are given, but not one per vertex.
    #[error("{normals} normals for {vertices} vertices")]
    NormalCount {
        /// How many normals the mesh has.
        normals: usize,
        /// How many vertices it has.
        vertices: usize,
    },
    /// Texture coordinates are given, but not one pair per vertex.
    #[error("{texcoords} texture coordinates for {vertices} vertices")]
    TexcoordCount {
        /// How many texture coordinates the mesh has.
        texcoords: usize,
        /// How many vertices it has.
        vertices: usize,
    },
    /// A vertex position is infinite or NaN.
    #[error("vertex {position:?} is not finite")]
    NonFinite {
        /// The first such position.
        position: Vec3,
    },
    /// A height field too small, or whose height count is not `nx * ny`.
    #[error(
        "a height field needs at least 2 x 2 samples and nx * ny heights (got {nx} x {ny}, {heights} heights)"
    )]
    HeightFieldShape {
        /// Samples along x.
        nx: usize,
        /// Samples along y.
        ny: usize,
        /// How many heights were given.
        heights: usize,
    },
    /// A height is infinite or NaN.
    #[error("height {z} is not finite")]
    NonFiniteHeight {
        /// The first such height.
        z: f32,
    },
}

/// Malformed OBJ text ([`TriangleMesh::parse_obj`]): `line N: what is wrong`, or only
/// what is wrong where no line is to blame.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", line.map(|l| format!("line {l}: ")).unwrap_or_default())]
pub struct ObjError {
    /// The 1-based line, where one is to blame.
    pub line: Option<usize>,
    /// What is wrong.
    pub message: String,
}

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Per-vertex normals (empty: flat shading).
    pub normals: Vec<Vec3>,
    /// Per-vertex texture coordinates (empty: none), with v running down the image as
    /// textures read it: a file's (u, v) is stored as (u, 1 - v), as Mitsuba's
    /// `flip_tex_coords` (its default) does.
    pub texcoords: Vec<Vec2>,
    /// Three vertex indices per triangle.
    pub indices: Vec<u32>,
}

impl TriangleMesh {
    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.indices.len() / 3
    }

    /// Checks that every index names a vertex and every position is finite.
    pub fn validate(&self) -> Result<(), MeshError> {
        if !self.indices.len().is_multiple_of(3) {
            return Err(MeshError::IndexCount {
                indices: self.indices.len(),
            });
        }
        let n = self.positions.len();
        if let Some(&index) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(MeshError::IndexRange { index, vertices: n });
        }
        if !self.normals.is_empty() && self.normals.len() != n {
            return Err(MeshError::NormalCount {
                normals: self.normals.len(),
                vertices: n,
            });
        }
        if !self.texcoords.is_empty() && self.texcoords.len() != n {
            return Err(MeshError::TexcoordCount {
                texcoords: self.texcoords.len(),
                vertices: n,
            });
        }
        if let Some(&position) = self.positions.iter().find(|p| !p.is_finite()) {
            return Err(MeshError::NonFinite { position });
        }
        Ok(())
    }

    /// Loads a mesh file by its extension (any case): `.obj`
    /// ([`load_obj`](Self::load_obj)) or `.ply` ([`load_ply`](Self::load_ply)).
    pub fn load_mesh(path: &Path) -> Result<Self, GeometryError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Self::load_obj(path),
            Some("ply") => Self::load_ply(path),
            _ => Err(GeometryError::MeshFile {
                path: path.to_owned(),
                message: "unknown mesh format: the file name must end in .obj or .ply".into(),
            }),
        }
    }

    /// Loads a Stanford PLY file (ascii or binary, see
    /// [`parse_ply`](Self::parse_ply)); errors name the file, and the header line or
    /// the element and its index.
    pub fn load_ply(path: &Path) -> Result<Self, GeometryError> {
        let err = |message: String| GeometryError::Ply {
            path: path.to_owned(),
            message,
        };
        voltrace_core::input::check_regular_file(path)
            .and_then(|()| std::fs::read(path))
            .map_err(|e| err(format!("cannot read: {e}")))
            .and_then(|bytes| Self::parse_ply(&bytes).map_err(|e| err(e.to_string())))
    }

    /// Loads every object of a Wavefront OBJ file into one mesh: `v` and `vn` records,
    /// `f` faces of three or more vertices (`v`, `v/vt`, `v//vn`, `v/vt/vn`, negative
    /// indices relative to the end), fan-triangulated; other records are ignored. As
    /// Mitsuba 3's reader, one vertex per distinct (position, texture coordinate,
    /// normal) reference of the faces: a position referenced with two texture
    /// coordinates is two vertices, whose computed normals
    /// ([`compute_smooth_normals`](Self::compute_smooth_normals)) each average only
    /// their own faces. Every malformed number, NaN, out-of-range index or zero-area
    /// face is an error naming the file and line (a hand-written reader for that
    /// reason: OBJ crates report neither).
    pub fn load_obj(path: &Path) -> Result<Self, GeometryError> {
        let text = voltrace_core::input::read_text(path).map_err(|e| GeometryError::Obj {
            path: path.to_owned(),
            message: match e {
                voltrace_core::input::TextError::NotUtf8 { .. } => e.to_string(),
                e => format!("cannot read: {e}"),
            },
        })?;
        Self::parse_obj(&text).map_err(|e| GeometryError::Obj {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }

    /// Parses OBJ text (see [`load_obj`](Self::load_obj)); errors carry the 1-based line.
    pub fn parse_obj(text: &str) -> Result<Self, ObjError> {
        let mut positions = Vec::new();
        let mut file_normals: Vec<Vec3> = Vec::new();
        let mut file_texcoords: Vec<Vec2> = Vec::new();
        // Per emitted vertex: position, texture coordinate and normal index (if any).
        let mut corners: Vec<(u32, Option<u32>, Option<u32>)> = Vec::new();
        let mut indices = Vec::new();
        let mut lookup = std::collections::HashMap::new();
        for (n, raw) in text.lines().enumerate() {
            let line = n + 1;
            let bad = |message: String| ObjError {
                line: Some(line),
                message,
            };
            let rec = raw.split('#').next().unwrap_or("").trim();
            let mut parts = rec.split_whitespace();
            match parts.next() {
                Some("vt") => {
                    let uv: Vec<f32> = parts
                        .take(2)
                        .map(|t| {
                            t.parse::<f32>()
                                .map_err(|_| bad(format!("vt: \"{t}\" is not a number")))
                        })
                        .collect::<Result<_, _>>()?;
                    let uv = match uv[..] {
                        [u, v] => Vec2::new(u, v),
                        [u] => Vec2::new(u, 0.0),
                        _ => return Err(bad("vt needs a coordinate".into())),
                    };
                    if !uv.is_finite() {
                        return Err(bad(format!("vt {} {} is not finite", uv.x, uv.y)));
                    }
                    file_texcoords.push(Vec2::new(uv.x, 1.0 - uv.y));
                }
                Some("v") | Some("vn") => {
                    let kind = if rec.starts_with("vn") { "vn" } else { "v" };
                    let xyz: Vec<f32> = parts
                        .take(3)
                        .map(|t| {
                            t.parse::<f32>()
                                .map_err(|_| bad(format!("{kind}: \"{t}\" is not a number")))
                        })
                        .collect::<Result<_, _>>()?;
                    let [x, y, z] = xyz[..] else {
                        return Err(bad(format!("{kind} needs three coordinates")));
                    };
                    let v = Vec3::new(x, y, z);
                    if !v.is_finite() {
                        return Err(bad(format!("{kind} {x} {y} {z} is not finite")));
                    }
                    if kind == "v" {
                        positions.push(v);
                    } else {
                        file_normals.push(v);
                    }
                }
                Some("f") => {
                    let mut face = Vec::new();
                    for t in parts {
                        let mut f = t.split('/');
                        let resolve = |s: Option<&str>,
                                       count: usize,
                                       what: &str|
                         -> Result<Option<u32>, ObjError> {
                            let Some(s) = s.filter(|s| !s.is_empty()) else {
                                return Ok(None);
                            };
                            let i: i64 = s.parse().map_err(|_| {
                                bad(format!("f: \"{t}\" is not a vertex reference"))
                            })?;
                            let idx = if i > 0 { i - 1 } else { count as i64 + i };
                            if i == 0 || idx < 0 || idx >= count as i64 {
                                return Err(bad(format!(
                                    "f: {what} index {i} out of range ({count} defined so far)"
                                )));
                            }
                            Ok(Some(idx as u32))
                        };
                        let v = resolve(f.next(), positions.len(), "vertex")?
                            .ok_or_else(|| bad(format!("f: \"{t}\" has no vertex index")))?;
                        let vt = resolve(f.next(), file_texcoords.len(), "texture coordinate")?;
                        let vn = resolve(f.next(), file_normals.len(), "normal")?;
                        let key = (v, vt, vn);
                        let id = *lookup.entry(key).or_insert_with(|| {
                            corners.push(key);
                            (corners.len() - 1) as u32
                        });
                        face.push(id);
                    }
                    if face.len() < 3 {
                        return Err(bad(format!(
                            "f: {} vertices, a face needs at least 3",
                            face.len()
                        )));
                    }
                    let p = |id: u32| positions[corners[id as usize].0 as usize];
                    for k in 1..face.len() - 1 {
                        let (a, b, c) = (face[0], face[k], face[k + 1]);
                        if (p(b) - p(a)).cross(p(c) - p(a)).length_squared() == 0.0 {
                            return Err(bad("f: degenerate face (zero area)".into()));
                        }
                        indices.extend_from_slice(&[a, b, c]);
                    }
                }
                _ => {}
            }
        }
        if indices.is_empty() {
            return Err(ObjError {
                line: None,
                message: "no faces".into(),
            });
        }
        let all_normals = corners.iter().all(|c| c.2.is_some());
        let all_texcoords = corners.iter().all(|c| c.1.is_some());
        let mesh = TriangleMesh {
            positions: corners.iter().map(|c| positions[c.0 as usize]).collect(),
            normals: if all_normals {
                corners
                    .iter()
                    .map(|c| file_normals[c.2.unwrap_or(0) as usize])
                    .collect()
            } else {
                Vec::new()
            },
            texcoords: if all_texcoords {
                corners
                    .iter()
                    .map(|c| file_texcoords[c.1.unwrap_or(0) as usize])
                    .collect()
            } else {
                Vec::new()
            },
            indices,
        };
        mesh.validate().map_err(|e| ObjError {
            line: None,
            message: e.to_string(),
        })?;
        Ok(mesh)
    }

    /// Replaces the normals by smooth vertex normals computed from the positions as
    /// Mitsuba 3's `Mesh::recompute_vertex_normals` computes them (Thürmer and
    /// Wüthrich, "Computing vertex normals from polygonal facets", JGT 1998): each
    /// vertex's normal is the sum of the unit normals of its triangles (by their
    /// winding), each weighted by the triangle's angle at that vertex, normalised.
    /// Zero-area triangles add nothing; a vertex of none but those gets Mitsuba's
    /// placeholder (1, 0, 0). Triangles naming a vertex out of range are ignored
    /// ([`validate`](Self::validate) reports them). Mitsuba computes them on the
    /// placed (world) positions: under a non-uniform scale the angles change, so call
    /// this after placing the mesh.
    pub fn compute_smooth_normals(&mut self) {
        let n = self.positions.len();
        let mut sums = vec![Vec3::ZERO; n];
        for tri in self.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
            if a >= n || b >= n || c >= n {
                continue;
            }
            let p = [self.positions[a], self.positions[b], self.positions[c]];
            let Some(normal) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else {
                continue;
            };
            for (k, &v) in [a, b, c].iter().enumerate() {
                let (here, next, prev) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                let angle = unit_angle(
                    (next - here).normalize_or_zero(),
                    (prev - here).normalize_or_zero(),
                );
                sums[v] += normal * angle;
            }
        }
        self.normals = sums
            .into_iter()
            .map(|s| s.try_normalize().unwrap_or(Vec3::X))
            .collect();
    }

    /// A terrain mesh from heights `z[j * nx + i]` on an `nx` x `ny` lattice spanning
    /// `[min.x, max.x] x [min.y, max.y]`, two triangles per cell, with smooth normals
    /// from central differences.
    pub fn height_field(
        heights: &[f32],
        nx: usize,
        ny: usize,
        min: [f32; 2],
        max: [f32; 2],
    ) -> Result<Self, MeshError> {
        if nx < 2 || ny < 2 || Some(heights.len()) != nx.checked_mul(ny) {
            return Err(MeshError::HeightFieldShape {
                nx,
                ny,
                heights: heights.len(),
            });
        }
        if let Some(&z) = heights.iter().find(|z| !z.is_finite()) {
            return Err(MeshError::NonFiniteHeight { z });
        }
        let dx = (max[0] - min[0]) / (nx - 1) as f32;
        let dy = (max[1] - min[1]) / (ny - 1) as f32;
        let z = |i: usize, j: usize| heights[j * nx + i];
        let mut positions = Vec::with_capacity(nx * ny);
        let mut normals = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                positions.push(Vec3::new(
                    min[0] + dx * i as f32,
                    min[1] + dy * j as f32,
                    z(i, j),
                ));
                let (i0, i1) = (i.saturating_sub(1), (i + 1).min(nx - 1));
                let (j0, j1) = (j.saturating_sub(1), (j + 1).min(ny - 1));
                let dzdx = (z(i1, j) - z(i0, j)) / (dx * (i1 - i0) as f32);
                let dzdy = (z(i, j1) - z(i, j0)) / (dy * (j1 - j0) as f32);
                normals.push(Vec3::new(-dzdx, -dzdy, 1.0).normalize());
            }
        }
        let mut indices = Vec::with_capacity((nx - 1) * (ny - 1) * 6);
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let a = (j * nx + i) as u32;
                let b = a + 1;
                let c = a + nx as u32;
                let d = c + 1;
                indices.extend_from_slice(&[a, b, d, a, d, c]);
            }
        }
        Ok(Self {
            positions,
            normals,
            texcoords: Vec::new(),
            indices,
        })
    }
}

/// The angle between unit vectors `a` and `b`, accurate near 0 and pi (from the
/// chord between them rather than the arc cosine of their dot product).
fn unit_angle(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        std::f32::consts::PI - 2.0 * ((a + b).length() * 0.5).min(1.0).asin()
    } else {
        2.0 * ((a - b).length() * 0.5).min(1.0).asin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_quads_negative_indices_and_normals() {
        let text = "# a unit quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\nf -4//1 -2//1 -1//1\n";
        let m = TriangleMesh::parse_obj(text).unwrap();
        assert_eq!(m.triangles(), 3);
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.normals, vec![Vec3::Z; 4]);
    }

    #[test]
    fn obj_errors_name_the_line() {
        let cases = [
            ("v 0 0 0\nv 1 x 0\n", "line 2: v: \"x\" is not a number"),
            (
                "v 0 0 0\nv 1 0 0\nv 1 NaN 0\n",
                "line 3: v 1 NaN 0 is not finite",
            ),
            (
                "v 0 0 0\nv 1 0 0\nf 1 2 3\n",
                "line 3: f: vertex index 3 out of range (2 defined so far)",
            ),
            (
                "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
                "line 4: f: degenerate face (zero area)",
            ),
            (
                "v 0 0 0\nv 1 0 0\nf 1 2\n",
                "line 3: f: 2 vertices, a face needs at least 3",
            ),
            ("v 0 0\n", "line 1: v needs three coordinates"),
        ];
        for (text, want) in cases {
            let e = TriangleMesh::parse_obj(text).unwrap_err();
            let got = format!("line {}: {}", e.line.unwrap(), e.message);
            assert_eq!(got, want);
            assert_eq!(e.to_string(), want);
        }
        assert_eq!(
            TriangleMesh::parse_obj("v 0 0 0\n").unwrap_err().message,
            "no faces"
        );
        let e = TriangleMesh::load_obj(Path::new("/nonexistent/x.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nonexistent/x.obj: cannot read"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let latin1 = dir.path().join("latin1.obj");
        std::fs::write(&latin1, b"v 0 0 0\nv 1 0 0\nv 0 1 0\n# caf\xe9\nf 1 2 3\n").unwrap();
        let e = TriangleMesh::load_obj(&latin1).unwrap_err().to_string();
        assert!(e.ends_with("latin1.obj: line 4, column 6: byte 0xE9 is not UTF-8 (the file must be UTF-8 text)"), "{e}");
    }

    /// Normals Mitsuba 3.9.1 computed (scalar_rgb, `mi.traverse(shape)["vertex_normals"]`).
    fn assert_normals(got: &[Vec3], want: &[[f32; 3]]) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!(
                (*g - Vec3::from(*w)).length() < 2e-6,
                "{got:?}\nwant {want:?}"
            );
        }
    }

    #[test]
    fn smooth_normals_are_mitsubas() {
        // Two triangles of a bent quad, placed (scaled by 5 along y) as Mitsuba places
        // them before it computes their normals.
        let mut m = TriangleMesh {
            texcoords: Vec::new(),
            positions: vec![
                Vec3::ZERO,
                Vec3::X,
                Vec3::new(1.0, 5.0, 0.0),
                Vec3::new(0.0, 5.0, 1.0),
            ],
            normals: Vec::new(),
            indices: vec![0, 1, 2, 0, 2, 3],
        };
        m.compute_smooth_normals();
        assert_normals(
            &m.normals,
            &[
                [0.12324034, -0.02464807, 0.99207073],
                [0.0, 0.0, 1.0],
                [0.63594526, -0.12718906, 0.76118106],
                [0.70014, -0.14002801, 0.70014],
            ],
        );
        // An OBJ whose first position is referenced with two texture coordinates: two
        // vertices (as Mitsuba's reader makes them), each with its own face's normal.
        let obj =
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n\
                   f 1/1 2/2 3/3\nf 1/5 3/3 4/4\n";
        let mut m = TriangleMesh::parse_obj(obj).unwrap();
        assert_eq!(m.indices, vec![0, 1, 2, 3, 2, 4]);
        m.compute_smooth_normals();
        let r = 0.57735026;
        assert_normals(
            &m.normals,
            &[
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 1.0],
                [0.37048277, -0.37048277, 0.85175407],
                [r, -r, r],
                [r, -r, r],
            ],
        );
        let e = TriangleMesh::parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 5: f: texture coordinate index 2 out of range (1 defined so far)"
        );
    }

    #[test]
    fn a_cubes_corner_normal_is_its_diagonal_however_the_faces_are_split() {
        // The closed block of make_refs.py: each face split along one diagonal, so a
        // corner is in one or two triangles of each face; the angles add to 90 degrees
        // per face either way (an unweighted sum would lean toward the split faces).
        let corners: Vec<Vec3> = (0..8)
            .map(|k| {
                Vec3::new(
                    [-1.0, 1.0][k & 1],
                    [-1.0, 1.0][(k >> 1) & 1],
                    [-1.0, 1.0][k >> 2],
                )
            })
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut m = TriangleMesh {
            texcoords: Vec::new(),
            positions: corners.clone(),
            normals: Vec::new(),
            indices: quads
                .iter()
                .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
                .collect(),
        };
        m.compute_smooth_normals();
        for (p, n) in corners.iter().zip(&m.normals) {
            assert!((*n - p.normalize()).length() < 1e-6, "{p} {n}");
        }
        // A vertex of no triangle: Mitsuba's placeholder.
        m.positions.push(Vec3::ZERO);
        m.compute_smooth_normals();
        assert_eq!(m.normals[8], Vec3::X);
    }

    #[test]
    fn a_spheres_smooth_normals_are_nearly_radial() {
        // A UV sphere of 12 rings and 24 segments, poles shared, outward winding.
        let (rings, segs) = (12usize, 24usize);
        let mut positions = vec![Vec3::Z];
        for i in 1..rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..segs {
                let ph = std::f32::consts::TAU * j as f32 / segs as f32;
                positions.push(Vec3::new(
                    th.sin() * ph.cos(),
                    th.sin() * ph.sin(),
                    th.cos(),
                ));
            }
        }
        positions.push(-Vec3::Z);
        let at = |i: usize, j: usize| (1 + (i - 1) * segs + j % segs) as u32;
        let south = positions.len() as u32 - 1;
        let mut indices = Vec::new();
        for j in 0..segs {
            indices.extend_from_slice(&[0, at(1, j), at(1, j + 1)]);
            indices.extend_from_slice(&[south, at(rings - 1, j + 1), at(rings - 1, j)]);
            for i in 1..rings - 1 {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                indices.extend_from_slice(&[a, b, c, a, c, d]);
            }
        }
        let mut m = TriangleMesh {
            texcoords: Vec::new(),
            positions,
            normals: Vec::new(),
            indices,
        };
        m.validate().unwrap();
        m.compute_smooth_normals();
        // Every normal within a degree of radial, and much nearer than a face normal.
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!(n.dot(*p) > 1.0f32.to_radians().cos(), "{p} {n}");
        }
        let worst_face = m
            .indices
            .chunks_exact(3)
            .map(|t| {
                let p = [t[0], t[1], t[2]].map(|i| m.positions[i as usize]);
                let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
                p.iter().map(|v| n.dot(*v)).fold(1.0f32, f32::min)
            })
            .fold(1.0f32, f32::min);
        assert!(worst_face < 5.0f32.to_radians().cos(), "{worst_face}");
    }

    #[test]
    fn load_mesh_goes_by_the_extension() {
        let dir = tempfile::tempdir().unwrap();
        let obj = dir.path().join("t.OBJ");
        std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let ply = dir.path().join("t.ply");
        std::fs::write(
            &ply,
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
             property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        )
        .unwrap();
        let a = TriangleMesh::load_mesh(&obj).unwrap();
        assert_eq!(a, TriangleMesh::load_mesh(&ply).unwrap());
        let e = TriangleMesh::load_mesh(&dir.path().join("t.stl"))
            .unwrap_err()
            .to_string();
        assert!(
            e.ends_with("t.stl: unknown mesh format: the file name must end in .obj or .ply"),
            "{e}"
        );
    }

    #[test]
    fn height_field_normals_follow_the_slope() {
        // z = 0.5 x: normal (-0.5, 0, 1) / |.|.
        let heights: Vec<f32> = (0..16).map(|k| 0.5 * (k % 4) as f32).collect();
        let m = TriangleMesh::height_field(&heights, 4, 4, [0.0, 0.0], [3.0, 3.0]).unwrap();
        assert_eq!(m.triangles(), 18);
        let want = Vec3::new(-0.5, 0.0, 1.0).normalize();
        assert!(m.normals.iter().all(|n| (*n - want).length() < 1e-5));
        assert!(TriangleMesh::height_field(&heights, 4, 3, [0.0, 0.0], [1.0, 1.0]).is_err());
    }

    #[test]
    fn validate_names_what_is_wrong() {
        let tri = TriangleMesh {
            texcoords: Vec::new(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: Vec::new(),
            indices: vec![0, 1, 2],
        };
        assert_eq!(tri.validate(), Ok(()));
        let with = |f: fn(&mut TriangleMesh)| {
            let mut m = tri.clone();
            f(&mut m);
            m.validate().unwrap_err().to_string()
        };
        assert_eq!(
            with(|m| m.indices.push(0)),
            "4 indices: not a multiple of 3"
        );
        assert_eq!(
            with(|m| m.indices[2] = 7),
            "index 7 out of range (3 vertices)"
        );
        assert_eq!(
            with(|m| m.normals = vec![Vec3::Z]),
            "1 normals for 3 vertices"
        );
        assert!(with(|m| m.positions[1].x = f32::NAN).ends_with("is not finite"));
        let e =
            TriangleMesh::height_field(&[0.0, 1.0, f32::INFINITY, 0.0], 2, 2, [0.0; 2], [1.0; 2]);
        assert_eq!(e.unwrap_err().to_string(), "height inf is not finite");
    }
}
