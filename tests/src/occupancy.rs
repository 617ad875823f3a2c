//! Whether two poses of an object are the same physical state, judged from the
//! space it fills, independently of the planner's symmetry code
//! (`graph::symmetry`): the points that mark its shape (a box's eight corners, a
//! cylinder's two axis ends) matched as sets, and its centre of mass.

use repose_planner::cell::{ObjectSection, ShapeSpec};
use repose_planner::math::{Iso, Pt3};

/// The largest distance, metres, from a marking point of `object` at `a` to the
/// nearest one at `b` (and back), and between its centres of mass.
pub fn apart(object: &ObjectSection, a: &Iso, b: &Iso) -> f64 {
    let marks: Vec<Pt3> = match &object.shape {
        ShapeSpec::Box { size } => (0..8)
            .map(|k| {
                let s = |bit: usize| if k & bit != 0 { 0.5 } else { -0.5 };
                Pt3::new(s(1) * size[0], s(2) * size[1], s(4) * size[2])
            })
            .collect(),
        ShapeSpec::Cylinder { length, .. } => {
            vec![Pt3::new(-length / 2.0, 0.0, 0.0), Pt3::new(length / 2.0, 0.0, 0.0)]
        }
        // A sphere is its centre; a mesh is taken as asymmetric (three frame points).
        ShapeSpec::Sphere { .. } => vec![Pt3::origin()],
        ShapeSpec::Mesh { .. } => vec![Pt3::origin(), Pt3::new(0.1, 0.0, 0.0), Pt3::new(0.0, 0.1, 0.0)],
    };
    let (pa, pb): (Vec<Pt3>, Vec<Pt3>) =
        (marks.iter().map(|m| a * m).collect(), marks.iter().map(|m| b * m).collect());
    let nearest = |p: &Pt3, set: &[Pt3]| set.iter().map(|q| (p - q).norm()).fold(f64::INFINITY, f64::min);
    let one_way = |x: &[Pt3], y: &[Pt3]| x.iter().map(|p| nearest(p, y)).fold(0.0, f64::max);
    let com = Pt3::from(object.com);
    one_way(&pa, &pb).max(one_way(&pb, &pa)).max((a * com - b * com).norm())
}
