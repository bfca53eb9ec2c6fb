//! openpi's policy-server protocol: the msgpack-with-NumPy codec byte for byte against what
//! Python's msgpack writes (fixtures from policies/reference/openpi_fixture.py), and the client
//! against loopback servers that answer chunks, fail, stall, send garbage and hang up.

mod ws_loopback;

use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

use sinkbench_policies::remote::msgpack_numpy::{self as mp, NdArray};
use sinkbench_policies::remote::openpi::parse_chunk;
use sinkbench_policies::remote::{OpenPiClient, OpenPiOptions, OpenPiPolicy};
use sinkbench_policies::{CameraImage, EpisodeInfo, Observation, Policy, PolicyError};
use ws_loopback::{dx, serve_ws, Behaviour};

fn fixture(name: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/openpi")
            .join(name),
    )
    .unwrap()
}

fn observation(side: u32, rgb: Vec<u8>) -> Observation {
    let image = CameraImage {
        name: "primary".into(),
        width: side,
        height: side,
        rgb,
    };
    let mut obs = Observation::from_camera(0, "put the carrot on the plate", image);
    obs.proprio.gripper = 0.0; // the state the Python fixture was written with: all zeros
    obs
}

fn episode(trial: u32) -> EpisodeInfo {
    EpisodeInfo {
        task: "t".into(),
        instruction: "put the carrot on the plate".into(),
        seed: 0,
        trial,
        trial_seed: 0,
        control_hz: 5.0,
        plan: None,
    }
}

fn options() -> OpenPiOptions {
    OpenPiOptions {
        timeout: Duration::from_millis(500),
        backoff: Duration::from_millis(10),
        ..Default::default()
    }
}

#[test]
fn observations_pack_to_the_bytes_python_writes() {
    let client =
        OpenPiClient::new(vec!["ws://127.0.0.1:9".into()], OpenPiOptions::default()).unwrap();
    let obs = observation(2, (0..12).collect());
    let msg = client
        .observation(&obs, "put the carrot on the plate")
        .unwrap();
    assert_eq!(mp::pack(&msg), fixture("observation.msgpack"));
    // And Python's bytes read back to the same value.
    assert_eq!(mp::unpack(&fixture("observation.msgpack")).unwrap(), msg);
}

#[test]
fn a_python_reply_decodes_to_its_chunk_and_reasoning() {
    let reply = mp::unpack(&fixture("reply.msgpack")).unwrap();
    let chunk = parse_chunk(&reply).unwrap();
    assert_eq!(chunk.actions.len(), 2);
    assert_eq!(chunk.actions[0][0], (-7.0f32 / 1000.0) as f64);
    assert_eq!(chunk.actions[1][5], (5.0f32 / 1000.0) as f64);
    assert_eq!((chunk.actions[0][6], chunk.actions[1][6]), (1.0, 0.0));
    assert!(chunk.text.unwrap().starts_with("TASK: put the carrot"));
    // The scalar in policy_timing is a NumPy float32 (a float64 would travel as a plain float).
    let rmpv::Value::Map(m) = &reply else {
        panic!()
    };
    let rmpv::Value::Map(timing) = mp::get(m, "policy_timing").unwrap() else {
        panic!()
    };
    let infer = mp::decode_array(mp::get(timing, "infer_ms").unwrap())
        .unwrap()
        .unwrap();
    assert_eq!(infer.to_f64().unwrap(), vec![12.5]);
}

#[test]
fn malformed_arrays_are_reasons_not_panics() {
    let bad = NdArray {
        dtype: "<f4".into(),
        shape: vec![2, 7],
        data: vec![0; 5],
    };
    let reply = rmpv::Value::Map(vec![(rmpv::Value::from("actions"), mp::encode_array(&bad))]);
    assert!(parse_chunk(&reply).unwrap_err().contains("5 bytes"));
    let odd = NdArray {
        dtype: ">f4".into(),
        shape: vec![7],
        data: vec![0; 28],
    };
    let reply = rmpv::Value::Map(vec![(rmpv::Value::from("actions"), mp::encode_array(&odd))]);
    assert!(parse_chunk(&reply).unwrap_err().contains(">f4"));
    assert!(mp::unpack(&[0xc1]).is_err());
    assert!(parse_chunk(&rmpv::Value::from(3))
        .unwrap_err()
        .contains("expected a map"));
}

fn policy(urls: Vec<String>, opts: OpenPiOptions) -> OpenPiPolicy {
    OpenPiPolicy::new(Arc::new(OpenPiClient::new(urls, opts).unwrap()))
}

