//! The remote policy client against real HTTP servers on loopback: valid replies, failover,
//! retries with backoff, timeouts, and every kind of bad reply failing with its reason.

mod loopback;

use std::time::{Duration, Instant};

use loopback::{dead_url, serve, Behaviour};
use sinkbench_policies::remote::{RemoteClient, RemoteOptions};
use sinkbench_policies::PolicyError;

const ACTION: [f64; 7] = [0.01, -0.02, 0.005, 0.0, 0.03, -0.1, 1.0];

fn image() -> Vec<u8> {
    vec![128; 256 * 256 * 3]
}

fn client(urls: Vec<String>, timeout_ms: u64, retries: u32) -> RemoteClient {
    RemoteClient::new(
        urls,
        RemoteOptions {
            timeout: Duration::from_millis(timeout_ms),
            retries,
            backoff: Duration::from_millis(20),
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn a_valid_reply_is_the_action_and_its_reasoning() {
    let s = serve(|_| {
        Behaviour::ActWithText(ACTION, "TASK: x. MOVE: move left GRIPPER POSITION: [1, 2]")
    });
    let c = client(vec![s.url.clone()], 2000, 0);
    let r = c
        .act(0, &image(), 256, 256, "put the carrot on the plate")
        .unwrap();
    assert_eq!(r.action, ACTION);
    assert!(r.text.unwrap().contains("move left"));
    assert!(r.latency > Duration::ZERO);
}

#[test]
fn a_dead_server_fails_over_to_the_next() {
    let s = serve(|_| Behaviour::Act(ACTION));
    let c = client(vec![dead_url(), s.url.clone()], 2000, 1);
    let r = c.act(0, &image(), 256, 256, "pick up the cup").unwrap();
    assert_eq!(r.url, s.url);
}

#[test]
fn transient_errors_are_retried_with_backoff() {
    let s = serve(|n| {
        if n < 2 {
            Behaviour::Fail
        } else {
            Behaviour::Act(ACTION)
        }
    });
    let c = client(vec![s.url.clone()], 2000, 2);
    let t = Instant::now();
    assert_eq!(c.act(0, &image(), 256, 256, "x").unwrap().action, ACTION);
    assert!(
        t.elapsed() >= Duration::from_millis(60),
        "backoff 20 then 40 ms"
    );
    assert_eq!(s.requests.load(std::sync::atomic::Ordering::SeqCst), 3);
}

#[test]
fn a_stalled_server_times_out_in_bounded_time() {
    let s = serve(|_| Behaviour::Stall(Duration::from_secs(3)));
    let c = client(vec![s.url.clone()], 300, 1);
    let t = Instant::now();
    let e = c.act(0, &image(), 256, 256, "x").unwrap_err();
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "took {:?}",
        t.elapsed()
    );
    let msg = e.to_string();
    assert!(matches!(e, PolicyError::Transport { .. }), "{msg}");
    assert!(msg.contains("after 2 attempts"), "{msg}");
}

#[test]
fn bad_replies_fail_with_their_reason() {
    let cases = [
        (Behaviour::Garbage, "not JSON"),
        (Behaviour::WrongLength, "6 values, expected 7"),
        (Behaviour::NotFinite, "component 1 is NaN"),
        (Behaviour::ErrorString, "the server said \"error\""),
        (
            Behaviour::Act([0.9, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
            "component 0 = 0.9 is outside",
        ),
    ];
    for (b, want) in cases {
        let s = serve(move |_| b);
        let c = client(vec![s.url.clone()], 2000, 0);
        let e = c.act(0, &image(), 256, 256, "x").unwrap_err();
        assert!(matches!(e, PolicyError::BadReply { .. }), "{b:?}: {e}");
        assert!(e.to_string().contains(want), "{b:?}: {e}");
    }
}

#[test]
fn a_server_that_dies_fails_after_its_retries() {
    let s = serve(|n| {
        if n == 0 {
            Behaviour::Act(ACTION)
        } else {
            Behaviour::Die
        }
    });
    let c = client(vec![s.url.clone()], 1000, 2);
    assert!(c.act(0, &image(), 256, 256, "x").is_ok());
    let e = c.act(0, &image(), 256, 256, "x").unwrap_err();
    assert!(matches!(e, PolicyError::Transport { .. }), "{e}");
}

#[test]
fn no_url_is_a_clear_error() {
    let e = RemoteClient::new(vec![], RemoteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("--url"), "{e}");
}
