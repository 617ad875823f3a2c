//! The mechanics' unit tests: the formulas against hand-derived balances,
//! closed forms and the paper's numbers.

use super::*;

fn stick() -> Mechanics {
    let cell = Cell::builtin();
    let o = cell.object("stick").unwrap().clone();
    Mechanics::new(&cell, &o, MechanicsSettings::default())
}

/// A top grasp's pads on the stick: a 22 mm line, 5.5 mm uniform, cap √(11² + 4²) mm.
const TOP: PadTorsion = PadTorsion { uniform: 0.0055, cap: 0.011_705, extent: [0.011, 0.002] };

fn sample(l: f64, d: f64, t: f64) -> DroopSample {
    DroopSample { gx: l * t.cos(), gz: l * t.sin(), xm: d * t.cos(), torsion: TOP }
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
fn residual(w: f64, mu: f64, p: &DroopSample, up: bool, tau: f64, n: f64) -> f64 {
    // Contact at (−gx, −gz) from G; friction opposes the contact's sliding
    // (towards G when up: force away from G, i.e. −x).
    let f = if up { -mu * n } else { mu * n };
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
        let s = Mechanics::droop_state(&p, up, m.weight(), m.table_friction, 0.12).unwrap();
        let r = residual(m.weight(), m.table_friction, &p, up, 0.12, s.table_load);
        assert!(r.abs() < 1e-9, "up {up}: residual {r}");
    }
}

#[test]
fn a_cylinder_touches_a_flat_pad_along_its_clipped_axis() {
    let cell = Cell::builtin();
    let stick = cell.object("stick").unwrap();
    let g = &cell.spec.gripper;
    let pads = PadContact::new(&stick.shape, g.pad_size, g.pad_compliance);
    let strip = (2.0f64 * 0.016 * 0.0005).sqrt();
    assert!((strip - 0.004).abs() < 1e-12);
    // TCP at the stick's centre, jaw along object y; the axis at angle `a` to TCP x
    // in the pad plane: the TCP turned by −a about its y.
    let at = |a: f64, x: f64| {
        crate::math::Iso::translation(x, 0.0, 0.0) * crate::math::Iso::rotation(Vec3::y() * -a)
    };
    let line = |l: f64| PadTorsion { uniform: l / 4.0, cap: (l / 2.0).hypot(strip), extent: [0.0; 2] };
    let close =
        |t: PadTorsion, e: PadTorsion| (t.uniform - e.uniform).abs() < 1e-9 && (t.cap - e.cap).abs() < 1e-9;
    // Across the 22 mm pad, along its 37.5 mm, and on the 45° chord 22/cos 45°.
    for (a, l) in [
        (0.0, 0.022),
        (std::f64::consts::FRAC_PI_2, 0.0375),
        (std::f64::consts::FRAC_PI_4, 0.022 * 2f64.sqrt()),
    ] {
        let t = pads.torsion(&at(a, 0.0), 0.032);
        assert!(close(t, line(l)), "at {:.0}°: {t:?}, expected a {:.1} mm line", a.to_degrees(), l * 1e3);
    }
    // Across the pad the line reaches 11 mm along x and its strip 2 mm along z.
    let t = pads.torsion(&at(0.0, 0.0), 0.032);
    assert!((t.extent[0] - 0.011).abs() < 1e-9 && (t.extent[1] - strip / 2.0).abs() < 1e-9, "{t:?}");
    // The TCP 5 mm inside the stick's end: the line runs from the end to the pad's
    // far edge, 5 + 11 mm.
    let t = pads.torsion(&at(0.0, 0.328 - 0.005), 0.032);
    assert!(close(t, line(0.016)), "{t:?}");
}