#[test]
fn a_chunk_is_played_in_order_then_a_new_one_is_asked_for() {
    let s = serve_ws(|_| Behaviour::Chunk(4));
    let mut p = policy(vec![s.url.clone()], options());
    p.reset(&episode(0)).unwrap();
    let obs = observation(8, vec![7; 8 * 8 * 3]);
    let mut got = Vec::new();
    for _ in 0..6 {
        got.push(p.act(&obs).unwrap().action[0]);
    }
    assert_eq!(
        got,
        vec![dx(0, 0), dx(0, 1), dx(0, 2), dx(0, 3), dx(1, 0), dx(1, 1)]
    );
    assert_eq!(s.requests.load(Ordering::SeqCst), 2);
    assert_eq!(
        s.connections.load(Ordering::SeqCst),
        1,
        "one connection per trial"
    );

    let s2 = serve_ws(|_| Behaviour::Chunk(4));
    let mut p = policy(
        vec![s2.url.clone()],
        OpenPiOptions {
            replan_every: Some(2),
            ..options()
        },
    );
    p.reset(&episode(0)).unwrap();
    let got: Vec<f64> = (0..4).map(|_| p.act(&obs).unwrap().action[0]).collect();
    assert_eq!(
        got,
        vec![dx(0, 0), dx(0, 1), dx(1, 0), dx(1, 1)],
        "replan every 2"
    );
}

#[test]
fn a_server_that_hangs_up_is_reconnected() {
    let s = serve_ws(|_| Behaviour::AnswerThenClose);
    let mut p = policy(vec![s.url.clone()], options());
    p.reset(&episode(0)).unwrap();
    let obs = observation(8, vec![7; 8 * 8 * 3]);
    for k in 0..3 {
        assert_eq!(p.act(&obs).unwrap().action[0], dx(k, 0));
    }
    assert!(s.connections.load(Ordering::SeqCst) >= 3);
}

#[test]
fn a_traceback_fails_over_to_the_next_server() {
    let bad = serve_ws(|_| Behaviour::Traceback);
    let good = serve_ws(|_| Behaviour::Chunk(1));
    let mut p = policy(vec![bad.url.clone(), good.url.clone()], options());
    // Trial 1 of task `t` starts on server (1 + len("t")) % 2 = 0, the failing one.
    p.reset(&episode(1)).unwrap();
    let obs = observation(8, vec![7; 8 * 8 * 3]);
    let step = p.act(&obs).unwrap();
    assert_eq!(step.info["server"], serde_json::json!(good.url));
    assert_eq!(
        bad.requests.load(Ordering::SeqCst),
        1,
        "it tried the failing server first"
    );
    // Alone, the failing server's traceback is the trial's reason.
    let mut alone = policy(vec![bad.url.clone()], options());
    alone.reset(&episode(0)).unwrap();
    let e = alone.act(&obs).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, PolicyError::Transport { .. }), "{msg}");
    assert!(
        msg.contains("CUDA out of memory") && msg.contains("after 3 attempts"),
        "{msg}"
    );
}

#[test]
fn stalls_garbage_and_wrong_shapes_fail_the_step_with_their_reason() {
    let obs = observation(8, vec![7; 8 * 8 * 3]);
    let stall = serve_ws(|_| Behaviour::Stall(Duration::from_secs(3)));
    let mut p = policy(
        vec![stall.url.clone()],
        OpenPiOptions {
            retries: 0,
            ..options()
        },
    );
    p.reset(&episode(0)).unwrap();
    let t = std::time::Instant::now();
    let msg = p.act(&obs).unwrap_err().to_string();
    assert!(msg.contains("no reply within 0.5 s"), "{msg}");
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "the timeout bounds the wait"
    );

    let garbage = serve_ws(|_| Behaviour::Garbage);
    let mut p = policy(vec![garbage.url.clone()], options());
    p.reset(&episode(0)).unwrap();
    let e = p.act(&obs).unwrap_err();
    assert!(
        matches!(e, PolicyError::BadReply { .. }) && e.to_string().contains("not msgpack"),
        "{e}"
    );
    assert_eq!(
        garbage.requests.load(Ordering::SeqCst),
        1,
        "a bad reply is not retried"
    );

    let shape = serve_ws(|_| Behaviour::WrongShape);
    let mut p = policy(vec![shape.url.clone()], options());
    p.reset(&episode(0)).unwrap();
    let msg = p.act(&obs).unwrap_err().to_string();
    assert!(msg.contains("[2, 6]"), "{msg}");

    let refused = OpenPiClient::new(vec!["http://x:1/act".into()], options()).unwrap_err();
    assert!(refused.to_string().contains("ws://"), "{refused}");
}
