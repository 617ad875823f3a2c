//! Validation of a parsed cell: every number finite and in its physical range,
//! quaternions unit, paths resolvable, meshes readable.

use std::path::Path;

use super::{Cell, CellError, ShapeSpec};
use crate::math::Vec3;
use crate::mesh::TriMesh;

/// Tolerance on `|q| = 1` for quaternions written in files (six decimals suffice).
const UNIT_QUATERNION_TOL: f64 = 1e-6;

struct Check<'a> {
    file: &'a Path,
}

impl Check<'_> {
    fn fail(&self, field: impl Into<String>, message: impl Into<String>) -> CellError {
        CellError::Invalid { file: self.file.to_owned(), field: field.into(), message: message.into() }
    }

    fn finite(&self, field: &str, v: &[f64]) -> Result<(), CellError> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(i) if v.len() > 1 => Err(self.fail(format!("{field}[{i}]"), "must be a finite number")),
            Some(_) => Err(self.fail(field, "must be a finite number")),
            None => Ok(()),
        }
    }

    fn positive(&self, field: &str, v: &[f64]) -> Result<(), CellError> {
        self.finite(field, v)?;
        match v.iter().position(|x| *x <= 0.0) {
            Some(i) if v.len() > 1 => {
                Err(self.fail(format!("{field}[{i}]"), format!("must be > 0, got {}", v[i])))
            }
            Some(_) => Err(self.fail(field, format!("must be > 0, got {}", v[0]))),
            None => Ok(()),
        }
    }

    fn range(&self, field: &str, v: f64, lo: f64, hi: f64) -> Result<(), CellError> {
        self.finite(field, &[v])?;
        if !(lo..=hi).contains(&v) {
            return Err(self.fail(field, format!("must lie in [{lo}, {hi}], got {v}")));
        }
        Ok(())
    }

    fn interval(&self, field: &str, v: [f64; 2], lo: f64, hi: f64) -> Result<(), CellError> {
        self.range(&format!("{field}[0]"), v[0], lo, hi)?;
        self.range(&format!("{field}[1]"), v[1], lo, hi)?;
        if v[0] > v[1] {
            return Err(self.fail(field, format!("lower bound {} exceeds upper bound {}", v[0], v[1])));
        }
        Ok(())
    }

    fn pose(&self, field: &str, p: &repose_proto::Pose) -> Result<(), CellError> {
        self.finite(&format!("{field}.p"), &p.p)?;
        self.finite(&format!("{field}.q"), &p.q)?;
        let n = p.q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > UNIT_QUATERNION_TOL {
            return Err(
                self.fail(format!("{field}.q"), format!("must be a unit quaternion [w, x, y, z], |q| = {n}"))
            );
        }
        Ok(())
    }

    /// Checks a shape and, for meshes, resolves the path against `dir` and reads it.
    fn shape(&self, field: &str, shape: &mut ShapeSpec, dir: &Path) -> Result<(), CellError> {
        match shape {
            ShapeSpec::Cylinder { radius, length } => {
                self.positive(&format!("{field}.radius"), &[*radius])?;
                self.positive(&format!("{field}.length"), &[*length])
            }
            ShapeSpec::Box { size } => self.positive(&format!("{field}.size"), size),
            ShapeSpec::Sphere { radius } => self.positive(&format!("{field}.radius"), &[*radius]),
            ShapeSpec::Mesh { path, scale } => {
                self.positive(&format!("{field}.scale"), &[*scale])?;
                let resolved = dir.join(&*path);
                TriMesh::load(&resolved, Vec3::repeat(*scale))
                    .map_err(|e| self.fail(format!("{field}.path"), e.to_string()))?;
                *path = resolved;
                Ok(())
            }
        }
    }
}

