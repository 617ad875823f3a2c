//! Mesh objects: the vertices of an STL or OBJ file. A dynamic body in rapier needs a
//! convex shape to collide robustly, so the verifier simulates the mesh's convex hull
//! (a resting or held object touches the table and the pads on its hull anyway).

use std::path::Path;

use rapier3d::prelude::Vec3;

use crate::VerifyError;

pub fn vertices(path: &Path) -> Result<Vec<Vec3>, VerifyError> {
    let malformed = |reason: String| VerifyError::Malformed {
        field: "object.shape.path".into(),
        reason: format!("{}: {reason}", path.display()),
    };
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let points: Vec<Vec3> = match ext.as_str() {
        "stl" => {
            let mut file = std::fs::File::open(path).map_err(|e| malformed(e.to_string()))?;
            let mesh = stl_io::read_stl(&mut file).map_err(|e| malformed(e.to_string()))?;
            mesh.vertices.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect()
        }
        "obj" => {
            let (models, _) =
                tobj::load_obj(path, &tobj::LoadOptions::default()).map_err(|e| malformed(e.to_string()))?;
            models
                .iter()
                .flat_map(|m| m.mesh.positions.chunks_exact(3))
                .map(|p| Vec3::new(p[0], p[1], p[2]))
                .collect()
        }
        _ => return Err(malformed("a mesh must be .stl or .obj".into())),
    };
    if points.len() < 4 {
        return Err(malformed("fewer than four vertices".into()));
    }
    Ok(points)
}
