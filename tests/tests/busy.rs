//! A server whose queue is full refuses at once with `ServerBusy` (typed, the
//! queue's size in it) and keeps serving: one worker and a queue of one, 24
//! plans with their motion and physics check asked at the same time on the
//! shared key, raw (the client's own failover would hide the refusals).

use std::sync::Arc;

use repose_client::Client;
use repose_proto::{PlanError, PlanRequest, codec};
use repose_tests::server::Server;

#[test]
fn a_full_queue_refuses_at_once_and_the_server_keeps_serving() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let cache = std::env::temp_dir().join(format!("repose-busy-{}", std::process::id()));
    std::fs::remove_dir_all(&cache).ok();
    repose_tests::server::warm_cache(&cache, &["stick"]);
    let (server, _) = Server::start_with(&cache, &["stick"], &[], &["--workers", "1", "--queue", "1"]);
    rt.block_on(async {
        let c = Arc::new(Client::connect(&server.endpoint, "ur3-2f85").await.unwrap());
        // Each plan with the physics check too: the worker is busy for a second
        // or so, far longer than the asks take to arrive.
        let mut request = PlanRequest::scenario("stick-one-transition");
        request.options.verify = true;
        let bytes = codec::encode(&request);
        let asks: Vec<_> = (0..24)
            .map(|_| {
                let (c, bytes) = (c.clone(), bytes.clone());
                tokio::spawn(async move {
                    let t = std::time::Instant::now();
                    (c.plan_raw(bytes).await.expect("every query is answered"), t.elapsed())
                })
            })
            .collect();
        let (mut planned, mut busy, mut fastest_refusal) = (0, 0, std::time::Duration::MAX);
        let mut fastest_plan = std::time::Duration::MAX;
        for a in asks {
            match a.await.unwrap() {
                (Ok(plan), took) => {
                    assert!(plan.points > 0 && plan.primitives.len() >= 2, "a real plan");
                    planned += 1;
                    fastest_plan = fastest_plan.min(took);
                }
                (Err(PlanError::ServerBusy(queue)), took) => {
                    assert_eq!(queue, 1, "the refusal names the queue's size");
                    busy += 1;
                    fastest_refusal = fastest_refusal.min(took);
                }
                (Err(e), _) => panic!("neither a plan nor busy: {e}"),
            }
        }
        // One planning, one waiting: at least those two plan; the queries that
        // came while both places were taken were refused.
        assert!(planned >= 2 && busy >= 1, "{planned} planned, {busy} refused");
        assert_eq!(planned + busy, 24);
        // Refused at once, not after waiting for a worker: before the first plan was done.
        assert!(
            fastest_refusal < fastest_plan,
            "a refusal took {fastest_refusal:?}, a plan {fastest_plan:?}"
        );
        // And serving on.
        let after = c.plan_raw(bytes).await.unwrap();
        assert!(after.is_ok(), "served after the refusals: {after:?}");
    });
    server.stop();
}
