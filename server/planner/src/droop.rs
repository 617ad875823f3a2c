//! The kinematics of the paper's two table-contact motions, shared by the graph
//! (which checks an edge midway) and the motion level (which follows it densely):
//!
//! * a **droop** ([`DroopPath`]): the TCP moves on a line with its orientation kept
//!   while the object turns in the soft grasp about the jaw axis (TCP y through the
//!   grasp point) so that its lowest point stays on the table;
//! * a **pivot** ([`pivot_path`]): the grasp kept, the object turned rigidly about
//!   the horizontal line through its table contact (a slide across bouquet pitches).
//!
//! The forces that decide *whether* a droop happens are in [`crate::mechanics`].

use crate::collision::ObjectGeometry;
use crate::grasp::Grasp;
use crate::math::{Iso, Pt3, Rot, Vec3, interpolate};

/// Cells of a droop's in-hand angle range searched for the table contact.
const CELLS: usize = 48;

/// The root of `f` in `[a, c]`, where `f(a) = fa` and `f(c) = fc` differ in sign,
/// by the Illinois variant of regula falsi: superlinear on the smooth lowest-point
/// curve, and never leaving the bracket. To 1e-13 rad (well below the 1 µm the
/// motion level works to at a 0.3 m lever).
fn illinois(f: &impl Fn(f64) -> f64, mut a: f64, mut c: f64, mut fa: f64, mut fc: f64) -> f64 {
    let mut side = 0;
    for _ in 0..100 {
        if (c - a).abs() < 1e-13 {
            break;
        }
        let m = (a * fc - c * fa) / (fc - fa);
        let m = if m.is_finite() && m > a.min(c) && m < a.max(c) { m } else { 0.5 * (a + c) };
        let fm = f(m);
        // A picometre from the table top is on it.
        if fm.abs() < 1e-12 {
            return m;
        }
        if fm.signum() == fa.signum() {
            a = m;
            fa = fm;
            if side == -1 {
                fc *= 0.5;
            }
            side = -1;
        } else {
            c = m;
            fc = fm;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        }
    }
    0.5 * (a + c)
}

/// A droop from object pose `a` held by grasp `ga` to `c` held by `gb` (the next
/// grasp of `ga`'s rotation family, the TCP orientation the same at both ends).
#[derive(Debug, Clone, Copy)]
pub struct DroopPath {
    tcp_a: Iso,
    tcp_c: Iso,
    /// The object in the TCP frame at the start.
    tcp_from_object: Iso,
    /// The jaw axis' point (TCP frame): the contacts' midpoint, which may sit off
    /// the TCP along z.
    jaw_point: Pt3,
    /// The in-hand turn from `a` to `c` about TCP y, radians.
    pub phi_end: f64,
    range: (f64, f64),
}

impl DroopPath {
    /// `None` when the two grasps do not differ by a turn about the jaw axis.
    pub fn new(a: &Iso, c: &Iso, ga: &Grasp, gb: &Grasp) -> Option<DroopPath> {
        let (tcp_a, tcp_c) = (a * ga.object_from_tcp(), c * gb.object_from_tcp());
        let (fa, fc) = (tcp_a.inverse() * a, tcp_c.inverse() * c);
        let rel = fc * fa.inverse();
        let scaled = rel.rotation.scaled_axis();
        let phi_end = scaled.y;
        let jaw_point = fa * ga.grasp_point();
        if (scaled - Vec3::y() * phi_end).norm() > 1e-3 || (rel * jaw_point - jaw_point).norm() > 1e-4 {
            return None;
        }
        let span = phi_end.abs().max(1e-3);
        let range = (phi_end.min(0.0) - 0.5 * span, phi_end.max(0.0) + 0.5 * span);
        Some(DroopPath { tcp_a, tcp_c, tcp_from_object: fa, jaw_point, phi_end, range })
    }

