//! Plan requests and replies, and the typed errors a robot program matches on (in
//! the spirit of MoveIt's error codes).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::Pose;

/// The protocol version; a request of another version gets
/// [`PlanError::VersionMismatch`].
pub const PROTOCOL_VERSION: u16 = 6;

/// Which adjustments the planner may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, JsonSchema)]
pub enum Mode {
    /// Stable placements only: slides, lifted transfers, release and regrasp; no
    /// droop.
    RegraspOnly,
    /// One grasp throughout: slides and droops through bouquet poses, no release.
    DroopOnly,
    /// Every primitive (the default).
    #[default]
    Combined,
}

/// What a plan may use and what its reply carries. Every field has a default (a
/// JSON request may leave any out).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default)]
pub struct PlanOptions {
    /// Lifted transfers allowed.
    pub lift: bool,
    /// Keep the roll of an axisymmetric object (a cylinder with its COM on its
    /// axis) about its axis as given. By default any roll is accepted, since
    /// turning such an object about its axis changes nothing physical: the plan's
    /// poses are then at the roll the server's graph uses.
    pub strict_roll: bool,
    /// Plan the motion too (else the task level only).
    pub motion: bool,
    /// Re-searches allowed when a motion segment fails (the server caps it:
    /// `--max-researches`).
    pub max_researches: u32,
    /// Also draw the storyboard and the graph figure (SVG).
    pub pictures: bool,
    /// Replay the plan in the server's independent physics check (`repose-verify`,
    /// nominal figures) before answering; a plan that fails it is re-searched
    /// around its failing edge within `max_researches`, else `MotionFailed`.
    pub verify: bool,
    /// Also write the plan's 3D viewer page (`PlanResult::viewer_html`: one
    /// self-contained HTML file, about 1.5 MB).
    pub viewer: bool,
    /// Answer only a plan whose every step's mechanics hold over the cell's whole
    /// uncertainty box (pad friction and torsion, grip force, table friction,
    /// mass), each with the cell's `min_margin` to spare (default). `false`: plan
    /// at the nominal figures; [`PlanResult::robustness`] says how the plan fares
    /// over the box.
    pub robust: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            lift: true,
            strict_roll: false,
            motion: true,
            max_researches: 200,
            pictures: false,
            verify: false,
            viewer: false,
            robust: true,
        }
    }
}

/// Move `object` resting at `start` to `goal` (world poses of the object frame).
/// Only `version` is required in JSON: the rest has defaults (no scenario, mode
/// `Combined`, default options, a 10 s deadline).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlanRequest {
    /// The client's [`PROTOCOL_VERSION`]; another than the server's gets
    /// [`PlanError::VersionMismatch`].
    pub version: u16,
    /// A scenario the server knows by name: its object, poses, mode and options
    /// replace the request's own.
    #[serde(default)]
    pub scenario: Option<String>,
    /// The object's name in the cell (`stick`).
    #[serde(default)]
    pub object: String,
    /// Where the object rests now.
    #[serde(default)]
    pub start: Pose,
    /// Where it is to rest.
    #[serde(default)]
    pub goal: Pose,
    /// Which adjustments the plan may use.
    #[serde(default)]
    pub mode: Mode,
    /// What the plan may use and what the reply carries.
    #[serde(default)]
    pub options: PlanOptions,
    /// The reply must come within this many milliseconds of the server receiving
    /// the request, or it is [`PlanError::DeadlineExceeded`]. The server caps it
    /// (`repose-server serve --max-deadline-ms`, default 600 000).
    #[serde(default = "default_deadline_ms")]
    pub deadline_ms: u32,
}

fn default_deadline_ms() -> u32 {
    10_000
}

impl PlanRequest {
    /// Moves `object` from `start` to `goal` in `mode`: this protocol version,
    /// default options, a 10 s deadline.
    pub fn new(object: &str, start: Pose, goal: Pose, mode: Mode) -> PlanRequest {
        PlanRequest {
            version: PROTOCOL_VERSION,
            scenario: None,
            object: object.into(),
            start,
            goal,
            mode,
            options: PlanOptions::default(),
            deadline_ms: default_deadline_ms(),
        }
    }
}

impl PlanRequest {
    /// The server's built-in scenario `name`.
    pub fn scenario(name: &str) -> PlanRequest {
        PlanRequest {
            scenario: Some(name.into()),
            ..PlanRequest::new("", Pose::IDENTITY, Pose::IDENTITY, Mode::Combined)
        }
    }
}