#[test]
fn a_whole_pad_on_a_face_resists_by_its_mean_radius_up_to_its_corner() {
    // The duck-board held across its thickness well inside its face: each pad
    // presses with its whole 22 × 37.5 mm; the mean distance of a rectangle's
    // points from its centre, integrated in closed form, is 11.62 mm; the cap is
    // its half diagonal, 21.73 mm.
    let cell = Cell::builtin();
    let board = cell.object("duckboard").unwrap();
    let g = &cell.spec.gripper;
    let pads = PadContact::new(&board.shape, g.pad_size, g.pad_compliance);
    let mean_radius = |a: f64, b: f64| {
        let d = a.hypot(b);
        (2.0 * a * b * d + a.powi(3) * ((b + d) / a).ln() + b.powi(3) * ((a + d) / b).ln()) / (6.0 * a * b)
    };
    // Jaw along the board's z (its thickness).
    let tcp = crate::math::Iso::rotation(Vec3::x() * std::f64::consts::FRAC_PI_2);
    let t = pads.torsion(&tcp, 0.035);
    let mean = mean_radius(0.011, 0.01875);
    assert!((mean - 0.011617).abs() < 2e-5, "{mean}");
    assert!((t.uniform - mean).abs() < 0.02 * mean, "uniform {} vs {mean}", t.uniform);
    let corner = 0.011f64.hypot(0.01875);
    assert!(t.cap >= corner && t.cap < corner + 0.0005, "cap {} vs {corner}", t.cap);
    // Half the pad over the board's end: a smaller patch, less torsion.
    let over = crate::math::Iso::translation(0.375, 0.0, 0.0) * tcp;
    let half = pads.torsion(&over, 0.035);
    let expect = mean_radius(0.0055, 0.01875);
    assert!((half.uniform - expect).abs() < 0.03 * expect, "{} vs {expect}", half.uniform);
}

#[test]
fn a_round_surface_touches_a_pad_over_the_patch_the_rubber_yields_to() {
    // A 16 mm sphere pressed 0.5 mm into a flat pad: the cells within 0.5 mm of its
    // surface, a disc of radius √(2 R δ) = 4 mm; uniform pressure over a disc of
    // radius a resists with 2a/3 = 2.7 mm, its rim at a (the 2 mm cells blur both).
    let pads = PadContact::new(&crate::cell::ShapeSpec::Sphere { radius: 0.016 }, [0.022, 0.0375], 0.0005);
    let t = pads.torsion(&crate::math::Iso::identity(), 0.032);
    let a = (2.0f64 * 0.016 * 0.0005).sqrt();
    assert!((t.uniform - 2.0 * a / 3.0).abs() < 0.3 * a, "{t:?} against a = {a}");
    assert!(t.cap >= a * 0.8 && t.cap < a + 0.002, "{t:?} against a = {a}");
    assert!(t.cap > t.uniform);
}

#[test]
fn a_droop_near_the_com_is_refused_over_the_box_and_one_far_out_is_not() {
    let m = stick();
    // 10 cm beyond the COM, from 0.1 to 0.3 rad: the nominal pads (uniform 5.5 mm,
    // 0.9, 20 N: 0.198 N·m) yield to 0.27 N·m of gravity, but the stiffest corner's
    // (cap 11.7 mm, 1.17, 25 N: 0.685 N·m) beat the lightest stick's 0.24 N·m.
    let (l_near, l_far) = (0.328 + 0.10, 0.328 + 0.31);
    assert!(m.nominal().droop_possible(l_near, 0.328, (0.1, 0.3), 8, TOP));
    assert!(!m.droop_possible(l_near, 0.328, (0.1, 0.3), 8, TOP));
    // 31 cm out the stiffest pads need 0.685 of the lightest stick's 0.75 N·m.
    assert!(m.droop_possible(l_far, 0.328, (0.1, 0.3), 8, TOP));
    let samples: Vec<_> = (0..=8).map(|k| sample(l_near, 0.328, 0.1 + 0.025 * k as f64)).collect();
    let why = m.droop_force(&samples, true).unwrap_err();
    assert!(matches!(why, MechanicsFailure::WouldNotDroop { .. }), "{why}");
    assert!(why.to_string().contains("N·m of gravity torque about the jaws"), "{why}");
}

#[test]
fn the_droop_force_maximises_the_worst_margin() {
    let m = stick();
    // A long droop far out: the stiff pads want the least force, the weak pads'
    // hold the most; the chosen force's friction margin is the best of every
    // newton's (within the tie), the softest of those, its payload above the floor.
    for (l, up) in [(0.62, true), (0.55, false)] {
        let samples: Vec<_> = (0..=8).map(|k| sample(l, 0.328, 0.05 + 0.03 * k as f64)).collect();
        let (force, (margin, _)) = m.droop_best(&samples, up);
        let friction = |f: f64| m.droop_margins(&samples, up, f)[0].0.value;
        let best = (20..=235).map(|f| friction(f as f64)).fold(f64::MIN, f64::max);
        assert!(friction(force) >= best - 0.01, "up {up}: {force} N gives {} < {best}", friction(force));
        let softest = (20..=235).find(|&f| friction(f as f64) >= best - 0.01).unwrap();
        assert!(force <= softest as f64 + 1.0, "up {up}: {force} N, but {softest} N is as good");
        assert!(m.droop_margins(&samples, up, force)[1].0.value >= m.min_margin);
        assert!(margin.value <= friction(force) + 1e-12, "the margin reported is the least of all");
        assert!((m.soft_range[0]..=m.soft_range[1]).contains(&force));
    }
}