/// Validates `cell.spec` in place, resolving relative mesh paths against `dir`.
pub(super) fn resolve_and_check(cell: &mut Cell, dir: &Path) -> Result<(), CellError> {
    let c = Check { file: &cell.label };
    let s = &mut cell.spec;
    if s.name.trim().is_empty() {
        return Err(c.fail("name", "must not be empty"));
    }

    let r = &s.robot;
    if r.joints.len() != 6 {
        return Err(c.fail("robot.joints", format!("a UR arm has 6 joints, got {}", r.joints.len())));
    }
    c.pose("robot.base", &r.base)?;
    c.range("robot.payload", r.payload, 0.0, 1000.0)?;
    let dh = &r.ur_dh;
    c.finite("robot.ur_dh", &[dh.d1, dh.a2, dh.a3, dh.d4, dh.d5, dh.d6])?;

    let t = &s.table;
    c.finite("table.top_z", &[t.top_z])?;
    c.finite("table.center", &t.center)?;
    c.positive("table.size", &t.size)?;
    c.positive("table.thickness", &[t.thickness])?;
    c.range("table.friction", t.friction, 1e-3, 3.0)?;

    let g = &s.gripper;
    c.interval("gripper.stroke", g.stroke, 0.0, 0.5)?;
    c.positive("gripper.pad_size", &g.pad_size)?;
    c.interval("gripper.grip_force", g.grip_force, 0.0, 10_000.0)?;
    if g.grip_force[1] <= 0.0 {
        return Err(c.fail("gripper.grip_force[1]", "the maximum grip force must be > 0"));
    }
    c.range("gripper.pad_friction", g.pad_friction, 1e-3, 3.0)?;
    if g.pad_torsional_friction.is_some() {
        return Err(c.fail(
            "gripper.pad_torsional_friction",
            "is no longer read: the pads' torsion is computed from their contact with the object \
             (set gripper.pad_compliance, and the torsion's range in [mechanics.uncertainty])",
        ));
    }
    c.range("gripper.pad_compliance", g.pad_compliance, 0.0, 0.01)?;
    c.positive("gripper.mass", &[g.mass])?;
    c.pose("gripper.tcp", &g.tcp)?;
    let f = &g.finger;
    c.positive("gripper.finger.thickness", &[f.thickness])?;
    c.positive("gripper.finger.width", &[f.width])?;
    c.finite("gripper.finger.z_min", &[f.z_min])?;
    c.finite("gripper.finger.z_max", &[f.z_max])?;
    if f.z_min >= f.z_max {
        return Err(c.fail("gripper.finger", "z_min must be below z_max"));
    }
    if g.mass >= r.payload {
        return Err(
            c.fail("gripper.mass", format!("{} kg leaves no payload of the arm's {} kg", g.mass, r.payload))
        );
    }

    let m = &s.mechanics;
    if m.safety.is_some() {
        return Err(c.fail(
            "mechanics.safety",
            "is no longer read: every criterion now holds over the box [mechanics.uncertainty] \
             with mechanics.min_margin to spare",
        ));
    }
    c.range("mechanics.min_margin", m.min_margin, 0.0, 0.9)?;
    let u = &m.uncertainty;
    for (name, r) in [
        ("pad_friction", u.pad_friction),
        ("grip_force", u.grip_force),
        ("table_friction", u.table_friction),
        ("mass", u.mass),
    ] {
        c.interval(&format!("mechanics.uncertainty.{name}"), r, 0.01, 10.0)?;
        if r[0] > 1.0 || r[1] < 1.0 {
            return Err(c.fail(
                format!("mechanics.uncertainty.{name}"),
                "the range must hold 1 (the nominal figure)",
            ));
        }
    }
    c.range("mechanics.uncertainty.pad_torsion_low", u.pad_torsion_low, 0.01, 1.0)?;
    if let Some(f) = m.soft_force {
        c.interval("mechanics.soft_force", f, g.grip_force[0], g.grip_force[1])?;
    }

    for (i, o) in s.obstacles.iter_mut().enumerate() {
        let field = format!("obstacles[{i}]");
        c.pose(&format!("{field}.pose"), &o.pose)?;
        c.shape(&format!("{field}.shape"), &mut o.shape, dir)?;
    }
    if s.objects.is_empty() {
        return Err(c.fail("objects", "the cell names no object"));
    }
    for (i, o) in s.objects.iter_mut().enumerate() {
        let field = format!("objects[{i}]");
        if o.name.trim().is_empty() {
            return Err(c.fail(format!("{field}.name"), "must not be empty"));
        }
        c.shape(&format!("{field}.shape"), &mut o.shape, dir)?;
        c.positive(&format!("{field}.mass"), &[o.mass])?;
        c.finite(&format!("{field}.com"), &o.com)?;
        c.range(&format!("{field}.friction"), o.friction, 1e-3, 3.0)?;
        if let Some(mu) = o.table_friction {
            c.range(&format!("{field}.table_friction"), mu, 1e-3, 3.0)?;
        }
    }
    for (i, o) in s.objects.iter().enumerate() {
        if s.objects[..i].iter().any(|p| p.name == o.name) {
            return Err(c.fail(format!("objects[{i}].name"), format!("duplicate object name `{}`", o.name)));
        }
    }
    Ok(())
}
