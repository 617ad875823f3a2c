//! The one door into the planning core: a [`Planner`] is built once from a
//! [`Cell`] and owns the robot and collision models and, per object, the grasp
//! database and the regrasp + drooping graph ([`Prepared`]). Its methods speak
//! the problem's language: prepare an object, plan a query (task level, motion
//! level, re-search, a check of the result), export what was planned.
//!
//! Front-ends map their own types to and from these and do nothing else: the
//! Zenoh service (decode, deadline, queue, encode), the command-line tools, the
//! tests and the benches. Where an object's database and graph are kept between
//! runs (a disk cache, a peer) is the front-end's [`Store`]; the planner decides
//! whether what it holds is still valid and builds what it lacks
//! ([`Planner::prepare_with`]).

mod capability;
mod error;
mod export;
mod plan;
mod robustness;
mod store;

use std::collections::BTreeMap;
use std::sync::{Arc, RwLock};

pub use capability::ModeAnswer;
pub use error::{End, PlanError};
pub use plan::{PlanOutcome, PlanQuery, Robustness, Timings};
pub use store::{NoStore, Store, StoreError};

use crate::cell::Cell;
use crate::collision::{CollisionModel, CollisionSettings, ObjectGeometry};
use crate::graph::build::World;
use crate::graph::world::GraspFrame;
use crate::graph::{Graph, GraphError, GraphSettings};
use crate::grasp::AnnotationSettings;
use crate::grasp::db::GraspDb;
use crate::robot::RobotModel;