#[test]
fn every_criterion_is_worst_at_a_corner_the_box_visits() {
    // The box's margin is the least of the margins at each corner taken alone
    // (a box collapsed onto that corner's figures).
    let m = stick();
    let samples: Vec<_> = (0..=6).map(|k| sample(0.60, 0.328, 0.1 + 0.05 * k as f64)).collect();
    for up in [true, false] {
        let over_box = m.droop_margin(&samples, up, 30.0).0.value;
        let mut least = f64::MAX;
        for c in m.uncertainty.corners() {
            let u = Uncertainty {
                pad_friction: [c.pad_friction; 2],
                pad_torsion_low: 1.0,
                grip_force: [c.grip_force; 2],
                table_friction: [c.table_friction; 2],
                mass: [c.mass; 2],
            };
            // The corner's torsion lever, as a contact whose uniform figure it is.
            let r = if c.stiff_torsion { TOP.cap } else { m.uncertainty.pad_torsion_low * TOP.uniform };
            let at: Vec<_> = samples
                .iter()
                .map(|p| DroopSample { torsion: PadTorsion { uniform: r, cap: r, extent: TOP.extent }, ..*p })
                .collect();
            least = least.min(Mechanics { uncertainty: u, ..m }.droop_margin(&at, up, 30.0).0.value);
        }
        assert!((over_box - least).abs() < 1e-12, "up {up}: box {over_box} vs corners {least}");
    }
}

#[test]
fn drooping_stalls_high_and_jams_down_at_the_highest_table_friction() {
    let m = stick();
    // Grasp 8 mm from the far end: droops up from 5° to 12°...
    let samples: Vec<_> =
        (0..=8).map(|k| sample(0.64, 0.328, (5.0 + 7.0 * k as f64 / 8.0f64).to_radians())).collect();
    assert!(m.droop_force(&samples, true).is_ok());
    // ...but stalls past ~21°, where cos θ has shrunk the lightest stick's lever
    // (0.77 N·m cos θ) to the stiffest pads' 0.685 N·m with the margin.
    let stall = (0..900)
        .map(|k| k as f64 * 0.1f64.to_radians())
        .find(|&t| m.droop_force(&[sample(0.64, 0.328, t)], true).is_err())
        .unwrap();
    assert!((stall.to_degrees() - 20.8).abs() < 0.5, "stalls at {:.1}°", stall.to_degrees());
    // Down jams once tan θ reaches 1 / μ_t at μ_t × 1.3 (0.52: 62.5°).
    let mu = m.table_friction * m.uncertainty.table_friction[1];
    let jam = (1.0 / mu).atan();
    assert!(m.droop_force(&[sample(0.63, 0.328, 40f64.to_radians())], false).is_ok());
    let refused = m.droop_force(&[sample(0.63, 0.328, jam + 0.005)], false);
    assert!(matches!(&refused, Err(MechanicsFailure::Jams { .. })), "{refused:?}");
    assert!(
        m.nominal().droop_force(&[sample(0.63, 0.328, jam + 0.005)], false).is_ok(),
        "nominal μ_t jams later"
    );
}

#[test]
fn holding_lifted_depends_on_the_lever_at_the_weakest_grip() {
    let m = stick();
    // Weakest: μ 0.63, 176 N, lever 2.75 mm: 0.61 N·m against the heaviest stick's
    // 3.02 N × (1 + 2/9.81) per metre of lever.
    let load = m.mass * 1.1 * (G + m.settings.transfer_acceleration);
    let capacity = 2.0 * 0.9 * 0.7 * 235.0 * 0.75 * 0.5 * TOP.uniform;
    let limit = capacity / load;
    assert!(m.hold_margin(limit * 0.9, &TOP).is_ok());
    assert!(m.hold_margin(limit * 1.01, &TOP).is_err());
    assert!(m.nominal().hold_margin(limit * 1.01, &TOP).is_ok(), "nominal holds farther out");
    let cell = Cell::builtin();
    let board = Mechanics::new(&cell, cell.object("duckboard").unwrap(), MechanicsSettings::default());
    let face = PadTorsion { uniform: 0.0116, cap: 0.0217, extent: [0.011, 0.01875] };
    assert!(board.hold_margin(0.35, &face).is_err());
}

