//! A running server against 10,000 random and mutated payloads over Zenoh, on every
//! key it answers: each gets a typed answer (or, for a graph it does not have,
//! none), the server never crashes, and a valid query is answered afterwards.

use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use repose_client::{Client, zenoh};
use repose_proto::{
    GraspReply, ObjectList, PlanReply, PlanRequest, PrecomputeReply, ServerStatus, codec, keys,
};
use repose_tests::server::Server;

/// `valid` with a few random byte edits, or pure random bytes.
fn payload(rng: &mut ChaCha8Rng, valid: &[u8]) -> Vec<u8> {
    if rng.random_bool(0.3) {
        let n = rng.random_range(0..300);
        return (0..n).map(|_| rng.random()).collect();
    }
    let mut out = valid.to_vec();
    for _ in 0..rng.random_range(1..6) {
        if out.is_empty() {
            break;
        }
        let i = rng.random_range(0..out.len());
        match rng.random_range(0..4) {
            0 => out[i] ^= rng.random::<u8>() | 1,
            1 => out.insert(i, rng.random()),
            2 => {
                out.remove(i);
            }
            _ => out.truncate(i),
        }
    }
    out
}

#[test]
fn ten_thousand_bad_payloads_get_typed_answers() {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    let cache = std::env::temp_dir().join(format!("repose-wire-fuzz-{}", std::process::id()));
    std::fs::remove_dir_all(&cache).ok();
    repose_tests::server::warm_cache(&cache, &["stick"]);
    let (server, _) = Server::start(&cache, &["stick"], &[]);
    rt.block_on(async {
        let c = Client::connect(&server.endpoint, "ur3-2f85").await.unwrap();
        let id = c.server_status().await.unwrap()[0].id.clone();
        let session = zenoh::open(repose_client::client_config(&server.endpoint).unwrap()).await.unwrap();
        let mut task = PlanRequest::scenario("stick-one-transition");
        task.options.motion = false;
        let plan = codec::encode(&task);
        let precompute = codec::encode(&repose_proto::PrecomputeRequest::new(&["stick".to_string()]));
        let grasps = keys::grasps("robotiq-2f85", "stick");
        // Key, valid payload, and how to check an answer is typed.
        type Check = fn(&[u8]) -> bool;
        let targets: Vec<(String, Vec<u8>, Check)> = vec![
            (keys::plan("ur3-2f85"), plan.clone(), |b| codec::decode::<PlanReply>(b).is_ok()),
            (keys::server_plan("ur3-2f85", &id), plan.clone(), |b| codec::decode::<PlanReply>(b).is_ok()),
            (keys::precompute("ur3-2f85"), precompute, |b| codec::decode::<PrecomputeReply>(b).is_ok()),
            (keys::objects("ur3-2f85"), Vec::new(), |b| codec::decode::<ObjectList>(b).is_ok()),
            (keys::server_status("ur3-2f85", &id), Vec::new(), |b| codec::decode::<ServerStatus>(b).is_ok()),
            // Random uploads only: a mutated real database could pass validation and rebuild.
            (format!("{}?op=put", keys::admin_grasps("robotiq-2f85", "stick")), Vec::new(), |b| {
                codec::decode::<GraspReply>(b).is_ok()
            }),
            // A write on the read key: refused, typed.
            (format!("{grasps}?op=put"), Vec::new(), |b| {
                matches!(codec::decode::<GraspReply>(b), Ok(Err(repose_proto::GraspError::Other(m))) if m.contains("admin"))
            }),
            (grasps.clone(), Vec::new(), |b| codec::decode::<GraspReply>(b).is_ok()),
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut answered = 0;
        for k in 0..10_000 {
            let (key, valid, typed) = &targets[k % targets.len()];
            let bytes = payload(&mut rng, valid);
            let replies =
                session.get(key.as_str()).payload(bytes).timeout(Duration::from_secs(30)).await.unwrap();
            let reply =
                replies.recv_async().await.unwrap_or_else(|_| panic!("no answer on {key} (query {k})"));
            let sample = reply.result().unwrap_or_else(|e| panic!("error reply on {key}: {e:?}"));
            assert!(typed(&sample.payload().to_bytes()), "untyped answer on {key} (query {k})");
            answered += 1;
        }
        // A graph the server does not have gets no answer; one with a junk digest either.
        let none = session.get(keys::graph("00ff")).timeout(Duration::from_secs(2)).await.unwrap();
        assert!(none.recv_async().await.is_err());
        assert_eq!(answered, 10_000);
        c.plan(&task).await.expect("a valid query is still answered");
        session.close().await.unwrap();
    });
    server.stop();
}