/// Why a [`Planner`] or a [`Prepared`] object could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    /// The cell's robot section and its URDF make no robot model
    /// ([`Planner::new`]).
    #[error("robot model: {0}")]
    Robot(#[from] crate::robot::RobotError),
    /// The collision model of the robot, table and obstacles ([`Planner::new`]),
    /// or the object's collision geometry ([`Prepared::new`]), could not be made.
    #[error("collision model: {0}")]
    Collision(#[from] crate::collision::CollisionError),
    /// The grasp database's digest could not be computed (an input that does not
    /// read), or annotating the grasps failed.
    #[error("grasps: {0}")]
    Grasps(#[from] crate::grasp::db::GraspDbError),
    /// The object is not in the cell, or its graph or the graph's digest could
    /// not be made.
    #[error(transparent)]
    Graph(#[from] GraphError),
    /// [`Prepared::new`] was given a database and a graph of different objects.
    #[error("the grasp database is of `{db}`, the graph of `{graph}`")]
    Mismatch {
        /// The database's object.
        db: String,
        /// The graph's object.
        graph: String,
    },
    /// The [`Store`] failed to keep what the planner had just annotated or built
    /// (the object is not installed).
    #[error("keeping the {what} of `{object}`: {source}")]
    Store {
        /// What it was keeping: `"grasp database"` or `"graph"`.
        what: &'static str,
        /// The object's name.
        object: String,
        /// The store's own error.
        source: StoreError,
    },
}

/// One object ready to plan with: its grasp database, its graph and its
/// collision geometry (made once: a mesh's hull is not recomputed per query).
pub struct Prepared {
    /// The grasps of the cell's gripper on the object (annotated, or from a store).
    pub db: GraspDb,
    /// The object's regrasp + drooping graph over `db`'s grasps, its search index
    /// built.
    pub graph: Graph,
    /// The object's collision geometry (convex: a mesh is replaced by its hull).
    pub geometry: ObjectGeometry,
    /// The grasps' frames for the cheap rejections ([`GraspFrame::of`] `db.grasps`).
    frames: Vec<GraspFrame>,
}

impl Prepared {
    /// An object from a database and a graph made elsewhere (a cache, a peer).
    pub fn new(planner: &Planner, db: GraspDb, graph: Graph) -> Result<Prepared, PrepareError> {
        if db.object != graph.object {
            return Err(PrepareError::Mismatch { db: db.object, graph: graph.object });
        }
        let section =
            planner.cell.object(&db.object).ok_or_else(|| GraphError::UnknownObject(db.object.clone()))?;
        let geometry = ObjectGeometry::from_section(section)?;
        // (A built graph's large arrays are in huge pages, and a decoded one's are
        // read into them: the search reads them at random.)
        // The search index (components, bounds) is built here, not by the first
        // query: that query would take 40 ms more (the duck-board's).
        graph.search_index();
        let frames = GraspFrame::of(&db.grasps);
        Ok(Prepared { db, graph, geometry, frames })
    }

    /// Annotates the grasps of `object` and builds its graph with the object's
    /// default settings ([`GraphSettings::for_object`]), keeping nothing.
    pub fn build(planner: &Planner, object: &str) -> Result<Prepared, PrepareError> {
        Ok(Self::from_store(planner, object, &NoStore)?.0)
    }

    /// The object from `store` where it holds a valid database and graph, annotated
    /// and built (and handed to the store) where not. The origin is `None` for a
    /// built graph. [`Planner::prepare_with`] also installs it.
    pub fn from_store<S: Store>(
        planner: &Planner,
        object: &str,
        store: &S,
    ) -> Result<(Prepared, Option<S::Origin>), PrepareError> {
        let section = planner.cell.object(object).ok_or_else(|| GraphError::UnknownObject(object.into()))?;
        let settings = GraphSettings::for_object(section);
        let annotation = AnnotationSettings::default();
        let own_digest = crate::grasp::db::digest(&planner.cell, object, &annotation)?;
        let db = match store.grasps(object, &own_digest) {
            Some(db) if db.object == object => db,
            _ => {
                let db =
                    GraspDb::build(&planner.cell, &planner.robot, &planner.collision, object, &annotation)?;
                store.annotated(&db).map_err(|source| PrepareError::Store {
                    what: "grasp database",
                    object: object.into(),
                    source,
                })?;
                db
            }
        };
        let digest = crate::graph::build::graph_digest(&planner.cell, &db.digest, object, &settings)?;
        let (graph, origin) = match store.graph(&digest) {
            Some((graph, origin)) if graph.digest == digest && graph.object == object => {
                (graph, Some(origin))
            }
            _ => {
                let graph =
                    crate::graph::build(&planner.cell, &planner.robot, &planner.collision, &db, &settings)?;
                store.built(&graph).map_err(|source| PrepareError::Store {
                    what: "graph",
                    object: object.into(),
                    source,
                })?;
                (graph, None)
            }
        };
        Ok((Self::new(planner, db, graph)?, origin))
    }
}

/// The planning core of one cell: see the module's documentation.
pub struct Planner {
    /// The cell it plans in: robot, gripper, table, mechanics, obstacles, objects.
    pub cell: Cell,
    /// The cell's arm: kinematic chain, base pose, joint and velocity limits, IK.
    pub robot: RobotModel,
    /// The cell's collision model: robot bodies, table and obstacles.
    pub collision: CollisionModel,
    objects: RwLock<BTreeMap<String, Arc<Prepared>>>,
}

impl Planner {
    /// The models of `cell`; no object prepared yet.
    pub fn new(cell: Cell) -> Result<Planner, PrepareError> {
        let robot = RobotModel::from_cell(&cell)?;
        let collision = CollisionModel::new(&cell, &robot, CollisionSettings::default())?;
        Ok(Planner { cell, robot, collision, objects: RwLock::new(BTreeMap::new()) })
    }

    /// Makes `prepared` the object's current state (replacing any): queries
    /// already running keep the one they started with.
    pub fn install(&self, prepared: Prepared) -> Arc<Prepared> {
        let prepared = Arc::new(prepared);
        let name = prepared.db.object.clone();
        self.objects.write().expect("objects lock").insert(name, prepared.clone());
        prepared
    }

    /// Builds `object` ([`Prepared::build`]) and installs it.
    pub fn prepare(&self, object: &str) -> Result<Arc<Prepared>, PrepareError> {
        Ok(self.install(Prepared::build(self, object)?))
    }

    /// Prepares `object` from what `store` keeps, annotating and building what it
    /// lacks or holds stale (a digest of other inputs), and installs it. The
    /// graph's origin in the store, `None` when it was built.
    pub fn prepare_with<S: Store>(
        &self,
        object: &str,
        store: &S,
    ) -> Result<(Arc<Prepared>, Option<S::Origin>), PrepareError> {
        let (prepared, origin) = Prepared::from_store(self, object, store)?;
        Ok((self.install(prepared), origin))
    }

    /// The digest a graph of `object` over `db` has: what a [`Store`] is asked for.
    pub fn graph_digest(&self, object: &str, db: &GraspDb) -> Result<String, PrepareError> {
        let section = self.cell.object(object).ok_or_else(|| GraphError::UnknownObject(object.into()))?;
        Ok(crate::graph::build::graph_digest(
            &self.cell,
            &db.digest,
            object,
            &GraphSettings::for_object(section),
        )?)
    }

    /// The object's current state, if prepared.
    pub fn prepared(&self, object: &str) -> Option<Arc<Prepared>> {
        self.objects.read().expect("objects lock").get(object).cloned()
    }

    /// Makes, in the background, the part of every installed object's A* table
    /// ([`crate::graph::pose_distances`]) no query has made yet: a server calls it
    /// once it serves, so that loading is not slowed by it and queries soon find
    /// every row made.
    pub fn fill_pose_tables(&self) {
        for prepared in self.objects.read().expect("objects lock").values() {
            let prepared = prepared.clone();
            rayon::spawn(move || prepared.graph.search_index().pose_distances.fill(&prepared.graph));
        }
    }

    /// The prepared objects' names.
    pub fn objects(&self) -> Vec<String> {
        self.objects.read().expect("objects lock").keys().cloned().collect()
    }

    /// The object, or why not: not in the cell, or not prepared.
    fn object(&self, object: &str) -> Result<Arc<Prepared>, PlanError> {
        self.prepared(object).ok_or_else(|| {
            let known: Vec<String> = self.cell.spec.objects.iter().map(|o| o.name.clone()).collect();
            if known.iter().any(|k| k == object) {
                PlanError::NotReady(object.into())
            } else {
                PlanError::UnknownObject { object: object.into(), known }
            }
        })
    }

    /// The world a query of `prepared` runs in, with the mechanics its graph
    /// was built with (a query's own slides and holds are judged as the graph's).
    fn world<'a>(&'a self, prepared: &'a Prepared) -> World<'a> {
        let mut world = World::with_geometry(
            &self.cell,
            &self.robot,
            &self.collision,
            prepared.geometry.clone(),
            (&prepared.db.grasps, std::borrow::Cow::Borrowed(&prepared.frames)),
            prepared.graph.settings.home,
        );
        if let Some(section) = self.cell.object(&prepared.db.object) {
            world.mechanics =
                crate::mechanics::Mechanics::new(&self.cell, section, prepared.graph.settings.mechanics);
        }
        world
    }
}