/// A slide's mechanics judged against the floor.
fn slide(
    m: &Mechanics,
    g: &Pt3,
    tcp: &Rot,
    com: &Pt3,
    c: &Pt3,
    flat: bool,
    t: &PadTorsion,
) -> Result<Margin, MechanicsFailure> {
    m.judge(m.slide_assess(g, tcp, com, c, flat, t))
}

#[test]
fn slide_drag_is_checked_in_its_worst_direction_at_the_weakest_grip() {
    let m = stick();
    // Flat stick along x, held from above 0.3 m from the COM, jaw along y:
    // the drag's moment about the vertical is in the pad plane.
    let (g, com, floor) = (Pt3::new(0.3, 0.0, 0.016), Pt3::new(0.0, 0.0, 0.016), Pt3::origin());
    let (jaw_y, jaw_z) =
        (Rot::identity(), Rot::from_axis_angle(&Vec3::x_axis(), std::f64::consts::FRAC_PI_2));
    assert!(slide(&m, &g, &jaw_y, &com, &floor, true, &TOP).is_ok());
    // Held from the side (jaw vertical): the same moment (the heaviest stick's
    // 3.02 N × 0.52 × 0.3 m = 0.47 N·m) is pad torsion: at the weakest grip
    // 0.61 N·m, it holds; with the 3 mm pads the grip only turns 0.35 N·m.
    assert!(slide(&m, &g, &jaw_z, &com, &floor, true, &TOP).is_ok());
    let small = PadTorsion { uniform: 0.003, cap: 0.006, extent: TOP.extent };
    assert!(slide(&m, &g, &jaw_z, &com, &floor, true, &small).is_err());
    assert!(slide(&m.nominal(), &g, &jaw_z, &com, &floor, true, &small).is_ok());
    // A payload too small for the hand's share.
    let small_arm = Mechanics { payload: 0.5, ..m };
    let c = Pt3::new(-0.3, 0.0, 0.0);
    let tilted =
        slide(&small_arm, &Pt3::new(0.3, 0.0, 0.3), &jaw_y, &Pt3::new(0.0, 0.0, 0.15), &c, false, &TOP);
    assert!(matches!(tilted, Err(MechanicsFailure::Payload { .. })), "{tilted:?}");
}

#[test]
fn a_droop_keeps_the_hand_share_within_the_payload() {
    let m = stick();
    let samples: Vec<_> = (0..=4).map(|k| sample(0.64, 0.328, (5.0 + 2.0 * k as f64).to_radians())).collect();
    assert!(m.droop_force(&samples, true).is_ok());
    // An arm rated for the gripper alone cannot carry the hand's share.
    let weak = Mechanics { payload: m.gripper_mass + 0.01, ..m };
    let r = weak.droop_force(&samples, true);
    assert!(matches!(r, Err(MechanicsFailure::Payload { .. })), "{r:?}");
}

#[test]
fn a_droop_down_with_the_com_beyond_the_grasp_needs_the_weakest_pads_to_hold_it() {
    // Going down the pads' torque raises the table's load: with the COM 5 cm
    // beyond the grasp (horizontally), N = (W (G_x − x_m) + τ)/(G_x − μ G_z) is
    // positive only while the weakest pads resist more than W · 0.05 m.
    let m = stick();
    let p = DroopSample { gx: 0.3, gz: 0.02, xm: 0.35, torsion: TOP };
    let f = m.droop_force(&[p], false).expect("a firmer soft grip droops it down").force;
    // Weakest: 0.63 × 0.75 F × 2 × 2.75 mm ≥ 1.1 W × 0.05 m / (1 − margin).
    let need = 1.1 * m.weight() * 0.05 / (1.0 - m.min_margin) / (2.0 * 0.63 * 0.75 * 0.5 * TOP.uniform);
    assert!(f >= need - 1.0, "{f} N, need {need:.1} N");
}