/// One critical pose: the primitive that leads to it, the grasp, the object pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CriticalPose {
    /// `start`, `regrasp`, `slide`, `droop`, `release`, `lift`, `place`.
    pub primitive: String,
    /// The grasp's index in the object's grasp database; `None` while the object
    /// rests unheld (the start, or after a release).
    pub grasp: Option<u32>,
    /// The object's world pose (the identity while lifted: a lifted state has no
    /// resting pose).
    pub object: Pose,
}

/// What planning cost, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct PlanStats {
    /// Waiting in the server's queue.
    pub queued_ms: f64,
    /// Checking the ends and attaching them to the graph.
    pub connect_ms: f64,
    /// The search, and every re-search after a motion failure.
    pub search_ms: f64,
    /// The motion level over every try, the physics checks included.
    pub motion_ms: f64,
    /// From the request's arrival to its answer, the queue included.
    pub total_ms: f64,
    /// Re-searches after a motion segment or a physics check failed.
    pub researches: u32,
    /// Whether the plan passed the physics check before it was sent.
    pub verified: bool,
    /// The time the physics checks took, failed tries included.
    pub verify_ms: f64,
}

/// A plan: the task-level sequence, and with motion its trajectory and exports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PlanResult {
    /// The scenario's name, or `request`.
    pub name: String,
    /// The object planned for.
    pub object: String,
    /// The mode the plan was searched in.
    pub mode: Mode,
    /// The sum of the plan's edge costs (the cell's cost per primitive, and per
    /// metre of slide): unitless, what the search minimises.
    pub cost: f64,
    /// The primitives in order (slide runs merged).
    pub primitives: Vec<String>,
    /// The critical poses: the start, every state where the primitive or the
    /// grasp changes, and the goal.
    pub critical: Vec<CriticalPose>,
    /// Release–regrasp pairs.
    pub regrasps: u32,
    /// Runs of consecutive droops: one in-hand grasp change each.
    pub droop_runs: u32,
    /// Trajectory points (0 without motion).
    pub points: u32,
    /// The trajectory's duration, seconds (0 without motion).
    pub duration_s: f64,
    /// The `repose-replay/1` document (empty without motion).
    pub replay_json: String,
    /// The URScript program (empty without motion).
    pub urscript: String,
    /// The storyboard, SVG (empty unless [`PlanOptions::pictures`]).
    pub storyboard_svg: String,
    /// The graph figure, SVG (empty unless [`PlanOptions::pictures`]).
    pub graph_svg: String,
    /// The 3D viewer page, self-contained HTML (empty unless asked for).
    pub viewer_html: String,
    /// The arm's trajectory as ROS 2 `trajectory_msgs/JointTrajectory` (`None`
    /// without motion): what a ROS 2 bridge or a joint trajectory controller takes.
    /// The jaws' commands are in the replay and the URScript.
    pub joint_trajectory: Option<JointTrajectory>,
    /// The same motion cut wherever the gripper's command changes (empty without
    /// motion): what a robot program executes, a gripper command then a
    /// trajectory, step by step (`repose_msgs/msg/ReposeStep`).
    pub steps: Vec<ReposeStep>,
    /// How surely the plan's mechanics hold over the uncertainty box.
    pub robustness: Robustness,
    /// What planning cost, milliseconds.
    pub stats: PlanStats,
}

/// The least margin of a plan's mechanics over the cell's uncertainty box: every
/// criterion's `1 − demand / capacity` at its worst corner, the smallest over the
/// plan's steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Robustness {
    /// The smallest margin (0: at the limit; negative: fails at some corner; 1: a
    /// plan without mechanics to fail).
    pub margin: f64,
    /// The criterion it belongs to: `droops`, `soft hold`, `no jam`, `firm slide`,
    /// `lifted hold` or `payload`.
    pub criterion: String,
    /// Whether every step holds over the box with the cell's `min_margin` to spare.
    pub robust: bool,
    /// Where it was measured: `motion` (along the planned trajectory) or `task`
    /// (the graph edges' margins; the criterion is the edge's main one).
    pub level: String,
}

