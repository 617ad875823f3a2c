//! Triangle meshes read from STL and OBJ files, and their convex hulls.
//!
//! Robots and objects may come as meshes. This module owns reading them (with the
//! URDF `scale`), so that every other stage sees vertices in metres in the frame of
//! the link or object that owns them.

use std::path::{Path, PathBuf};

use crate::math::{Pt3, Vec3};

/// Why a mesh could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("mesh {path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },
    #[error("mesh {path}: not a valid OBJ file: {message}")]
    Obj { path: PathBuf, message: String },
    #[error("mesh {path}: unsupported extension (expected .stl or .obj)")]
    Extension { path: PathBuf },
    #[error("mesh {path}: has no triangles")]
    Empty { path: PathBuf },
    #[error("mesh {path}: vertex {index} is not finite")]
    NotFinite { path: PathBuf, index: usize },
}

/// An indexed triangle mesh, `f64`, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    pub vertices: Vec<Pt3>,
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Reads an STL (binary or ASCII) or OBJ file, multiplying every coordinate by
    /// `scale` (URDF meshes in millimetres carry `scale="0.001 0.001 0.001"`).
    pub fn load(path: &Path, scale: Vec3) -> Result<Self, MeshError> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
        let io = |error| MeshError::Io { path: path.to_owned(), error };
        let mut mesh = match ext.as_str() {
            "stl" => {
                let mut file = std::fs::File::open(path).map_err(io)?;
                let stl = stl_io::read_stl(&mut file).map_err(io)?;
                TriMesh {
                    vertices: stl
                        .vertices
                        .iter()
                        .map(|v| Pt3::new(v[0] as f64, v[1] as f64, v[2] as f64))
                        .collect(),
                    triangles: stl.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect(),
                }
            }
            "obj" => {
                let opts = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
                let (models, _) = tobj::load_obj(path, &opts)
                    .map_err(|e| MeshError::Obj { path: path.to_owned(), message: e.to_string() })?;
                let mut mesh = TriMesh { vertices: Vec::new(), triangles: Vec::new() };
                for model in models {
                    let base = mesh.vertices.len() as u32;
                    let m = model.mesh;
                    mesh.vertices.extend(
                        m.positions.chunks_exact(3).map(|c| Pt3::new(c[0] as f64, c[1] as f64, c[2] as f64)),
                    );
                    mesh.triangles
                        .extend(m.indices.chunks_exact(3).map(|c| [c[0] + base, c[1] + base, c[2] + base]));
                }
                mesh
            }
            _ => {
                return Err(MeshError::Extension { path: path.to_owned() });
            }
        };
        if mesh.triangles.is_empty() {
            return Err(MeshError::Empty { path: path.to_owned() });
        }
        for (index, v) in mesh.vertices.iter_mut().enumerate() {
            if !v.coords.iter().all(|c| c.is_finite()) {
                return Err(MeshError::NotFinite { path: path.to_owned(), index });
            }
            v.coords.component_mul_assign(&scale);
        }
        Ok(mesh)
    }

    /// The mesh as a parry triangle mesh (`f32`), for exact mesh-level queries.
    pub fn to_parry(&self) -> Option<parry3d::shape::TriMesh> {
        let v = self.vertices.iter().map(|p| crate::math::vec_to_parry(&p.coords)).collect();
        parry3d::shape::TriMesh::new(v, self.triangles.clone()).ok()
    }

    /// The convex hull of the vertices as a parry convex polyhedron (`f32`).
    pub fn convex_hull(&self) -> Option<parry3d::shape::ConvexPolyhedron> {
        let v: Vec<_> = self.vertices.iter().map(|p| crate::math::vec_to_parry(&p.coords)).collect();
        parry3d::shape::ConvexPolyhedron::from_convex_hull(&v)
    }
}