    /// The TCP and the object at `s ∈ [0, 1]` of the way: the TCP interpolated, the
    /// in-hand angle solved (nearest the linear guess) so that the object's lowest
    /// point touches the table top `table_top`. `None`: no such angle.
    ///
    /// The angle range is cut into `CELLS` cells; the cells are visited outward
    /// from the guess's, each sampled at its ends once, and a cell whose ends
    /// straddle the table is refined (Illinois regula falsi). The walk stops once
    /// no unvisited cell can hold a root nearer the guess than the best found: the
    /// motion level calls this at every step of a droop, and the root is nearly
    /// always in the guess's own cell.
    pub fn at(&self, s: f64, object: &ObjectGeometry, table_top: f64) -> Option<(Iso, Iso)> {
        let tcp = interpolate(&self.tcp_a, &self.tcp_c, s);
        let j = self.jaw_point.coords;
        let fa = self.tcp_from_object;
        let pose = |phi: f64| {
            tcp * Iso::translation(j.x, j.y, j.z)
                * Iso::rotation(Vec3::y() * phi)
                * Iso::translation(-j.x, -j.y, -j.z)
                * fa
        };
        let f = |phi: f64| object.geometry.placed(&pose(phi)).lowest_point().z - table_top;
        let guess = s * self.phi_end;
        let (lo, hi) = self.range;
        let x = |k: usize| lo + (hi - lo) * k as f64 / CELLS as f64;
        let mut fs = [f64::NAN; CELLS + 1];
        let mut sample = |k: usize| {
            if fs[k].is_nan() {
                fs[k] = f(x(k));
            }
            fs[k]
        };
        let home = (((guess - lo) / (hi - lo) * CELLS as f64).floor().max(0.0) as usize).min(CELLS - 1);
        let gap = |c: usize| {
            let (a, b) = (x(c), x(c + 1));
            if guess < a {
                a - guess
            } else if guess > b {
                guess - b
            } else {
                0.0
            }
        };
        let mut best: Option<f64> = None;
        let keep = |root: f64, best: &mut Option<f64>| {
            if best.is_none_or(|r| (root - guess).abs() < (r - guess).abs()) {
                *best = Some(root);
            }
        };
        let (mut left, mut right) = (home as isize, home + 1);
        loop {
            // The nearer of the next cells on either side.
            let next = match (left >= 0, right < CELLS) {
                (false, false) => break,
                (true, false) => left as usize,
                (false, true) => right,
                (true, true) if gap(left as usize) <= gap(right) => left as usize,
                _ => right,
            };
            if best.is_some_and(|r| gap(next) > (r - guess).abs()) {
                break;
            }
            if next == right {
                right += 1;
            } else {
                left -= 1;
            }
            let (fa_, fc_) = (sample(next), sample(next + 1));
            // Touching without crossing (a flat object turned about a line on its
            // own axis only goes deeper either way): an end within 1 µm is a root.
            for (k, v) in [(next, fa_), (next + 1, fc_)] {
                if v.abs() <= 1e-6 {
                    keep(x(k), &mut best);
                }
            }
            if fa_.signum() != fc_.signum() {
                keep(illinois(&f, x(next), x(next + 1), fa_, fc_), &mut best);
            }
        }
        best.map(|phi| (tcp, pose(phi)))
    }
}