/// One stretch of a plan between two changes of the gripper's command: command the
/// jaws first, then follow `trajectory`, whose times start at 0. `repose_msgs/msg/ReposeStep`,
/// field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ReposeStep {
    /// The replay's primitive at the step's first point: `transit` or `depart`
    /// with the jaws open; `slide`, `droop`, `transfer` or `release` while held.
    pub primitive: String,
    /// The jaw opening, metres: the gripper's full stroke when open, the opening
    /// at contact when holding.
    pub gripper_position: f64,
    /// The force limit, newtons: each pad's normal force when holding (closed, or
    /// soft for a droop), 0 when open.
    pub gripper_max_effort: f64,
    /// The arm's motion over the step, with the jaws at this command.
    pub trajectory: JointTrajectory,
}

/// `trajectory_msgs/msg/JointTrajectory`, field for field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointTrajectory {
    /// A zero stamp and no frame.
    pub header: Header,
    /// The URDF joint names (`shoulder_pan_joint`, …).
    pub joint_names: Vec<String>,
    /// The way points, their times strictly increasing (points at the same
    /// instant are merged, as ROS requires).
    pub points: Vec<JointTrajectoryPoint>,
}

/// `std_msgs/msg/Header`: a zero stamp (start when received) and an empty frame
/// (joint positions need none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Header {
    /// Zero: start when received.
    pub stamp: RosTime,
    /// Empty.
    pub frame_id: String,
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`. Accelerations and efforts are
/// left empty (ROS: unspecified).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct JointTrajectoryPoint {
    /// Radians, in `joint_names` order.
    pub positions: Vec<f64>,
    /// Radians per second: the mean of the linear stretches on either side, zero
    /// at both ends.
    pub velocities: Vec<f64>,
    /// Empty.
    pub accelerations: Vec<f64>,
    /// Empty.
    pub effort: Vec<f64>,
    /// Since the trajectory's (or the step's) start.
    pub time_from_start: RosTime,
}

/// `builtin_interfaces/msg/Duration` (and `Time`): whole seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
pub struct RosTime {
    /// Whole seconds (floored: negative before 0).
    pub sec: i32,
    /// Nanoseconds past `sec`, below 10⁹.
    pub nanosec: u32,
}

impl RosTime {
    /// `t` seconds, to the nearest nanosecond.
    pub fn from_secs(t: f64) -> RosTime {
        let whole = t.floor();
        let nanosec = ((t - whole) * 1e9).round() as u32;
        // 0.9999999999 s rounds to a whole second.
        if nanosec >= 1_000_000_000 {
            RosTime { sec: whole as i32 + 1, nanosec: 0 }
        } else {
            RosTime { sec: whole as i32, nanosec }
        }
    }

    /// In seconds.
    pub fn as_secs(self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// Why there is no plan. The server keeps serving after every one of these.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema, thiserror::Error)]
pub enum PlanError {
    /// Undecodable, an unknown scenario, or a pose that is not finite or whose
    /// quaternion's norm is not 1 within 10⁻⁶.
    #[error("invalid request: {0}")]
    InvalidRequest(String),
    /// The request is of another protocol version than the server's.
    #[error("protocol version mismatch: server {server}, request {request}")]
    VersionMismatch {
        /// The server's [`PROTOCOL_VERSION`].
        server: u16,
        /// The request's `version`.
        request: u16,
    },
    /// A cell not served here. (No server sends it today: a query for a cell no
    /// server serves finds no queryable, and gets no reply at all.)
    #[error("unknown cell `{0}`")]
    UnknownCell(String),
    /// The cell has no such object: the object, then the cell's objects, comma
    /// separated (empty for a scenario's object).
    #[error("unknown object `{0}` (known: {1})")]
    UnknownObject(String, String),
    /// The start pose does not rest on the table (its lowest point within 3 mm of
    /// the top, over the table): the text says how far off (mm) or where it
    /// touches down.
    #[error("start pose not on the table: {0}")]
    StartNotOnTable(String),
    /// The goal pose does not rest on the table top, as for
    /// [`PlanError::StartNotOnTable`].
    #[error("goal pose not on the table: {0}")]
    GoalNotOnTable(String),
    /// The goal is tilted steeper than drooping reaches in this cell (its graph's
    /// highest bouquet pitch, 75° by default).
    #[error("goal pose out of range: {0}")]
    GoalOutOfRange(String),
    /// No grasp of the database reaches the object at the start: the text counts
    /// the grasps by the first check that rejects each.
    #[error("no reachable collision-free grasp at the start: {0}")]
    StartUnreachable(String),
    /// No grasp of the database reaches the object at the goal, explained as
    /// [`PlanError::StartUnreachable`].
    #[error("no reachable collision-free grasp at the goal: {0}")]
    GoalUnreachable(String),
    /// The graph has no path between the ends in this mode: the text says how
    /// many grasps reach each end and what the mode cannot do, and for a robust
    /// query with a nominal plan, that plan's weakest step.
    #[error("no path from start to goal in mode {0:?}: {1}")]
    NoPath(Mode, String),
    /// The task level found plans, but the motion level (or the physics check of
    /// [`PlanOptions::verify`]) rejected every one within the re-search budget:
    /// the step, its primitive and why.
    #[error("no feasible motion: {0}")]
    MotionFailed(String),
    /// Past the request's deadline: that deadline, milliseconds
    /// ([`PlanRequest::deadline_ms`]).
    #[error("deadline of {0} ms exceeded")]
    DeadlineExceeded(u32),
    /// Every worker is busy and every one of the server's queue places (the
    /// number) is taken: another server may have room.
    #[error("server busy: {0} requests queued")]
    ServerBusy(u32),
    /// The object is the cell's, but its graph is not ready yet (being loaded or
    /// built).
    #[error("the graph is not ready yet: {0}")]
    NotReady(String),
    /// The server failed: the planner panicked (the worker lives on), an export
    /// failed (a missing mesh or viewer asset), a precompute could not prepare an
    /// object, or the server is shutting down.
    #[error("internal error: {0}")]
    Internal(String),
    /// A request beyond the server's size limit, refused before decoding.
    #[error("request of {bytes} bytes exceeds the server's limit of {limit}")]
    TooLarge {
        /// The request's size, bytes.
        bytes: u64,
        /// The server's limit, bytes.
        limit: u64,
    },
}

impl PlanError {
    /// The variant's name, as a robot program's log or a bench groups answers by.
    pub fn kind(&self) -> &'static str {
        match self {
            PlanError::InvalidRequest(_) => "InvalidRequest",
            PlanError::VersionMismatch { .. } => "VersionMismatch",
            PlanError::UnknownCell(_) => "UnknownCell",
            PlanError::UnknownObject(..) => "UnknownObject",
            PlanError::StartNotOnTable(_) => "StartNotOnTable",
            PlanError::GoalNotOnTable(_) => "GoalNotOnTable",
            PlanError::GoalOutOfRange(_) => "GoalOutOfRange",
            PlanError::StartUnreachable(_) => "StartUnreachable",
            PlanError::GoalUnreachable(_) => "GoalUnreachable",
            PlanError::NoPath(..) => "NoPath",
            PlanError::MotionFailed(_) => "MotionFailed",
            PlanError::DeadlineExceeded(_) => "DeadlineExceeded",
            PlanError::ServerBusy(_) => "ServerBusy",
            PlanError::NotReady(_) => "NotReady",
            PlanError::Internal(_) => "Internal",
            PlanError::TooLarge { .. } => "TooLarge",
        }
    }
}

/// The answer to a plan query (`repose/<cell>/plan`, `…/servers/<id>/plan`).
pub type PlanReply = Result<PlanResult, PlanError>;

/// One object a cell's server plans for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObjectInfo {
    /// The object's name in the cell.
    pub name: String,
    /// The cell's gripper: the `<gripper>` of the object's grasp keys.
    pub gripper: String,
    /// Grasps in its database (0 until prepared).
    pub grasps: u32,
    /// The graph's digest, once built or loaded.
    pub graph: Option<String>,
    /// The grasp database was uploaded (a put), not the server's own annotation.
    pub uploaded_grasps: bool,
}

/// One server's answer on `repose/<cell>/objects`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ObjectList {
    /// The cell's name.
    pub cell: String,
    /// Every object of the cell, prepared or not, in the cell's order.
    pub objects: Vec<ObjectInfo>,
}

/// Have the grasp databases and graphs of `objects` (all of the cell's if empty)
/// ready to plan with: kept if already current, else loaded from the cache,
/// fetched from a peer or built. Progress goes out on `repose/<cell>/progress`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct PrecomputeRequest {
    /// [`PROTOCOL_VERSION`], as in [`PlanRequest::version`].
    pub version: u16,
    /// The objects' names; empty: all of the cell's.
    pub objects: Vec<String>,
}

impl PrecomputeRequest {
    /// A request of this protocol version for `objects`.
    pub fn new(objects: &[String]) -> PrecomputeRequest {
        PrecomputeRequest { version: PROTOCOL_VERSION, objects: objects.to_vec() }
    }
}

/// One object made ready by a [`PrecomputeRequest`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Prepared {
    /// The object's name.
    pub object: String,
    /// `already current`, `loaded from the cache`, `fetched from a peer`, `built`.
    pub source: String,
    /// How long making it ready took, seconds.
    pub seconds: f64,
    /// The graph's digest.
    pub graph: String,
    /// The graph's held nodes (the object at a pose in a grasp).
    pub held_nodes: u64,
    /// The graph's edges.
    pub edges: u64,
}

/// One server's answer to a [`PrecomputeRequest`]: every server of the cell
/// answers for itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Precomputed {
    /// The server's id (as in its liveliness token `repose/servers/<id>`).
    pub server: String,
    /// The objects, in the request's order.
    pub prepared: Vec<Prepared>,
}

/// One server's answer on `repose/<cell>/precompute`.
pub type PrecomputeReply = Result<Precomputed, PlanError>;

/// Progress of a long job (loading or building a grasp database or graph),
/// published on `repose/<cell>/progress`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Progress {
    /// The reporting server's id.
    pub server: String,
    /// The cell's name.
    pub cell: String,
    /// The object being made ready.
    pub object: String,
    /// `graph` (started) or `ready` (done).
    pub stage: String,
    /// Objects finished so far of this job (a precompute, or the server's
    /// start-up).
    pub done: u32,
    /// Objects in the job.
    pub total: u32,
    /// `preparing` at the start; when ready, where it came from: `already
    /// current`, `loaded from the cache`, `fetched from a peer`, `built`.
    pub detail: String,
    /// How long the object took, seconds (0 at the start).
    pub seconds: f64,
}

