//! Where a [`Planner`](super::Planner) keeps what it prepares between runs: a
//! [`Store`]. The planner asks it before annotating grasps or building a graph and
//! hands it what it made, so that every prepared object passes through
//! [`Planner::prepare_with`](super::Planner::prepare_with), whatever keeps it: a
//! server's disk cache and its peers, or nothing at all ([`NoStore`]).

use crate::graph::Graph;
use crate::grasp::db::GraspDb;

/// A store's own failure (a disk full, a permission), reported with what it was
/// storing.
pub type StoreError = Box<dyn std::error::Error + Send + Sync>;

/// What keeps grasp databases and graphs between runs.
pub trait Store {
    /// Where a stored graph came from (a cache, a peer), for the front-end to report.
    type Origin: Copy;

    /// The grasp database to plan `object` with, if the store has one.
    /// `own_digest` is the digest the planner's own annotation would carry with
    /// today's inputs: a store returns an own database only if it matches, and may
    /// return another kind (an upload) instead.
    fn grasps(&self, object: &str, own_digest: &str) -> Option<GraspDb>;

    /// Keeps a database the planner has just annotated.
    fn annotated(&self, db: &GraspDb) -> Result<(), StoreError>;

    /// The graph of this digest ([`crate::graph::build::graph_digest`]), if the
    /// store has one or can fetch one. A graph of another digest is never used.
    fn graph(&self, digest: &str) -> Option<(Graph, Self::Origin)>;

    /// Keeps a graph the planner has just built.
    fn built(&self, graph: &Graph) -> Result<(), StoreError>;
}

/// Keeps nothing: every object is annotated and built anew.
pub struct NoStore;

impl Store for NoStore {
    type Origin = ();

    fn grasps(&self, _: &str, _: &str) -> Option<GraspDb> {
        None
    }

    fn annotated(&self, _: &GraspDb) -> Result<(), StoreError> {
        Ok(())
    }

    fn graph(&self, _: &str) -> Option<(Graph, ())> {
        None
    }

    fn built(&self, _: &Graph) -> Result<(), StoreError> {
        Ok(())
    }
}
