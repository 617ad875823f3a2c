//! The mechanics' unit tests: the formulas against hand-derived balances,
//! closed forms and the paper's numbers.

use super::*;

fn stick() -> Mechanics {
    let cell = Cell::builtin();
    let o = cell.object("stick").unwrap().clone();
    Mechanics::new(&cell, &o, MechanicsSettings::default())
}

fn sample(l: f64, d: f64, t: f64) -> DroopSample {
    DroopSample { gx: l * t.cos(), gz: l * t.sin(), xm: d * t.cos() }
}

#[test]
fn vector_torque_is_weight_times_horizontal_lever() {
    // (0.3,0,0) × (0,0,−mg) = (0, 0.3 mg, 0).
    let t = gravity_torque(&Pt3::new(0.3, 0.0, 0.1), &Pt3::origin(), &Vec3::y(), 0.28);
    assert!((t - 0.3 * 0.28 * G).abs() < 1e-12);
    assert!(gravity_torque(&Pt3::new(0.3, 0.0, 0.0), &Pt3::origin(), &Vec3::x(), 0.28).abs() < 1e-12);
}

#[test]
fn eq1_per_pad_matches_the_vector_form_for_a_straight_grasp() {
    // φ = 0, no end-effector length: Eq. 1 is half of m g L sin θ.
    let (m, l, th) = (0.28, 0.3, 0.7f64);
    let vector = gravity_torque(&Pt3::new(l * th.sin(), 0.0, -l * th.cos()), &Pt3::origin(), &Vec3::y(), m);
    assert!((2.0 * paper_eq1(m, th, 0.0, l, 0.0) - vector).abs() < 1e-12);
}

#[test]
fn eq2_and_eq3_are_the_geometry_and_the_printed_eq3_is_not() {
    let (l, th, d) = (0.5f64, 20f64.to_radians(), 30f64.to_radians());
    let up = droop_height_change(l, th, d, true);
    assert!((up - (l * (th + d).sin() - l * th.sin())).abs() < 1e-15);
    let down = droop_height_change(l, th + d, d, false);
    assert!((down - up).abs() < 1e-15, "down from θ+Δ undoes up from θ");
    assert!((paper_eq3_as_printed(l, th + d, d) - down).abs() > 0.01);
}

#[test]
fn axis_angle_and_length_are_off_by_millimetres_on_the_stick() {
    let (r, s) = (0.016f64, 0.6f64);
    let (a0, a1) = (20f64.to_radians(), 50f64.to_radians());
    let height = |a: f64| s * a.sin() + r * a.cos();
    let truth = height(a1) - height(a0);
    let naive = droop_height_change(s, a0, a1 - a0, true);
    let (l, t0) = ((s * s + r * r).sqrt(), a0 + (r / s).atan());
    let exact = droop_height_change(l, t0, a1 - a0, true);
    assert!((exact - truth).abs() < 1e-12);
    assert!((naive - truth).abs() > 0.004, "naive error {:.4} m", naive - truth);
}

/// The moment balance about the grasp point, written out independently:
/// gravity at the COM, the table's normal force and sliding friction at the
/// contact, the pads' torque.
fn residual(m: &Mechanics, p: &DroopSample, up: bool, tau: f64, n: f64) -> f64 {
    let w = m.weight();
    // Contact at (−gx, −gz) from G; friction opposes the contact's sliding
    // (towards G when up: force away from G, i.e. −x).
    let f = if up { -m.table_friction * n } else { m.table_friction * n };
    let (cx, cz) = (-p.gx, -p.gz);
    let table = cx * n - cz * f; // r × F, y-up sign convention in the plane
    let gravity = (p.xm - p.gx) * -w;
    // The pads resist the turn: up, the object turns so that the table
    // end falls relative to the hand (positive table moment sense).
    table + gravity + if up { -tau } else { tau }
}

#[test]
fn droop_state_balances_moments_about_the_grasp() {
    let m = stick();
    for up in [true, false] {
        let p = sample(0.63, 0.328, 30f64.to_radians());
        let s = m.droop_state(&p, up, 0.12).unwrap();
        let r = residual(&m, &p, up, 0.12, s.table_load);
        assert!(r.abs() < 1e-9, "up {up}: residual {r}");
    }
}

