//! What a server tells clients about its load, so that each plan query is computed
//! once, by a server with room for it.
//!
//! Every server answers plans on the shared key `repose/<cell>/plan`, declared
//! *complete* (Zenoh's default `BestMatching` target then sends a query to one
//! server, the nearest, instead of to every one), and on its own key
//! `repose/<cell>/servers/<id>/plan`. It publishes its load (plans in flight and
//! queued, and what it has served) on `…/load` whenever that changes, and answers
//! it on `…/status`. A client picks a server per query from those figures by the
//! power of two choices (`repose-client`), and falls back to the shared key.

use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::time::Duration;

use anyhow::Result;
use repose_proto::{ServerStatus, codec, keys};

/// Plans queued, in flight and served, counted by the queue and the workers.
#[derive(Default)]
pub struct Load {
    pub queued: AtomicU32,
    pub in_flight: AtomicU32,
    pub served: AtomicU64,
}

impl Load {
    pub fn status(&self, id: &str, cell: &str, workers: usize) -> ServerStatus {
        ServerStatus {
            id: id.to_string(),
            cell: cell.to_string(),
            workers: workers as u32,
            in_flight: self.in_flight.load(Ordering::Relaxed),
            queued: self.queued.load(Ordering::Relaxed),
            served: self.served.load(Ordering::Relaxed),
            rss_bytes: rss_bytes(),
        }
    }
}

/// Resident set size from `/proc/self/statm` (pages × 4 KiB), 0 elsewhere.
fn rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| s.split_whitespace().nth(1).and_then(|p| p.parse::<u64>().ok()))
        .map_or(0, |pages| pages * 4096)
}

/// How often the load is looked at for a change worth publishing.
const PUBLISH_EVERY: Duration = Duration::from_millis(5);

/// Publishes the load on change and answers status queries, until the session closes.
pub async fn announce(
    session: &zenoh::Session,
    load: Arc<Load>,
    id: &str,
    cell: &str,
    workers: usize,
) -> Result<()> {
    let anyhow_z = |e: zenoh::Error| anyhow::anyhow!("zenoh: {e}");
    let publisher = session.declare_publisher(keys::server_load(cell, id)).await.map_err(anyhow_z)?;
    let status = session.declare_queryable(keys::server_status(cell, id)).await.map_err(anyhow_z)?;
    let (l, me, c) = (load.clone(), id.to_string(), cell.to_string());
    tokio::spawn(async move {
        // Replies on this server's own key: the query's is a wildcard, and replies
        // under one key would be consolidated into one.
        let key = keys::server_status(&c, &me);
        while let Ok(q) = status.recv_async().await {
            let s = l.status(&me, &c, workers);
            crate::wire::reply(&q, key.clone(), crate::wire::format_of(&q), &s).await;
        }
    });
    let (me, c) = (id.to_string(), cell.to_string());
    tokio::spawn(async move {
        let mut last = None;
        let mut tick = tokio::time::interval(PUBLISH_EVERY);
        loop {
            tick.tick().await;
            let s = load.status(&me, &c, workers);
            // The memory figure alone changing is no news worth a publication.
            let same = last
                .as_ref()
                .is_some_and(|l: &ServerStatus| ServerStatus { rss_bytes: s.rss_bytes, ..l.clone() } == s);
            if !same {
                if publisher.put(codec::encode(&s)).await.is_err() {
                    break;
                }
                last = Some(s);
            }
        }
    });
    Ok(())
}
