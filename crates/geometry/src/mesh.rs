//! Triangle meshes: loaded from Wavefront OBJ files or made from a
//! height field (terrain), with optional per-vertex normals.

use glam::Vec3;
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
        if let Some(&position) = self.positions.iter().find(|p| !p.is_finite()) {
            return Err(MeshError::NonFinite { position });
        }
        Ok(())
    }

    /// Loads every object of a Wavefront OBJ file into one mesh: `v` and `vn` records,
    /// `f` faces of three or more vertices (`v`, `v/vt`, `v//vn`, `v/vt/vn`, negative
    /// indices relative to the end), fan-triangulated; other records are ignored. Every
    /// malformed number, NaN, out-of-range index or zero-area face is an error naming
    /// the file and line (a hand-written reader for that reason: OBJ crates report
    /// neither).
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
        // Per emitted vertex: position index and normal index (if any).
        let mut corners: Vec<(u32, Option<u32>)> = Vec::new();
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
                        let _texture = f.next();
                        let vn = resolve(f.next(), file_normals.len(), "normal")?;
                        let key = (v, vn);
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
        let all_normals = corners.iter().all(|c| c.1.is_some());
        let mesh = TriangleMesh {
            positions: corners.iter().map(|c| positions[c.0 as usize]).collect(),
            normals: if all_normals {
                corners
                    .iter()
                    .map(|c| file_normals[c.1.unwrap_or(0) as usize])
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
            indices,
        })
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
