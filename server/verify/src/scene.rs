//! The rapier world a replay is played in: a fixed table, the object as a dynamic
//! body, the hand as a kinematic body on the TCP, and two kinematic pad boxes that
//! follow the jaw width while the hand is open.

use rapier3d::prelude::*;

use crate::VerifyError;
use crate::model::Model;
use crate::replay::{Replay, Shape};

/// Bodies and colliders of one run.
pub struct Scene {
    pub world: PhysicsWorld,
    pub table: ColliderHandle,
    pub object: RigidBodyHandle,
    pub object_collider: ColliderHandle,
    pub hand: RigidBodyHandle,
    /// The pads on TCP +y and −y.
    pub pads: [(RigidBodyHandle, ColliderHandle); 2],
    /// The pad face, half width (TCP x) and half length (TCP z), m.
    pub pad_half: [f32; 2],
    pub pad_thickness: f32,
}

/// Sides of the prism a cylinder is simulated as.
const PRISM_SIDES: usize = 48;

/// The table slab's thickness: deep enough that nothing tunnels through it.
const TABLE_THICKNESS: f32 = 0.05;

impl Scene {
    pub fn build(replay: &Replay, model: &Model) -> Result<Scene, VerifyError> {
        let mut world = PhysicsWorld::new();
        let [gx, gy, gz] = replay.gravity.map(|g| g as f32);
        world.gravity = Vec3::new(gx, gy, gz);
        world.integration_parameters.dt = model.dt as f32;
        world.integration_parameters.friction_model = FrictionModel::Coulomb;
        world.integration_parameters.num_solver_iterations = 8;
        world.integration_parameters.contact_recycling = false;

        let t = &replay.table;
        let table_mu = (replay.object.friction * model.table_friction_scale) as f32;
        let (_, table) = world.insert(
            RigidBodyBuilder::fixed().translation(Vec3::new(
                t.center[0] as f32,
                t.center[1] as f32,
                t.top_z as f32 - TABLE_THICKNESS / 2.0,
            )),
            ColliderBuilder::cuboid(t.size[0] as f32 / 2.0, t.size[1] as f32 / 2.0, TABLE_THICKNESS / 2.0)
                .friction(table_mu)
                .friction_combine_rule(CoefficientCombineRule::Average),
        );

        let mass = (replay.object.mass * model.mass_scale) as f32;
        let shape = object_collider(replay)?
            .friction(table_mu)
            .friction_combine_rule(CoefficientCombineRule::Average)
            .density(0.0)
            .build();
        let [cx, cy, cz] = replay.object.com.map(|c| c as f32);
        let props = mass_properties(&replay.object.shape, &shape, mass, Vec3::new(cx, cy, cz));
        let start = replay.frames[0].object.to_pose();
        let object = world.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(start)
                .additional_mass_properties(props)
                .ccd_enabled(true)
                .can_sleep(false),
        );
        let object_collider = world.insert_collider(shape, Some(object));

        let (tcp, width) = replay.tcp_at(replay.frames[0].t);
        let hand = world.insert_body(RigidBodyBuilder::kinematic_position_based().pose(tcp));
        let [pw, pl] = replay.pad_size().map(|s| s as f32 / 2.0);
        let thickness = model.pad_thickness as f32;
        let pads = [1.0f32, -1.0].map(|side| {
            let body = world.insert_body(RigidBodyBuilder::kinematic_position_based().pose(pad_pose(
                tcp,
                width as f32,
                side,
                thickness,
            )));
            let collider = world.insert_collider(
                ColliderBuilder::cuboid(pw, thickness / 2.0, pl).friction(model.pad_friction as f32),
                Some(body),
            );
            (body, collider)
        });
        Ok(Scene {
            world,
            table,
            object,
            object_collider,
            hand,
            pads,
            pad_half: [pw, pl],
            pad_thickness: thickness,
        })
    }

    /// Moves the hand and the pads to the TCP pose and jaw width of the next step.
    pub fn drive_hand(&mut self, mut tcp: Pose, width: f32) {
        // Keep the quaternion's sign continuous: rapier derives the kinematic hand's
        // velocity from the pose change, and q → -q would read as a full turn.
        if self.hand_pose().rotation.dot(tcp.rotation) < 0.0 {
            tcp.rotation = -tcp.rotation;
        }
        self.world.bodies[self.hand].set_next_kinematic_position(tcp);
        for (side, (body, _)) in [1.0f32, -1.0].into_iter().zip(self.pads) {
            self.world.bodies[body].set_next_kinematic_position(pad_pose(
                tcp,
                width,
                side,
                self.pad_thickness,
            ));
        }
    }

    /// Turns the pad boxes' collisions off while a grasp holds the object (the grasp
    /// is modelled by friction joints, see [`crate::grasp`]) and on when the hand opens.
    pub fn set_pads_solid(&mut self, solid: bool) {
        for (_, collider) in self.pads {
            self.world.colliders[collider].set_enabled(solid);
        }
    }

    pub fn object_pose(&self) -> Pose {
        *self.world.bodies[self.object].position()
    }

    /// The object's mass and largest principal moment of inertia.
    pub fn inertia(&self) -> [f32; 2] {
        let props = self.world.bodies[self.object].mass_properties().local_mprops;
        [props.mass(), props.principal_inertia().max_element()]
    }

    pub fn hand_pose(&self) -> Pose {
        *self.world.bodies[self.hand].position()
    }

    /// The deepest overlap between the object and `other`, m (0 when apart), and
    /// whether they touch (a contact within `touch` of the surface).
    pub fn contact_with(&self, other: ColliderHandle, touch: f32) -> (f32, bool) {
        let Some(pair) = self.world.narrow_phase.contact_pair(self.object_collider, other) else {
            return (0.0, false);
        };
        let mut depth = 0.0f32;
        let mut touching = false;
        for manifold in pair.manifolds() {
            for point in &manifold.points {
                depth = depth.max(-point.dist);
                touching |= point.dist <= touch;
            }
        }
        (depth, touching)
    }
}

