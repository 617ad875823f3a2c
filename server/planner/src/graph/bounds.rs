//! The A* heuristic of a query's search: lower bounds on the cost from a vertex
//! to the goal, each derived from what every edge must pay, combined so that the
//! whole never overestimates and obeys the triangle inequality on every edge (the
//! first goal popped is optimal, as with Dijkstra).
//!
//! * **distance**: moving the object frame costs at least the graph's lowest
//!   cost per metre ([`super::index::SearchIndex::rate`]);
//! * **shape**: every pitch step between a pose and the goal's takes a droop or
//!   a pivot, and every yaw step a turning slide (the two edge sets are apart, so
//!   the bounds add);
//! * **moving**: the object's moving edges from a node's pose into the goal's
//!   near poses cost at least the pose graph's least cost
//!   ([`super::pose_distances`]), which counts translation, yaw and pitch
//!   together, where the distance and shape bounds each see some of them (the
//!   bound takes the largest of the three);
//! * **grasp class**: a node whose class holds no goal grasp must release and
//!   regrasp first, as many times as its class is class changes from the
//!   goal's ([`super::regrasps`]); a released node must take a grasp. Releases
//!   and takes neither move the object nor turn it, and every other edge keeps
//!   the class, so this bound adds to the others (a lift keeps the class too:
//!   the cap applies to the rest);
//! * **lift cap**: where lifts are allowed, lift + place carry the object
//!   anywhere, so no bound exceeds a transfer;
//! * **components**: a node outside every component that holds a goal entry never
//!   reaches the goal (infinite).

use super::index::{self, EdgeFilter, SearchIndex};
use super::mode::Mode;
use super::node_set::NodeSet;
use super::query::Query;
use super::regrasps::{ClassDistances, NEVER};
use super::terminal::GOAL;
use crate::math::Vec3;

pub(super) struct Bounds<'q> {
    query: &'q Query<'q>,
    index: &'q SearchIndex,
    filter: EdgeFilter,
    /// Graph nodes are below `n`; virtual start states from `n`; goal states from `g0`.
    n: u32,
    g0: u32,
    targets: Vec<Vec3>,
    cap: f64,
    step: f64,
    goal_pitches: Vec<f64>,
    goal_yaws: Vec<u16>,
    /// The fewest class changes from each class to the goal's.
    changes: ClassDistances<'q>,
    /// The least cost of the moving edges from each graph pose into the goal
    /// ([`super::pose_distances::PoseDistances::into_goal`]).
    into_goal: Vec<f64>,
    /// The components (named by their root node) that hold a goal entry.
    goal_components: NodeSet,
    /// The bound of every virtual start state.
    pub start: f64,
}