#[test]
fn drooping_needs_margin_on_the_lever_stalls_high_and_jams_down() {
    let m = stick();
    // Grasp near the COM: no droop.
    assert!(!m.droop_possible(0.35, 0.328, 0.3, 0.5, 8));
    // 5.3 cm beyond the COM: gravity torque 0.146 N·m beats the nominal pads
    // (0.12 N·m at 20 N) but not pads twice as stiff: refused.
    let l = 0.328 + 0.053;
    let gamma = m.firm.torsional_friction;
    let nominal = m.droop_state(&sample(l, 0.328, 0.1), true, m.grip(20.0, gamma).torsional_capacity());
    assert!(nominal.is_some(), "droops at the nominal figure");
    assert!(!m.droop_possible(l, 0.328, 0.1, 0.3, 8), "but not with the margin");
    // Grasp at the far end: droops up from 20° to 50° at the softest force.
    let samples: Vec<_> =
        (0..=8).map(|k| sample(0.63, 0.328, (20.0 + 30.0 * k as f64 / 8.0f64).to_radians())).collect();
    assert_eq!(m.droop_force(&samples, true, gamma), Ok(m.soft_range[0]));
    // ...but stalls before 90°.
    let stall = (0..900)
        .map(|k| k as f64 * 0.1f64.to_radians())
        .find(|&t| m.droop_at(&[sample(0.63, 0.328, t)], true, 20.0, gamma).is_err())
        .unwrap();
    assert!(stall.to_degrees() > 55.0 && stall.to_degrees() < 89.0, "stalls at {:.1}°", stall.to_degrees());
    // Down jams once tan θ exceeds jam_margin / μ_t.
    let jam = (m.settings.jam_margin / m.table_friction).atan();
    assert!(m.droop_at(&[sample(0.63, 0.328, jam - 0.05)], false, 20.0, gamma).is_ok());
    assert!(matches!(
        m.droop_at(&[sample(0.63, 0.328, jam + 0.01)], false, 20.0, gamma),
        Err(MechanicsFailure::Jams { .. })
    ));
}

#[test]
fn holding_depends_on_the_lever() {
    let m = stick();
    let jaw = Vec3::y();
    let gamma = m.firm.torsional_friction;
    assert!(m.holds_lifted(&Pt3::new(0.02, 0.0, 0.0), &Pt3::origin(), &jaw, gamma).is_ok());
    assert!(!m.droops_free(&Pt3::new(0.02, 0.0, 0.0), &Pt3::origin(), &jaw, 20.0, gamma));
    // At the end, horizontal: 0.82 N·m × 2 against 1.41 N·m does not hold;
    // 0.1 m from the COM (0.27 N·m) does; a soft grip (0.12 N·m) droops.
    assert!(m.holds_lifted(&Pt3::new(0.30, 0.0, 0.0), &Pt3::origin(), &jaw, gamma).is_err());
    assert!(m.holds_lifted(&Pt3::new(0.10, 0.0, 0.0), &Pt3::origin(), &jaw, gamma).is_ok());
    assert!(m.droops_free(&Pt3::new(0.30, 0.0, 0.0), &Pt3::origin(), &jaw, 20.0, gamma));
    // Anywhere: the whole lever, not today's horizontal part.
    assert!(m.holds_lifted(&Pt3::new(0.0, 0.0, 0.30), &Pt3::origin(), &jaw, gamma).is_ok());
    assert!(m.holds_lifted_anywhere(&Pt3::new(0.0, 0.0, 0.30), &Pt3::origin(), gamma).is_err());
    let cell = Cell::builtin();
    let board = Mechanics::new(&cell, cell.object("duckboard").unwrap(), MechanicsSettings::default());
    assert!(board.holds_lifted(&Pt3::new(0.35, 0.0, 0.0), &Pt3::origin(), &jaw, 0.0105).is_err());
}

