//! The graph's large arrays on disk and on the wire: each one byte string of
//! fixed-width little-endian records, decoded by one loop into memory advised
//! for huge pages ([`super::huge_pages`]). Field by field through serde, the
//! UR5 stick's 6.9 million edges and 1.1 million nodes took most of loading it.
//!
//! Records: an edge is `to` (u32), its cost steps (u16), its kind (u16); a node
//! is a tag byte (0 held, 1 released, 2 lifted), two u32 (pose and grasp; a
//! released node's pose, a lifted node's grasp, then 0) and six f32 joints (0 but
//! for a held node); an offset is a u32.

use serde::de::{Error, Visitor};
use serde::{Deserializer, Serializer};

use super::{Edge, Node, StoredJoints};

/// A fixed-width record.
pub(super) trait Record: Sized {
    const WIDTH: usize;
    fn put(&self, out: &mut Vec<u8>);
    /// `None`: not a record of this kind.
    fn get(bytes: &[u8]) -> Option<Self>;
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

impl Record for u32 {
    const WIDTH: usize = 4;
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get(b: &[u8]) -> Option<u32> {
        Some(u32_at(b, 0))
    }
}

impl Record for Edge {
    const WIDTH: usize = 8;
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to.to_le_bytes());
        out.extend_from_slice(&self.cost_steps.to_le_bytes());
        out.extend_from_slice(&self.kind.to_le_bytes());
    }
    fn get(b: &[u8]) -> Option<Edge> {
        let edge = Edge {
            to: u32_at(b, 0),
            cost_steps: u16::from_le_bytes([b[4], b[5]]),
            kind: u16::from_le_bytes([b[6], b[7]]),
        };
        // The primitive's three bits name one of the six.
        ((edge.kind & 7) < 6).then_some(edge)
    }
}

impl Record for Node {
    const WIDTH: usize = 1 + 8 + 24;
    fn put(&self, out: &mut Vec<u8>) {
        let (tag, a, b, joints) = match *self {
            Node::Held { pose, grasp, joints } => (0u8, pose, grasp, joints.0),
            Node::Released { pose } => (1, pose, 0, [0.0; 6]),
            Node::Lifted { grasp } => (2, grasp, 0, [0.0; 6]),
        };
        out.push(tag);
        out.extend_from_slice(&a.to_le_bytes());
        out.extend_from_slice(&b.to_le_bytes());
        for q in joints {
            out.extend_from_slice(&q.to_le_bytes());
        }
    }
    fn get(b: &[u8]) -> Option<Node> {
        let (x, y) = (u32_at(b, 1), u32_at(b, 5));
        Some(match b[0] {
            0 => {
                let q = |k: usize| f32::from_le_bytes(b[9 + 4 * k..13 + 4 * k].try_into().expect("4 bytes"));
                Node::Held { pose: x, grasp: y, joints: StoredJoints([q(0), q(1), q(2), q(3), q(4), q(5)]) }
            }
            1 => Node::Released { pose: x },
            2 => Node::Lifted { grasp: x },
            _ => return None,
        })
    }
}

/// `#[serde(with = "packed")]` for a `Vec` of records.
pub(super) fn serialize<T: Record, S: Serializer>(v: &[T], s: S) -> Result<S::Ok, S::Error> {
    let mut out = Vec::with_capacity(v.len() * T::WIDTH);
    for r in v {
        r.put(&mut out);
    }
    s.serialize_bytes(&out)
}

struct Records<T>(std::marker::PhantomData<T>);

impl<T: Record + Clone> Visitor<'_> for Records<T> {
    type Value = Vec<T>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a byte string of {}-byte records", T::WIDTH)
    }

    fn visit_bytes<E: Error>(self, b: &[u8]) -> Result<Vec<T>, E> {
        if !b.len().is_multiple_of(T::WIDTH) {
            return Err(E::custom(format!("{} bytes are not whole {}-byte records", b.len(), T::WIDTH)));
        }
        let records = b.chunks_exact(T::WIDTH).map(T::get);
        let out = super::huge_pages::collected(b.len() / T::WIDTH, records);
        out.ok_or_else(|| E::custom(format!("a {}-byte record of no kind", T::WIDTH)))
    }
}

/// `#[serde(with = "packed")]` for a `Vec` of records.
pub(super) fn deserialize<'de, T: Record + Clone, D: Deserializer<'de>>(d: D) -> Result<Vec<T>, D::Error> {
    d.deserialize_bytes(Records::<T>(std::marker::PhantomData))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_round_trip_and_refuse_what_is_no_record() {
        let nodes = vec![
            Node::Held {
                pose: 7,
                grasp: 4_000_000,
                joints: StoredJoints([0.1, -1.9, 1.9, -1.57, -1.57, 3.0]),
            },
            Node::Released { pose: u32::MAX },
            Node::Lifted { grasp: 12 },
        ];
        let edges = vec![
            Edge::new(3, 2.5, super::super::Primitive::Droop, 0.12),
            Edge::new(u32::MAX, 0.0, super::super::Primitive::Place, -3.0),
        ];
        let mut bytes = Vec::new();
        nodes.iter().for_each(|n| n.put(&mut bytes));
        let back: Vec<Node> =
            Records(std::marker::PhantomData).visit_bytes::<serde::de::value::Error>(&bytes).unwrap();
        assert_eq!(back, nodes);
        let mut eb = Vec::new();
        edges.iter().for_each(|e| e.put(&mut eb));
        let back: Vec<Edge> =
            Records(std::marker::PhantomData).visit_bytes::<serde::de::value::Error>(&eb).unwrap();
        assert_eq!(back, edges);
        // A cut record, an unknown tag, an unknown primitive: typed errors.
        let visit =
            |b: &[u8]| Records::<Node>(std::marker::PhantomData).visit_bytes::<serde::de::value::Error>(b);
        assert!(visit(&bytes[..bytes.len() - 1]).is_err());
        let mut bad = bytes.clone();
        bad[Node::WIDTH] = 9;
        assert!(visit(&bad).is_err());
        let mut bad_edge = eb.clone();
        bad_edge[6] = 7;
        assert!(
            Records::<Edge>(std::marker::PhantomData)
                .visit_bytes::<serde::de::value::Error>(&bad_edge)
                .is_err()
        );
    }
}