impl<'q> Bounds<'q> {
    /// The bounds of `query`'s search in `mode` (lifts as `filter` says), whose
    /// goal entries are the graph nodes `entries`.
    pub fn new(
        query: &'q Query<'q>,
        mode: Mode,
        filter: EdgeFilter,
        (n, g0): (u32, u32),
        entries: impl Iterator<Item = u32>,
    ) -> Bounds<'q> {
        let graph = query.graph;
        let index = graph.search_index();
        index.ready(graph, filter);
        let goal_components = NodeSet::of(
            graph.nodes.len(),
            entries.filter(|&k| index.allowed(mode, k)).map(|k| index.component(filter, k)),
        );
        let mut targets: Vec<Vec3> = Vec::new();
        for g in &query.goal_variants {
            if targets.iter().all(|t| (t - g.translation.vector).norm() > 1e-9) {
                targets.push(g.translation.vector);
            }
        }
        let cap = if !query.informed {
            0.0
        } else if filter.lift {
            graph.settings.costs.transfer
        } else {
            f64::INFINITY
        };
        // The goal's pitch is that of the graph poses it slides from (an end off
        // the pitch grid joins poses of two neighbouring pitches: all count); a
        // goal variant with none is reached only by a place or a direct slide:
        // no shape bound.
        let near_goal = &query.near_goal;
        let shaped = query.informed && !near_goal.iter().any(|near| near.is_empty());
        // (Each distinct once: `h` takes the least over them per relaxation,
        // and a goal's dozens of near poses share a pitch or two, a yaw or three.)
        let mut goal_pitches: Vec<f64> = if shaped {
            near_goal
                .iter()
                .flatten()
                .map(|&(p, _)| index::pitch_of(graph.poses[p as usize].kind) as f64)
                .collect()
        } else {
            Vec::new()
        };
        goal_pitches.sort_by(f64::total_cmp);
        goal_pitches.dedup();
        let mut goal_yaws: Vec<u16> = if shaped {
            near_goal.iter().flatten().map(|&(p, _)| graph.poses[p as usize].yaw).collect()
        } else {
            Vec::new()
        };
        goal_yaws.sort_unstable();
        goal_yaws.dedup();
        // Deferred goal grasps count as goal grasps unless checked and failed:
        // some may fail yet, and a bound over too many goals is only lower.
        let deferred = query.deferred[GOAL].iter().filter(|d| !d.failed()).map(|d| d.grasp);
        let goal_grasps = query.goals.iter().map(|t| t.grasp).chain(deferred);
        let mut goal_classes: Vec<u32> =
            goal_grasps.filter_map(|g| index.grasp_class.get(g as usize).copied()).collect();
        goal_classes.sort_unstable();
        goal_classes.dedup();
        let changes = index.regrasps.distances(&goal_classes);
        let into_goal = if query.informed {
            index.pose_distances.into_goal(graph, near_goal.iter().flatten().copied())
        } else {
            Vec::new()
        };
        let mut b = Bounds {
            query,
            index,
            filter,
            n,
            g0,
            targets,
            cap,
            step: index::pitch_step(&graph.settings.costs),
            goal_pitches,
            goal_yaws,
            changes,
            into_goal,
            goal_components,
            start: 0.0,
        };
        let start_shape = query
            .near_start
            .iter()
            .map(|&(p, _)| {
                let pose = &graph.poses[p as usize];
                b.shape(index::pitch_of(pose.kind), pose.yaw)
            })
            .fold(f64::INFINITY, f64::min);
        let start_shape = if start_shape.is_finite() { start_shape } else { 0.0 };
        b.start = (index.rate * b.to_goal(&query.start.translation.vector)).max(start_shape).min(cap);
        b
    }

    /// Whether graph node `v` is in a component that holds a goal entry.
    #[inline]
    pub fn leads_to_goal(&self, v: u32) -> bool {
        self.goal_components.contains(self.index.component(self.filter, v))
    }

    fn to_goal(&self, p: &Vec3) -> f64 {
        self.targets.iter().map(|t| (t - p).norm()).fold(f64::INFINITY, f64::min)
    }

    /// Pitch steps (droops, pivots) plus yaw steps (turning slides) to the goal.
    fn shape(&self, pitch: u16, yaw: u16) -> f64 {
        if self.goal_pitches.is_empty() {
            return 0.0;
        }
        let p = pitch as f64;
        let pitch = self.goal_pitches.iter().map(|g| self.step * (p - g).abs()).fold(f64::INFINITY, f64::min);
        let steps = self.goal_yaws.iter().map(|&g| self.index.yaw_steps(yaw, g)).min();
        pitch + steps.map_or(0.0, |k| self.index.yaw_rate * k as f64)
    }

    /// What changing class costs from `v` at least: a class change per change
    /// of class to the goal's ([`ClassDistances`]); from a released node, a take
    /// first.
    fn class(&self, v: u32) -> f64 {
        let (changes, take) = match self.index.class(v) {
            index::RELEASED => (self.changes.of_released(v), self.index.take),
            c => (self.changes.of_class(c), 0.0),
        };
        if changes == NEVER { f64::INFINITY } else { take + changes as f64 * self.index.class_change }
    }

    /// The lower bound of vertex `v` (graph node or virtual state).
    pub fn h(&self, v: u32) -> f64 {
        let index = self.index;
        if v >= self.g0 {
            0.0
        } else if v >= self.n {
            self.start
        } else if !self.query.informed {
            0.0
        } else if !self.leads_to_goal(v) {
            f64::INFINITY
        } else if let Some(p) = index.position(v) {
            let d = (self.to_goal(&Vec3::from(p)) - index::POSITION_SLACK).max(0.0);
            let moving = self.into_goal[index.pose(v) as usize];
            (index.rate * d).max(self.shape(index.pitch(v), index.yaw(v))).max(moving).min(self.cap)
                + self.class(v)
        } else {
            (self.query.graph.settings.costs.transfer / 2.0).min(self.cap) + self.class(v)
        }
    }
}
