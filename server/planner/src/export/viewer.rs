//! A plan as one self-contained HTML page with a three.js scene: the official
//! UR3 + Robotiq 2F-85 from their collision meshes (vertex-clustered to a few
//! millimetres so the page stays small), the table, the object, the trajectory
//! with play/pause and a time slider, the critical poses marked, the grip state
//! shown, and the goal pose as a ghost. three.js (r160, MIT, `assets/viewer/`)
//! and the scene are embedded: the page loads nothing from the network.
//!
//! Link poses are computed here, per frame, with the official assembly's own
//! kinematic tree (its finger linkage included: the `finger_joint` angle whose
//! pads stand at the frame's jaw width, found by bisection), so the page does no
//! kinematics and shows what the official model looks like at the plan's joints.
//! The page reads `#t=SECONDS` to open paused at a time (what the tests use).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::ExportError;
use super::replay::{Replay, Shape};
use crate::math::{Iso, Pt3, Vec3, iso_from_wire, iso_to_wire};
use crate::mesh::TriMesh;
use crate::robot::RobotModel;
use crate::robot::chain::Chain;
use crate::robot::fit;

/// three.js r160 (`build/three.min.js` from the npm package `three@0.160.1`).
const THREE: &str = include_str!("../../../../assets/viewer/three.min.js");
const PAGE: &str = include_str!("../../../../assets/viewer/viewer.html");

/// The official assembly, relative to the official assets directory.
const ASSEMBLY: &str = "assembly/ur3_robotiq_2f85.pick.urdf";

/// Vertex-clustering cell, metres: the meshes keep their shape at the scale a
/// viewer looks at them and lose most of their triangles.
const CLUSTER: f64 = 0.004;

/// The camera every page opens with (world frame, z up); the tests project with it.
pub const CAMERA: Camera = Camera { eye: [1.05, -0.85, 0.75], target: [0.3, 0.0, 0.08], fov_deg: 40.0 };

#[derive(Debug, Clone, Copy, Serialize)]
pub struct Camera {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    /// Vertical field of view.
    pub fov_deg: f64,
}

/// Where the official descriptions are: `REPOSE_OFFICIAL_ASSETS`, else the
/// repository's `assets/official`.
pub fn official_dir() -> PathBuf {
    std::env::var_os("REPOSE_OFFICIAL_ASSETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/official"))
}

#[derive(Serialize)]
struct LinkMesh {
    name: String,
    /// Vertices in the link frame, millimetres (integers keep the page small).
    positions: Vec<i32>,
    indices: Vec<u32>,
    colour: &'static str,
}

#[derive(Serialize)]
struct ViewFrame {
    t: f64,
    primitive: String,
    grip: String,
    width: f64,
    force: f64,
    /// Per mesh link: `[x, y, z, qw, qx, qy, qz]`.
    links: Vec<[f32; 7]>,
    object: [f32; 7],
}

#[derive(Serialize)]
struct Marker {
    label: String,
    object: [f32; 7],
}

#[derive(Serialize)]
struct SceneData<'a> {
    title: &'a str,
    /// The plan's margin over the uncertainty box, in words.
    robustness: &'a str,
    camera: Camera,
    table: &'a super::replay::Table,
    table_thickness: f64,
    object: &'a Shape,
    object_colour: &'static str,
    links: Vec<LinkMesh>,
    frames: Vec<ViewFrame>,
    critical: Vec<Marker>,
    goal: [f32; 7],
}

fn packed(iso: &Iso) -> [f32; 7] {
    let w = iso_to_wire(iso);
    [w.p[0], w.p[1], w.p[2], w.q[0], w.q[1], w.q[2], w.q[3]].map(|v| v as f32)
}

/// The official assembly: its tree, the links that have a mesh, and those meshes.
struct Assembly {
    chain: Chain,
    meshes: Vec<(usize, LinkMesh)>,
    finger: usize,
    arm: [usize; 6],
}

