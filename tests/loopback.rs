//! A policy server on loopback speaking OpenVLA's deploy.py wire format (`POST /act`, JSON
//! with json_numpy arrays), with faults to inject: it can answer, fail, stall, send garbage or
//! die.

#![allow(dead_code)]

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use sinkbench_policies::remote::json_numpy;

/// What the server does with request number `n` (from 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Behaviour {
    /// Reply with this action (as a json_numpy `<f8` array).
    Act([f64; 7]),
    /// Reply with this action and a reasoning text.
    ActWithText([f64; 7], &'static str),
    /// HTTP 500.
    Fail,
    /// Sleep this long, then answer a zero action.
    Stall(Duration),
    /// Non-JSON bytes.
    Garbage,
    /// Six values instead of seven.
    WrongLength,
    /// A NaN in the action.
    NotFinite,
    /// The string "error", as deploy.py sends on an exception.
    ErrorString,
    /// Stop serving: this and every later request finds nobody.
    Die,
}

/// A running server.
pub struct Server {
    /// `http://127.0.0.1:PORT/act`.
    pub url: String,
    /// Requests received.
    pub requests: Arc<AtomicUsize>,
}

/// Starts a server whose answer to request `n` is `behave(n)`; it checks every request's
/// image (HxWx3 uint8) and instruction, answering 400 when they are malformed.
pub fn serve(behave: impl Fn(usize) -> Behaviour + Send + Sync + 'static) -> Server {
    let server = tiny_http::Server::http("127.0.0.1:0").expect("bind loopback");
    let port = server.server_addr().to_ip().expect("ip").port();
    let requests = Arc::new(AtomicUsize::new(0));
    let count = requests.clone();
    let server = Arc::new(server);
    let behave = Arc::new(behave);
    for _ in 0..4 {
        let server = server.clone();
        let count = count.clone();
        let behave = behave.clone();
        std::thread::spawn(move || loop {
            let Ok(mut req) = server.recv() else { return };
            let n = count.fetch_add(1, Ordering::SeqCst);
            let mut body = String::new();
            let _ = req.as_reader().read_to_string(&mut body);
            let valid = serde_json::from_str::<serde_json::Value>(&body)
                .ok()
                .filter(|v| v["instruction"].is_string())
                .and_then(|v| json_numpy::decode_image(&v["image"]).ok())
                .map(|(_, shape)| shape.len() == 3 && shape[2] == 3)
                .unwrap_or(false);
            if req.url() != "/act" || !valid {
                let _ = req
                    .respond(tiny_http::Response::from_string("bad request").with_status_code(400));
                continue;
            }
            let reply = |s: String| tiny_http::Response::from_string(s);
            let _ = match behave(n) {
                Behaviour::Act(a) => req.respond(reply(json_numpy::encode_f64(&a).to_string())),
                Behaviour::ActWithText(a, t) => req.respond(reply(
                    serde_json::json!({"action": json_numpy::encode_f64(&a), "reasoning": t})
                        .to_string(),
                )),
                Behaviour::Fail => {
                    req.respond(reply("internal error".into()).with_status_code(500))
                }
                Behaviour::Stall(d) => {
                    std::thread::sleep(d);
                    req.respond(reply(json_numpy::encode_f64(&[0.0; 7]).to_string()))
                }
                Behaviour::Garbage => req.respond(reply("\u{1}\u{2}not json".into())),
                Behaviour::WrongLength => {
                    req.respond(reply(json_numpy::encode_f64(&[0.0; 6]).to_string()))
                }
                Behaviour::NotFinite => req.respond(reply(
                    json_numpy::encode_f64(&[0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 1.0]).to_string(),
                )),
                Behaviour::ErrorString => req.respond(reply("\"error\"".into())),
                Behaviour::Die => {
                    server.unblock();
                    return;
                }
            };
        });
    }
    Server {
        url: format!("http://127.0.0.1:{port}/act"),
        requests,
    }
}

/// A URL nobody listens on.
pub fn dead_url() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = l.local_addr().unwrap().port();
    drop(l);
    format!("http://127.0.0.1:{port}/act")
}
