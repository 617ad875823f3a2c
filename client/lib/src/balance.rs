//! Which server gets a plan query: the power of two choices over the servers'
//! published load.
//!
//! Every server publishes its plans in flight and queued whenever they change
//! (`repose/<cell>/servers/<id>/load`) and holds a liveliness token while it runs.
//! A client keeps what it has heard, adds the queries it has itself sent and not yet
//! seen answered (fresher than any publication), and for each query draws two live
//! servers at random and sends it to the less loaded, per worker. Two random choices
//! keep every server's queue within a small factor of the best one's (Mitzenmacher)
//! without herding: all clients choosing "the least loaded" at once would pile on
//! one server between two publications.

use std::collections::hash_map::RandomState;
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasher, Hasher};
use std::sync::{Arc, Mutex};

use repose_proto::ServerStatus;

#[derive(Debug, Clone)]
struct Known {
    status: ServerStatus,
    /// This client's queries to it not yet answered.
    outstanding: u32,
}

/// The servers of one cell as this client knows them.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    inner: Arc<Mutex<HashMap<String, Known>>>,
    /// Counts departures, so that a query waiting on a server learns at once
    /// that it is gone ([`Registry::departed`]).
    departures: Arc<tokio::sync::watch::Sender<u64>>,
}

impl Registry {
    /// A load publication (or status reply) heard.
    pub fn heard(&self, status: ServerStatus) {
        let mut map = self.inner.lock().expect("registry");
        let outstanding = map.get(&status.id).map_or(0, |k| k.outstanding);
        map.insert(status.id.clone(), Known { status, outstanding });
    }

    /// A liveliness token gone: the server stopped (or died).
    pub fn gone(&self, id: &str) {
        self.inner.lock().expect("registry").remove(id);
        self.departures.send_modify(|n| *n += 1);
    }

    /// Resolves once `id` is no longer a live server (its liveliness token gone);
    /// never while it is.
    pub async fn departed(&self, id: &str) {
        let mut departures = self.departures.subscribe();
        while self.inner.lock().expect("registry").contains_key(id) {
            // The sender lives as long as `self`: `changed` cannot fail here.
            if departures.changed().await.is_err() {
                std::future::pending::<()>().await;
            }
        }
    }

    /// The live servers heard from, sorted.
    pub fn ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = self.inner.lock().expect("registry").keys().cloned().collect();
        ids.sort();
        ids
    }

    /// The server for the next query among those not in `skip`, or `None`.
    pub fn pick(&self, skip: &HashSet<String>) -> Option<String> {
        let map = self.inner.lock().expect("registry");
        let live: Vec<&Known> = map.values().filter(|k| !skip.contains(&k.status.id)).collect();
        let score = |k: &Known| {
            let waiting = k.status.in_flight + k.status.queued + k.outstanding;
            (waiting as f64 + 1.0) / k.status.workers.max(1) as f64
        };
        let chosen = match live.len() {
            0 => return None,
            1 => live[0],
            n => {
                let r = random();
                let a = (r % n as u64) as usize;
                let b = (a + 1 + ((r >> 32) % (n as u64 - 1)) as usize) % n;
                if score(live[b]) < score(live[a]) { live[b] } else { live[a] }
            }
        };
        Some(chosen.status.id.clone())
    }

    /// A query sent to `id` (`+1`) or answered (`-1`).
    pub fn outstanding(&self, id: &str, delta: i32) {
        if let Some(k) = self.inner.lock().expect("registry").get_mut(id) {
            k.outstanding = k.outstanding.saturating_add_signed(delta);
        }
    }
}

/// 64 random bits from the standard library's per-process random keys.
fn random() -> u64 {
    let mut h = RandomState::new().build_hasher();
    h.write_u64(
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64),
    );
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(id: &str, in_flight: u32) -> ServerStatus {
        ServerStatus {
            id: id.into(),
            cell: "c".into(),
            workers: 1,
            in_flight,
            queued: 0,
            served: 0,
            rss_bytes: 0,
        }
    }

    /// With two servers, the loaded one is never chosen; with many, the busiest
    /// rarely (only when both draws land on busy ones).
    #[test]
    fn two_choices_avoid_the_loaded_server() {
        let r = Registry::default();
        r.heard(status("idle", 0));
        r.heard(status("busy", 5));
        for _ in 0..200 {
            assert_eq!(r.pick(&HashSet::new()).as_deref(), Some("idle"));
        }
        let skip: HashSet<String> = ["idle".to_string()].into();
        assert_eq!(r.pick(&skip).as_deref(), Some("busy"));
        r.gone("busy");
        assert_eq!(r.pick(&skip), None);

        let r = Registry::default();
        for k in 0..10 {
            r.heard(status(&format!("s{k}"), k));
        }
        let picks: Vec<String> = (0..2000).filter_map(|_| r.pick(&HashSet::new())).collect();
        let busiest = picks.iter().filter(|p| *p == "s9").count();
        assert_eq!(busiest, 0, "the busiest loses every pair it is drawn in");
        let idlest = picks.iter().filter(|p| *p == "s0").count() as f64 / picks.len() as f64;
        // s0 wins every pair it is in: P = 1 − (9/10)(8/9) = 0.2.
        assert!((idlest - 0.2).abs() < 0.04, "{idlest}");
    }
}
