//! Where the two flat pads touch the object, and how hard that contact resists
//! turning about the pad normal (the jaw axis): a grasp's soft-finger torsion levers.
//!
//! Under Coulomb friction a pad pressing with `F` resists a turn about its normal
//! with `μ_p ∫ p(r) r dA`: `μ_p F r` for a lever `r` that depends on how the
//! pressure is spread over the contact. Two figures bound it:
//!
//! * `uniform`: the pressure spread evenly, `r` = the contact's mean distance from
//!   its centroid. A line of length `L` gives `L / 4`; a whole 22 × 37.5 mm pad on a
//!   face 11.6 mm.
//! * `cap`: all the pressure at the contact's rim, `r` = its farthest point from the
//!   centroid: no pressure distribution over that contact resists with a longer
//!   lever, however stiff or worn the rubber is.
//!
//! The contacts, from the geometry of the object and the pad at the hand's pose:
//!
//! * a cylinder's side touches a flat pad along a line, the axis projected onto the
//!   pad and clipped by the pad's rectangle and the cylinder's ends. The line's
//!   length depends on the in-hand angle: 22 mm across the pad, 37.5 mm along it,
//!   up to 43.5 mm on the diagonal, so a droop's torsion changes as it turns. The
//!   rubber yields `δ` (`gripper.pad_compliance`) into a strip of half-width
//!   `√(2 R δ)` beside the line, which only the cap counts (`√((L/2)² + b²)`): the
//!   uniform figure stays the line's, the lower of the two;
//! * a box's face: the pad rectangle clipped to the face (a 12 × 20 grid of equal
//!   pad cells);
//! * a sphere, a mesh, an end face of a cylinder: the pad cells whose distance to
//!   the surface is within `δ`, the facets' patches as the rubber meets them.
//!
//! This module is the planner's own and shares no code with `repose-verify`, which
//! computes its contact from its own simulated pads: the two can disagree.

use crate::cell::ShapeSpec;
use crate::math::{Iso, Pt3, Vec3};
use crate::surface::Surface;

/// The torsion levers of both pads, the mean of the two, m: together they resist
/// `2 μ_p F r` about the jaw axis with `r` between `uniform` and `cap`; and how far
/// the pressure can shift across the contact to carry a moment about an axis in the
/// pad plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadTorsion {
    /// Uniform pressure over the contact: its mean distance from its centroid.
    pub uniform: f64,
    /// All pressure at the contact's rim: its farthest point from its centroid.
    pub cap: f64,
    /// The contact's half extents from its centroid along TCP x and z, m: a moment
    /// about TCP z (x) is carried up to `2 F extent[0]` (`2 F extent[1]`), the
    /// pressure all at one edge. A line has only its rubber strip across it, and
    /// that at half its width (the rubber may be harder than estimated).
    pub extent: [f64; 2],
}

/// Pad cells across the pad's width and along its length (about 2 mm each).
const CELLS: (usize, usize) = (12, 20);

/// How the object meets a flat pad.
#[derive(Debug, Clone)]
enum Form {
    Cylinder {
        radius: f64,
        length: f64,
    },
    Box {
        half: Vec3,
    },
    /// Any other surface: pad cells within the compliance of it.
    Surface(Surface),
}

/// The contact model of one object under the cell's pads.
#[derive(Debug, Clone)]
pub struct PadContact {
    form: Form,
    /// `[width along TCP x, length along TCP z]`, m.
    pad: [f64; 2],
    /// How far the rubber yields into the object, m.
    compliance: f64,
}

impl PadContact {
    /// The contact model of an object of `shape` under pads of `pad` size that yield
    /// `compliance`.
    pub fn new(shape: &ShapeSpec, pad: [f64; 2], compliance: f64) -> PadContact {
        let form = match shape {
            ShapeSpec::Cylinder { radius, length } => Form::Cylinder { radius: *radius, length: *length },
            ShapeSpec::Box { size } => Form::Box { half: Vec3::from(*size) / 2.0 },
            // (A mesh was read when the object's geometry was made, before any query.)
            other => {
                Form::Surface(Surface::new(other).expect("a sphere's or a loaded mesh's surface builds"))
            }
        };
        PadContact { form, pad, compliance }
    }

    /// The torsion levers of the pads of a hand at `object_from_tcp` (object frame),
    /// closed to `width` on the object.
    pub fn torsion(&self, object_from_tcp: &Iso, width: f64) -> PadTorsion {
        let per_pad = [-1.0, 1.0].map(|side| self.pad_torsion(object_from_tcp, side * width / 2.0));
        let mean = |f: fn(&PadTorsion) -> f64| 0.5 * (f(&per_pad[0]) + f(&per_pad[1]));
        PadTorsion {
            uniform: mean(|t| t.uniform),
            cap: mean(|t| t.cap),
            extent: [mean(|t| t.extent[0]), mean(|t| t.extent[1])],
        }
    }

