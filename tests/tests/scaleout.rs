//! Two servers behind one client share the plan queries: each query is computed
//! once (the servers' own served counts add up to the queries sent) and both take a
//! share; a server killed with SIGKILL in the middle of a run loses no query.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use repose_client::Client;
use repose_proto::PlanRequest;
use repose_tests::server::Server;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("repose-scaleout-{}-{name}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// `n` task-level queries from `tasks` concurrent callers; `after_each` sees the
/// running count of answers. Every query must be answered with a plan.
async fn run(c: &Arc<Client>, n: usize, tasks: usize, answered: &Arc<AtomicUsize>) {
    let mut request = PlanRequest::scenario("stick-one-transition");
    request.options.motion = false;
    let mut handles = Vec::new();
    for _ in 0..tasks {
        let (c, r, answered) = (c.clone(), request.clone(), answered.clone());
        handles.push(tokio::spawn(async move {
            for _ in 0..n / tasks {
                c.plan(&r).await.expect("every query is answered with a plan");
                answered.fetch_add(1, Ordering::SeqCst);
            }
        }));
    }
    for h in handles {
        h.await.unwrap();
    }
}

#[test]
fn two_servers_share_the_queries_and_survive_a_kill() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let (cache_a, cache_b) = (tmp("a"), tmp("b"));
    // The first from a warm cache; the second fetches from it (the point here).
    repose_tests::server::warm_cache(&cache_a, &["stick"]);
    let (a, _) = Server::start_with(&cache_a, &["stick"], &[], &["--workers", "1"]);
    let (b, _) = Server::start_with(&cache_b, &["stick"], &[&a.endpoint], &["--workers", "1"]);
    rt.block_on(async {
        let c = Arc::new(Client::connect(&a.endpoint, "ur3-2f85").await.unwrap());
        let t = Instant::now();
        while c.server_status().await.unwrap().len() < 2 {
            assert!(t.elapsed() < Duration::from_secs(20), "the client never saw both servers");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        // Shared, each query once.
        let (before, resent_before) = (c.server_status().await.unwrap(), c.resent());
        run(&c, 200, 4, &Arc::new(AtomicUsize::new(0))).await;
        let after = c.server_status().await.unwrap();
        let served: Vec<u64> =
            after.iter().zip(&before).map(|(a, b)| (assert_eq!(a.id, b.id), a.served - b.served).1).collect();
        // Once each, but for a query asked again (see `Client::resent`).
        let (sum, resent) = (served.iter().sum::<u64>(), c.resent() - resent_before);
        assert!(
            (200..=200 + resent).contains(&sum) && resent <= 3,
            "each query computed once: {served:?}, asked again {resent}"
        );
        assert!(served.iter().all(|&s| s >= 30), "both servers take a share: {served:?}");

        // Failover: B is killed once 60 of 400 queries are answered.
        let answered = Arc::new(AtomicUsize::new(0));
        let watch = answered.clone();
        let killer = std::thread::spawn(move || {
            while watch.load(Ordering::SeqCst) < 60 {
                std::thread::sleep(Duration::from_millis(2));
            }
            b.kill();
        });
        run(&c, 400, 4, &answered).await;
        killer.join().unwrap();
        assert_eq!(answered.load(Ordering::SeqCst), 400, "no query lost");
        let left = c.server_status().await.unwrap();
        assert_eq!(left.len(), 1, "{left:?}");
    });
    a.stop();
}