#[test]
fn a_whole_pad_on_a_face_resists_by_its_mean_radius() {
    // The duck-board held across its thickness well inside its face: each pad
    // presses with its whole 22 × 37.5 mm; the mean distance of a rectangle's
    // points from its centre, integrated in closed form, is 11.62 mm.
    let cell = Cell::builtin();
    let board = cell.object("duckboard").unwrap();
    // Mean |r| over the rectangle [-a,a]×[-b,b], d its half diagonal.
    let mean_radius = |a: f64, b: f64| {
        let d = a.hypot(b);
        (2.0 * a * b * d + a.powi(3) * ((b + d) / a).ln() + b.powi(3) * ((a + d) / b).ln()) / (6.0 * a * b)
    };
    let mean = mean_radius(0.011, 0.01875);
    assert!((mean - 0.011617).abs() < 2e-5, "{mean}");
    let tcp = crate::math::iso_to_wire(&crate::math::Iso::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, 0.0),
        nalgebra::UnitQuaternion::identity(),
    ));
    let g = Grasp {
        id: 0,
        family: 0,
        rotation: 0,
        tcp,
        width: 0.035,
        contacts: [[0.0, -0.0175, 0.0], [0.0, 0.0175, 0.0]],
        normals: [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]],
        lever: [0.0; 3],
        quality: 1.0,
    };
    // (The board's y is 0.33 m: the faces at y = ±0.0175 are not its faces;
    // turn the grasp so the jaw is along the board's z, its thickness.)
    let g = Grasp {
        tcp: crate::math::iso_to_wire(&crate::math::Iso::rotation(Vec3::x() * std::f64::consts::FRAC_PI_2)),
        contacts: [[0.0, 0.0, 0.0175], [0.0, 0.0, -0.0175]],
        normals: [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]],
        ..g
    };
    let gamma = pad_torsion(&cell, board, &g);
    assert!((gamma - 0.9 * mean).abs() < 0.03 * 0.9 * mean, "γ {gamma} vs {}", 0.9 * mean);
    // Half the pad over the board's end: a smaller patch, less torsion.
    let over = Grasp {
        tcp: crate::math::iso_to_wire(
            &(crate::math::Iso::translation(0.375, 0.0, 0.0) * crate::math::iso_from_wire(&g.tcp)),
        ),
        ..g.clone()
    };
    let half = pad_torsion(&cell, board, &over);
    let expect = 0.9 * mean_radius(0.0055, 0.01875);
    assert!((half - expect).abs() < 0.03 * expect, "γ {half} vs {expect}");
    // A cylinder: the cell's estimate.
    assert_eq!(
        pad_torsion(&cell, cell.object("stick").unwrap(), &g),
        cell.spec.gripper.pad_torsional_friction
    );
}

#[test]
fn slide_drag_is_checked_in_its_worst_direction() {
    let m = stick();
    let gamma = m.firm.torsional_friction;
    // Flat stick along x, held from above 0.3 m from the COM, jaw along y:
    // the drag's moment about the vertical (0.33 N·m) is in the pad plane.
    let (g, com, floor) = (Pt3::new(0.3, 0.0, 0.016), Pt3::new(0.0, 0.0, 0.016), Pt3::origin());
    let (jaw_y, jaw_z) =
        (Rot::identity(), Rot::from_axis_angle(&Vec3::x_axis(), std::f64::consts::FRAC_PI_2));
    assert!(m.slide_check(&g, &jaw_y, &com, &floor, true, gamma).is_ok());
    // Held from the side (jaw vertical): the same moment is pad torsion,
    // 0.33 N·m × 2 against 1.41 N·m: still holds; with pads a quarter as
    // torsionally stiff it would not.
    assert!(m.slide_check(&g, &jaw_z, &com, &floor, true, gamma).is_ok());
    assert!(m.slide_check(&g, &jaw_z, &com, &floor, true, gamma / 4.0).is_err());
    // A payload too small for the hand's share.
    let mut small = m;
    small.payload = 0.5;
    let c = Pt3::new(-0.3, 0.0, 0.0);
    let tilted =
        small.slide_check(&Pt3::new(0.3, 0.0, 0.3), &jaw_y, &Pt3::new(0.0, 0.0, 0.15), &c, false, gamma);
    assert!(matches!(tilted, Err(MechanicsFailure::Payload { .. })), "{tilted:?}");
}

#[test]
fn a_droop_keeps_the_hand_share_within_the_payload() {
    let m = stick();
    let gamma = m.firm.torsional_friction;
    let samples: Vec<_> =
        (0..=4).map(|k| sample(0.63, 0.328, (20.0 + 5.0 * k as f64).to_radians())).collect();
    assert!(m.droop_at(&samples, true, 20.0, gamma).is_ok());
    // An arm rated for the gripper alone cannot carry the hand's share.
    let weak = Mechanics { payload: m.gripper_mass + 0.01, ..m };
    assert!(matches!(weak.droop_at(&samples, true, 20.0, gamma), Err(MechanicsFailure::Payload { .. })));
}

#[test]
fn a_droop_down_with_the_com_beyond_the_grasp_searches_up_the_force_range() {
    // Going down the pads' torque raises the table's load: with the COM 5 cm
    // beyond the grasp (horizontally), N = (W (G_x − x_m) + τ/s)/(G_x − μ G_z) is
    // negative at the softest 20 N and positive once τ/s exceeds W · 0.05 m.
    let m = stick();
    let gamma = m.firm.torsional_friction;
    let p = DroopSample { gx: 0.3, gz: 0.1, xm: 0.35 };
    assert!(matches!(m.droop_at(&[p], false, 20.0, gamma), Err(MechanicsFailure::WouldNotDroop { .. })));
    let f = m.droop_force(&[p], false, gamma).expect("a firmer soft grip droops it down");
    let need = m.weight() * (p.xm - p.gx) * m.safety / (2.0 * gamma);
    assert!(f >= need && f <= need + m.settings.force_step + 1e-9, "{f} N, need {need:.1} N");
}