    /// One pad, its face at TCP `y = y_pad`.
    fn pad_torsion(&self, object_from_tcp: &Iso, y_pad: f64) -> PadTorsion {
        match &self.form {
            Form::Cylinder { radius, length } => {
                let axis = object_from_tcp.rotation.inverse() * Vec3::x();
                // An end face presses on the pad when the axis is near the jaw axis.
                if axis.y.abs() > 0.5f64.sqrt() {
                    let r2 = radius * radius;
                    let l2 = length / 2.0;
                    return self.patch(object_from_tcp, y_pad, |q| {
                        q.y * q.y + q.z * q.z <= r2 && (q.x.abs() - l2).abs() <= self.compliance + 1e-9
                    });
                }
                self.line(object_from_tcp, *radius, *length)
            }
            Form::Box { half } => {
                // The face this pad presses on: the box axis nearest the jaw axis.
                let jaw = object_from_tcp.rotation * Vec3::y();
                let k = (0..3).max_by(|&i, &j| jaw[i].abs().total_cmp(&jaw[j].abs())).expect("three axes");
                let half = *half;
                self.patch(object_from_tcp, y_pad, move |q| {
                    (0..3).all(|i| i == k || q[i].abs() <= half[i] + 1e-9)
                })
            }
            Form::Surface(s) => {
                let delta = self.compliance;
                self.patch(object_from_tcp, y_pad, |q| s.distance(q) <= delta)
            }
        }
    }

    /// A cylinder's side on a flat pad: the axis projected onto the pad plane,
    /// clipped by the pad rectangle and the cylinder's ends.
    fn line(&self, object_from_tcp: &Iso, radius: f64, length: f64) -> PadTorsion {
        let tcp_from_object = object_from_tcp.inverse();
        let p0 = tcp_from_object * Pt3::origin();
        let d = tcp_from_object.rotation * Vec3::x();
        // Points of the axis p0 + s d, s in [−length/2, length/2], projected onto
        // the pad plane (TCP x, z) must lie within the pad.
        let [hw, hl] = self.pad.map(|x| x / 2.0);
        let mut range = [-length / 2.0, length / 2.0];
        for (p, v, h) in [(p0.x, d.x, hw), (p0.z, d.z, hl)] {
            if v.abs() < 1e-12 {
                if p.abs() > h {
                    range = [0.0, 0.0];
                }
                continue;
            }
            let (a, b) = ((-h - p) / v, (h - p) / v);
            range = [range[0].max(a.min(b)), range[1].min(a.max(b))];
        }
        let along = d.x.hypot(d.z);
        let l = (range[1] - range[0]).max(0.0) * along;
        let strip = (2.0 * radius * self.compliance).sqrt().min(radius);
        let (ux, uz) = if along > 1e-12 { (d.x.abs() / along, d.z.abs() / along) } else { (1.0, 0.0) };
        let extent = [ux * l / 2.0 + uz * strip / 2.0, uz * l / 2.0 + ux * strip / 2.0];
        PadTorsion { uniform: l / 4.0, cap: (l / 2.0).hypot(strip), extent }
    }

    /// A patch of pad cells: those whose point on the pad face (object frame) is
    /// in contact by `touches`.
    fn patch(&self, object_from_tcp: &Iso, y_pad: f64, touches: impl Fn(&Pt3) -> bool) -> PadTorsion {
        let (nu, nv) = CELLS;
        let [a, b] = self.pad;
        let cell = |k: usize, n: usize| (k as f64 + 0.5) / n as f64 - 0.5;
        let touch: Vec<[f64; 2]> = (0..nu)
            .flat_map(|i| (0..nv).map(move |j| [a * cell(i, nu), b * cell(j, nv)]))
            .filter(|&[u, v]| touches(&(object_from_tcp * Pt3::new(u, y_pad, v))))
            .collect();
        if touch.is_empty() {
            return PadTorsion { uniform: 0.0, cap: 0.0, extent: [0.0; 2] };
        }
        let n = touch.len() as f64;
        let c = touch.iter().fold([0.0, 0.0], |acc, p| [acc[0] + p[0] / n, acc[1] + p[1] / n]);
        let dist = |p: &[f64; 2]| (p[0] - c[0]).hypot(p[1] - c[1]);
        // The cells stand for squares of the pad: a patch's rim is half a cell out.
        let half_cell = 0.5 * (a / nu as f64).hypot(b / nv as f64);
        let reach = |k: usize| touch.iter().map(|p| (p[k] - c[k]).abs()).fold(0.0, f64::max);
        PadTorsion {
            uniform: touch.iter().map(dist).sum::<f64>() / n,
            cap: touch.iter().map(dist).fold(0.0, f64::max) + half_cell,
            extent: [reach(0), reach(1)],
        }
    }
}