/// A grasp database resource: the file bytes (framed and digest-checked as on
/// disk), or why not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema, thiserror::Error)]
pub enum GraspError {
    /// The cell has no such object, or (a read) it is not prepared yet.
    #[error("no grasp database for `{0}`")]
    Unknown(String),
    /// A put without a file, or with one the server rejects: undecodable, for
    /// another object, failing the cell's checks, or no graph buildable over it.
    #[error("invalid grasp database: {0}")]
    Invalid(String),
    /// An upload beyond the server's limit, refused before decoding.
    #[error("upload of {bytes} bytes exceeds the server's limit of {limit}")]
    TooLarge {
        /// The upload's size, bytes.
        bytes: u64,
        /// The server's limit, bytes.
        limit: u64,
    },
    /// Anything else: a write sent to the read key or a read to the admin key,
    /// an unknown `op`, a failure to read, delete or rebuild.
    #[error("{0}")]
    Other(String),
}

/// The answer on `repose/grasps/…` and `repose/admin/grasps/…`.
pub type GraspReply = Result<GraspResource, GraspError>;

/// A grasp database as one server holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct GraspResource {
    /// The gripper's name.
    pub gripper: String,
    /// The object's name.
    pub object: String,
    /// Grasps in the database.
    pub grasps: u32,
    /// The database's digest: hex SHA-256 of what produced it, or for an upload
    /// `upload-` and that of its grasps. Its graph's digest covers it.
    pub digest: String,
    /// The database file (empty for put/delete acknowledgements).
    // One byte string rather than 845,000 one-byte elements (the same bytes in
    // bincode, the same array in JSON): a read took 0.35 s of serde calls, 0.03 s so.
    #[serde(with = "serde_bytes")]
    #[schemars(with = "Vec<u8>")]
    pub bytes: Vec<u8>,
}

/// A server's load and what it has served: published on
/// `repose/<cell>/servers/<id>/load` when it changes, answered on `…/status`.
/// Clients pick a server per plan query from these (power of two choices).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct ServerStatus {
    /// The server's id: its cell and Zenoh session id (`ur3-2f85-<zid>`).
    pub id: String,
    /// The cell it serves.
    pub cell: String,
    /// Worker threads: plans computed at once.
    pub workers: u32,
    /// Plans being computed now.
    pub in_flight: u32,
    /// Plans waiting for a worker.
    pub queued: u32,
    /// Plan queries answered since the server started (typed errors included).
    pub served: u64,
    /// The server process's resident memory, bytes (0 where the OS does not say).
    pub rss_bytes: u64,
}
