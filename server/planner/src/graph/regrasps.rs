//! The regrasps a path must make: which grasp classes ([`super::index::SearchIndex::class`])
//! each released node of the graph joins, and, for one query, the fewest class
//! changes from every class to a goal grasp's class. Every class change is a
//! release into a released node and a take out of it, so a node of a class `k`
//! changes away from the goal's still pays at least `k` of them: the A* bound
//! of `bounds` adds that, where a single "not the goal's class" term
//! made a duck-board search that needs three regrasps pop some 20,000 states.

use super::{Graph, Node};

/// Compressed adjacency: the items of `i` are `items[start[i]..start[i + 1]]`.
#[derive(Debug, Clone, Default, PartialEq)]
struct Adjacency {
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Adjacency {
    /// From `(from, to)` pairs, `from < n` (duplicates kept once).
    fn new(n: usize, mut pairs: Vec<(u32, u32)>) -> Adjacency {
        pairs.sort_unstable();
        pairs.dedup();
        let mut start = vec![0u32; n + 1];
        for &(from, _) in &pairs {
            start[from as usize + 1] += 1;
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        Adjacency { start, items: pairs.into_iter().map(|(_, to)| to).collect() }
    }

    fn of(&self, i: u32) -> &[u32] {
        &self.items[self.start[i as usize] as usize..self.start[i as usize + 1] as usize]
    }
}

/// How the graph's released nodes join grasp classes: a class is taken out of
/// a released node by a take edge, and released into one by a release edge.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Regrasps {
    /// The released nodes, ascending (their place here is their index below).
    released: Vec<u32>,
    /// For each class id, the released nodes (indices) it can be taken out of.
    taken_at: Adjacency,
    /// For each released node (index), the classes released into it.
    released_from: Adjacency,
    classes: usize,
}

/// A count of class changes that no path makes ([`ClassDistances`]).
pub const NEVER: u16 = u16::MAX;

impl Regrasps {
    /// From the graph's edges; `class[v]` is node `v`'s class (`classes` ids,
    /// released nodes' ignored).
    pub fn new(graph: &Graph, class: &[u32], classes: usize) -> Regrasps {
        let released: Vec<u32> = (0..graph.nodes.len() as u32)
            .filter(|&v| matches!(graph.nodes[v as usize], Node::Released { .. }))
            .collect();
        let mut takes = Vec::new();
        let mut releases = Vec::new();
        for (r, &v) in released.iter().enumerate() {
            for e in graph.out_edges(v) {
                if !matches!(graph.nodes[e.to as usize], Node::Released { .. }) {
                    takes.push((class[e.to as usize], r as u32));
                }
            }
        }
        for v in 0..graph.nodes.len() as u32 {
            if matches!(graph.nodes[v as usize], Node::Released { .. }) {
                continue;
            }
            for e in graph.out_edges(v) {
                if let Ok(r) = released.binary_search(&e.to) {
                    releases.push((r as u32, class[v as usize]));
                }
            }
        }
        Regrasps {
            taken_at: Adjacency::new(classes, takes),
            released_from: Adjacency::new(released.len(), releases),
            released,
            classes,
        }
    }

    /// The fewest class changes from every class (and every released node) to
    /// one of `goal_classes`: a breadth-first search backwards, from the goal's
    /// classes through the released nodes they are taken at to the classes
    /// released there. Any mode, lifts or not: a search that may use fewer
    /// edges only needs more changes, so the counts stay lower bounds.
    pub fn distances(&self, goal_classes: &[u32]) -> ClassDistances<'_> {
        let mut class = vec![NEVER; self.classes];
        let mut released = vec![NEVER; self.released.len()];
        let mut queue = std::collections::VecDeque::new();
        for &c in goal_classes {
            if let Some(d) = class.get_mut(c as usize)
                && *d == NEVER
            {
                *d = 0;
                queue.push_back(c);
            }
        }
        while let Some(c) = queue.pop_front() {
            let d = class[c as usize];
            for &r in self.taken_at.of(c) {
                if released[r as usize] != NEVER {
                    continue;
                }
                // Classes leave the queue in order of their count: the first
                // to reach a released node is its least.
                released[r as usize] = d;
                for &from in self.released_from.of(r) {
                    if class[from as usize] == NEVER {
                        class[from as usize] = d + 1;
                        queue.push_back(from);
                    }
                }
            }
        }
        ClassDistances { class, released, nodes: &self.released }
    }
}

/// One query's fewest class changes to the goal ([`Regrasps::distances`]).
pub struct ClassDistances<'r> {
    class: Vec<u16>,
    released: Vec<u16>,
    nodes: &'r [u32],
}

impl ClassDistances<'_> {
    /// The class changes from a node of class `c` ([`NEVER`]: the goal's classes
    /// cannot be reached from it).
    #[inline]
    pub fn of_class(&self, c: u32) -> u16 {
        self.class.get(c as usize).copied().unwrap_or(NEVER)
    }

    /// The class changes after the object is taken out of released node `v`:
    /// the least over the classes taken there.
    pub fn of_released(&self, v: u32) -> u16 {
        self.nodes.binary_search(&v).map_or(NEVER, |r| self.released[r])
    }
}