impl Assembly {
    fn load(dir: &Path, joints: &[String]) -> Result<Assembly, ExportError> {
        let file = dir.join(ASSEMBLY);
        let viewer = |message: String| ExportError::Viewer { path: file.display().to_string(), message };
        let chain = Chain::load(&file).map_err(|e| viewer(e.to_string()))?;
        let mut meshes = Vec::new();
        for (i, link) in chain.links.iter().enumerate() {
            let Some(urdf) = chain.urdf.links.iter().find(|u| u.name == link.name) else { continue };
            let Some(c) = urdf.collision.first() else { continue };
            let o = &c.origin;
            let origin =
                crate::math::iso_from_xyz_rpy([o.xyz[0], o.xyz[1], o.xyz[2]], [o.rpy[0], o.rpy[1], o.rpy[2]]);
            let mesh = match &c.geometry {
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let s = scale.map_or(Vec3::repeat(1.0), |s| Vec3::new(s[0], s[1], s[2]));
                    TriMesh::load(&chain.resolve_mesh(filename), s).map_err(|e| viewer(e.to_string()))?
                }
                urdf_rs::Geometry::Box { size } => box_mesh(Vec3::new(size[0], size[1], size[2])),
                _ => continue,
            };
            let (positions, indices) = cluster(&mesh, &origin);
            let colour = if link.name.contains("finger_pad") {
                "#3a3a3a"
            } else if i >= chain.link_index("tool0").unwrap_or(usize::MAX) {
                "#9a9ea6"
            } else {
                "#5b7fb8"
            };
            meshes.push((i, LinkMesh { name: link.name.clone(), positions, indices, colour }));
        }
        let var = |name: &str| chain.variable_index(name).ok_or_else(|| viewer(format!("no joint `{name}`")));
        let finger = var("finger_joint")?;
        let mut arm = [0; 6];
        for (k, j) in joints.iter().enumerate() {
            arm[k] = var(j)?;
        }
        Ok(Assembly { chain, meshes, finger, arm })
    }

    fn poses(&self, world_from_root: &Iso, joints: &[f64; 6], finger: f64, out: &mut Vec<Iso>) {
        let mut full = vec![0.0; self.chain.variables.len()];
        for k in 0..6 {
            full[self.arm[k]] = joints[k];
        }
        full[self.finger] = finger;
        self.chain.forward_from(world_from_root, |v| full[v], out);
    }
}

/// A box's twelve triangles.
fn box_mesh(size: Vec3) -> TriMesh {
    let h = size / 2.0;
    let s = |k: usize, b: usize| if k & b != 0 { 1.0 } else { -1.0 };
    let vertices = (0..8).map(|k| Pt3::new(h.x * s(k, 1), h.y * s(k, 2), h.z * s(k, 4))).collect();
    let triangles = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriMesh { vertices, triangles }
}

/// Vertex clustering: vertices in one `CLUSTER` cell merge into their mean,
/// triangles that collapse go. Positions in millimetres, in the link frame.
fn cluster(mesh: &TriMesh, origin: &Iso) -> (Vec<i32>, Vec<u32>) {
    let mut cell_of: HashMap<[i64; 3], u32> = HashMap::new();
    let mut sums: Vec<(Vec3, f64)> = Vec::new();
    let remap: Vec<u32> = mesh
        .vertices
        .iter()
        .map(|v| {
            let p = origin * v;
            let key = [p.x, p.y, p.z].map(|c| (c / CLUSTER).floor() as i64);
            *cell_of.entry(key).or_insert_with(|| {
                sums.push((Vec3::zeros(), 0.0));
                sums.len() as u32 - 1
            })
        })
        .collect();
    for (v, &k) in mesh.vertices.iter().zip(&remap) {
        let s = &mut sums[k as usize];
        s.0 += (origin * v).coords;
        s.1 += 1.0;
    }
    let positions = sums
        .iter()
        .flat_map(|(sum, n)| (sum / *n * 1000.0).iter().map(|c| c.round() as i32).collect::<Vec<_>>())
        .collect();
    let mut seen = std::collections::HashSet::new();
    let mut indices = Vec::new();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| remap[i as usize]);
        if a != b && b != c && a != c && seen.insert([a, b, c]) {
            indices.extend([a, b, c]);
        }
    }
    (positions, indices)
}

/// Jaw width of the official gripper at link poses `poses`: the gap between the
/// pads along the TCP's y.
fn jaw_width(poses: &[Iso], tcp_inv: &Iso, pads: &[(usize, Vec<Pt3>); 2]) -> f64 {
    let span = |(link, points): &(usize, Vec<Pt3>)| {
        let rel = tcp_inv * poses[*link];
        points
            .iter()
            .map(|p| (rel * p).y)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| (lo.min(y), hi.max(y)))
    };
    let (l, r) = (span(&pads[0]), span(&pads[1]));
    if l.0 > 0.0 { l.0 - r.1 } else { r.0 - l.1 }
}

