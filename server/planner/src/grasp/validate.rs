//! Whether a grasp database (an upload, say) is fit for a cell: every grasp
//! checked like the annotator's own output.

use super::AnnotationSettings;
use super::db::GraspDb;
use crate::cell::Cell;
use crate::math::{Pt3, Vec3, iso_from_wire};

/// Why a grasp database does not fit the cell.
#[derive(Debug, thiserror::Error)]
pub enum InvalidGrasps {
    #[error("no object `{0}`")]
    UnknownObject(String),
    #[error("gripper `{found}`, the cell has `{cell}`")]
    Gripper { found: String, cell: String },
    #[error("no grasps")]
    Empty,
    #[error(transparent)]
    Surface(#[from] crate::mesh::MeshError),
    /// The first grasp that fails, and how.
    #[error("grasp {grasp}: {why}")]
    Grasp { grasp: usize, why: String },
}

/// Checks `db` against `cell`: the gripper and object match, ids are positions,
/// widths within the stroke, contacts on the surface, the pair antipodal within
/// the annotator's friction cone, the TCP's y along the jaw.
pub fn validate(cell: &Cell, db: &GraspDb) -> Result<(), InvalidGrasps> {
    let section = cell.object(&db.object).ok_or_else(|| InvalidGrasps::UnknownObject(db.object.clone()))?;
    let gripper = &cell.spec.gripper;
    if db.gripper != gripper.name {
        return Err(InvalidGrasps::Gripper { found: db.gripper.clone(), cell: gripper.name.clone() });
    }
    if db.grasps.is_empty() {
        return Err(InvalidGrasps::Empty);
    }
    let stroke = gripper.stroke;
    // The annotator's own cone (pad friction over its safety factor), with a
    // little slack for the stored normals' rounding.
    let cone = (gripper.pad_friction / AnnotationSettings::default().friction_safety).atan() + 1e-6;
    let surface = crate::surface::Surface::new(&section.shape)?;
    for (i, g) in db.grasps.iter().enumerate() {
        let fail = |why: String| InvalidGrasps::Grasp { grasp: i, why };
        if g.id as usize != i {
            return Err(fail(format!("id {}", g.id)));
        }
        if !(g.width.is_finite() && g.width >= stroke[0] && g.width <= stroke[1]) {
            return Err(fail(format!("width {} outside the stroke", g.width)));
        }
        let [p, q] = g.contacts.map(Pt3::from);
        let [n, m] = g.normals.map(Vec3::from);
        for c in [&p, &q] {
            let d = surface.distance(c);
            // (A NaN distance fails too.)
            if d.abs().partial_cmp(&1e-4).is_none_or(|o| o.is_gt()) {
                return Err(fail(format!("contact {c:?} is {d} m off the surface")));
            }
        }
        if super::annotate::antipodal_quality(&p, &n, &q, &m, cone).is_none() {
            return Err(fail("contacts not antipodal within the friction cone".into()));
        }
        let jaw = iso_from_wire(&g.tcp).rotation * Vec3::y();
        if (q - p).normalize().cross(&jaw).norm() > 1e-3 {
            return Err(fail("the TCP's y is not along the jaw".into()));
        }
    }
    Ok(())
}