/// A pad box's pose: its face at `width / 2` from the TCP along ±y, centred on the
/// TCP's x and z.
fn pad_pose(tcp: Pose, width: f32, side: f32, thickness: f32) -> Pose {
    let offset = Vec3::new(0.0, side * (width / 2.0 + thickness / 2.0), 0.0);
    tcp * Pose::from_translation(offset)
}

/// The object's inertia in the object frame, about its COM: closed forms for the
/// cylinder and the box (uniform density), the hull's own for a mesh.
fn mass_properties(shape: &Shape, collider: &Collider, mass: f32, com: Vec3) -> MassProperties {
    let inertia = match *shape {
        Shape::Cylinder { radius, length } => {
            let (r2, l2) = ((radius * radius) as f32, (length * length) as f32);
            let side = mass * (3.0 * r2 + l2) / 12.0;
            Vec3::new(mass * r2 / 2.0, side, side)
        }
        Shape::Box { size } => {
            let [x2, y2, z2] = size.map(|s| (s * s) as f32);
            Vec3::new(mass * (y2 + z2) / 12.0, mass * (x2 + z2) / 12.0, mass * (x2 + y2) / 12.0)
        }
        Shape::Mesh { .. } => {
            let mut props = collider.shape().mass_properties(1.0);
            props.set_mass(mass, true);
            return MassProperties::with_principal_inertia_frame(
                com,
                mass,
                props.principal_inertia(),
                props.principal_inertia_local_frame,
            );
        }
    };
    MassProperties::new(com, mass, inertia)
}

/// The object's collider in the object frame (long axis local x, origin at the
/// geometric centre).
fn object_collider(replay: &Replay) -> Result<ColliderBuilder, VerifyError> {
    Ok(match &replay.object.shape {
        // A 48-sided prism rather than rapier's cylinder: a round cylinder on a box
        // gains energy in rapier 0.36 (rolling at rest accelerates it, ~2.6 rad/s²),
        // and a prism this fine is within 0.04 mm of the round surface.
        Shape::Cylinder { radius, length } => {
            let (r, h) = (*radius as f32, *length as f32 / 2.0);
            let points: Vec<Vec3> = (0..PRISM_SIDES)
                .flat_map(|k| {
                    let a = 2.0 * std::f32::consts::PI * k as f32 / PRISM_SIDES as f32;
                    [-h, h].map(|x| Vec3::new(x, r * a.cos(), r * a.sin()))
                })
                .collect();
            ColliderBuilder::convex_hull(&points).expect("a prism has volume")
        }
        Shape::Box { size } => {
            ColliderBuilder::cuboid(size[0] as f32 / 2.0, size[1] as f32 / 2.0, size[2] as f32 / 2.0)
        }
        Shape::Mesh { path } => {
            let file = replay.dir.join(path);
            let points = crate::mesh::vertices(&file)?;
            ColliderBuilder::convex_hull(&points).ok_or_else(|| VerifyError::Malformed {
                field: "object.shape.path".into(),
                reason: format!("{}: the mesh has no volume", file.display()),
            })?
        }
    })
}