/// The plan's critical poses as the viewer labels them: `(3) droop`.
pub fn critical_labels(plan: &crate::graph::Plan) -> Vec<(String, repose_proto::Pose)> {
    plan.critical()
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let what = s.primitive.map(|p| format!("{p:?}").to_lowercase()).unwrap_or_else(|| "start".into());
            (format!("({}) {what}", k + 1), s.object)
        })
        .collect()
}

/// The page for `replay`, with `critical` poses (label, object pose) marked.
pub fn html(
    cell: &crate::Cell,
    robot: &RobotModel,
    replay: &Replay,
    critical: &[(String, repose_proto::Pose)],
    (title, robustness): (&str, &str),
    official: &Path,
) -> Result<String, ExportError> {
    let joints = &cell.spec.robot.joints;
    let a = Assembly::load(official, joints)?;
    let viewer = |message: String| ExportError::Viewer {
        path: official.join(ASSEMBLY).display().to_string(),
        message,
    };
    let index = |name: &str| a.chain.link_index(name).ok_or_else(|| viewer(format!("no link `{name}`")));
    let (base, tool0) = (index("base")?, index("tool0")?);
    let pads = [index("left_inner_finger_pad")?, index("right_inner_finger_pad")?]
        .map(|l| (l, fit::collision_points(&a.chain, &a.chain.links[l].name).unwrap_or_default()));
    let mut zero = Vec::new();
    a.chain.forward(&vec![0.0; a.chain.variables.len()], &mut zero);
    let world_from_root = robot.world_from_base * zero[base].inverse();
    let flange_from_tcp = robot.flange_from_tcp;
    let mut poses = Vec::new();
    let width_at = |q: &[f64; 6], theta: f64, poses: &mut Vec<Iso>| {
        a.poses(&world_from_root, q, theta, poses);
        let tcp_inv = (poses[tool0] * flange_from_tcp).inverse();
        jaw_width(poses, &tcp_inv, &pads)
    };
    let frames = replay
        .frames
        .iter()
        .map(|f| {
            // The width falls as the finger joint closes (0 open, 0.8 shut).
            let (mut lo, mut hi) = (0.0, 0.8);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if width_at(&f.joints, mid, &mut poses) > f.width { lo = mid } else { hi = mid }
            }
            a.poses(&world_from_root, &f.joints, 0.5 * (lo + hi), &mut poses);
            ViewFrame {
                t: f.t,
                primitive: format!("{:?}", f.primitive).to_lowercase(),
                grip: format!("{:?}", f.grip).to_lowercase(),
                width: f.width,
                force: f.force,
                links: a.meshes.iter().map(|(i, _)| packed(&poses[*i])).collect(),
                object: packed(&iso_from_wire(&f.object)),
            }
        })
        .collect();
    let goal = replay.frames.last().map(|f| packed(&iso_from_wire(&f.object))).ok_or(ExportError::Empty)?;
    let scene = SceneData {
        title,
        robustness,
        camera: CAMERA,
        table: &replay.table,
        table_thickness: cell.spec.table.thickness,
        object: &replay.object.shape,
        object_colour: "#d2691e",
        links: a.meshes.into_iter().map(|(_, m)| m).collect(),
        frames,
        critical: critical
            .iter()
            .map(|(label, p)| Marker { label: label.clone(), object: packed(&iso_from_wire(p)) })
            .collect(),
        goal,
    };
    let data = serde_json::to_string(&scene)?;
    let mut page = String::with_capacity(THREE.len() + data.len() + PAGE.len());
    let (head, rest) =
        PAGE.split_once("/*THREE*/").ok_or_else(|| viewer("template has no /*THREE*/".into()))?;
    let (middle, tail) =
        rest.split_once("/*SCENE*/").ok_or_else(|| viewer("template has no /*SCENE*/".into()))?;
    let _ = write!(page, "{head}{THREE}{middle}{}{tail}", data.replace("</", "<\\/"));
    Ok(page)
}
