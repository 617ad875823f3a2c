//! A set of graph nodes, one bit each: what a query asks of thousands of nodes
//! per search (is this component one the goal is in, does this node enter the
//! goal) answered from 64 KB that stay in cache, where a sorted list's binary
//! search or a hash map's probe reads a cold line per question.

/// Graph nodes (or component roots, which are nodes), one bit each.
pub(super) struct NodeSet(Vec<u64>);

impl NodeSet {
    /// The set of `members` among `nodes` nodes (each below `nodes`).
    pub(super) fn of(nodes: usize, members: impl Iterator<Item = u32>) -> NodeSet {
        let mut bits = vec![0u64; nodes.div_ceil(64)];
        for m in members {
            bits[m as usize / 64] |= 1 << (m % 64);
        }
        NodeSet(bits)
    }

    /// Whether `m` is a member (`false` beyond the nodes the set was made for).
    #[inline]
    pub(super) fn contains(&self, m: u32) -> bool {
        self.0.get(m as usize / 64).is_some_and(|w| w >> (m % 64) & 1 == 1)
    }
}