/// Where the table's normal force acts on the object at `pose`, one end on the
/// table: its lowest point; where a whole edge is lowest, on the edge at the far
/// side of the object's centre from the grasp point `grasp` (a droop pivots about
/// the far end), at the point nearest below the COM `com`: the pressure along a
/// resting edge shifts to where equilibrium needs it, within the edge.
pub fn table_contact(object: &ObjectGeometry, pose: &Iso, grasp: &Pt3, com: &Pt3) -> Pt3 {
    let placed = object.geometry.placed(pose);
    let low = placed.lowest_point();
    let centre = pose.translation.vector;
    let away = Vec3::new(centre.x - grasp.x, centre.y - grasp.y, 0.0);
    let Some(away) = away.try_normalize(1e-9) else { return low };
    // Tilts of a microradian towards the far side break the ties, and move a
    // unique lowest point by nothing that matters.
    let at_low = |p: Pt3| (p.z - low.z < 1e-5).then_some(p);
    let side = Vec3::new(-away.y, away.x, 0.0);
    let tilt = |d: Vec3| placed.support(&(-Vec3::z() + d * 1e-6));
    let Some(far) = at_low(tilt(away)) else { return low };
    match (at_low(tilt(away + side)), at_low(tilt(away - side))) {
        (Some(a), Some(b)) if (b - a).norm() > 1e-9 => {
            // The point of the edge a–b nearest the COM, horizontally.
            let ab = Vec3::new(b.x - a.x, b.y - a.y, 0.0);
            let t = (Vec3::new(com.x - a.x, com.y - a.y, 0.0).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            a + (b - a) * t
        }
        _ => far,
    }
}

/// The pitch of the object's long axis (local x) above the table, radians
/// (negative: its +x end lower).
pub fn pitch_of(pose: &Iso) -> f64 {
    (pose.rotation * Vec3::x()).z.clamp(-1.0, 1.0).asin()
}

/// `pose` turned about the horizontal line through `contact` across its long
/// axis, to pitch `to` (a pivot about the table contact). `None` when the axis is
/// vertical.
pub fn pitched(pose: &Iso, contact: &Pt3, to: f64) -> Option<Iso> {
    let u = pose.rotation * Vec3::x();
    let axis = nalgebra::Unit::try_new(u.cross(&Vec3::z()), 1e-9)?;
    let turn = Iso::from_parts(
        nalgebra::Translation3::from(contact.coords),
        Rot::from_axis_angle(&axis, to - pitch_of(pose)),
    ) * Iso::translation(-contact.x, -contact.y, -contact.z);
    Some(turn * pose)
}

/// The object path of a slide from `a` to `c` that keeps it on the table: moved
/// and turned about the vertical (`Ok(None)`: plain interpolation), or a pivot,
/// turned rigidly about a horizontal axis through its table contact (`Ok(Some)`:
/// the turn's centre). The centre is the fixed line of the rigid motion `a → c`
/// (the pseudo-inverse solves `(I − R) p = t` on the plane normal to the axis),
/// taken where it meets the object's lowest point at `a`.
pub fn pivot_centre(a: &Iso, c: &Iso, object: &ObjectGeometry) -> Result<Option<Pt3>, String> {
    let rel = c.rotation * a.rotation.inverse();
    if (rel * Vec3::z() - Vec3::z()).norm() < 1e-6 {
        return Ok(None);
    }
    let motion = c * a.inverse();
    let (axis, _) = rel.axis_angle().ok_or("a turn, not the identity")?;
    let m = nalgebra::Matrix3::identity() - rel.to_rotation_matrix().into_inner();
    let p0 = m
        .svd(true, true)
        .solve(&motion.translation.vector, 1e-9)
        .map_err(|e| format!("no fixed axis: {e}"))?;
    let low = object.geometry.placed(a).lowest_point().coords;
    Ok(Some((p0 + axis.into_inner() * (low - p0).dot(&axis)).into()))
}

/// The object at `s ∈ [0, 1]` of a slide from `a` to `c` (see [`pivot_centre`]).
pub fn pivot_path(a: &Iso, c: &Iso, centre: Option<Pt3>, s: f64) -> Iso {
    match centre {
        None => interpolate(a, c, s),
        Some(p) => {
            let r: Rot = (c.rotation * a.rotation.inverse()).powf(s);
            Iso::translation(p.x, p.y, p.z)
                * Iso::from_parts(Default::default(), r)
                * Iso::translation(-p.x, -p.y, -p.z)
                * a
        }
    }
}
