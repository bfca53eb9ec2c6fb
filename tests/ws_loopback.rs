//! An openpi-style policy server on loopback (websocket, msgpack with NumPy arrays), with
//! faults to inject: it answers chunks, fails with a traceback, stalls, sends garbage, hangs up.

#![allow(dead_code)]

use std::net::TcpListener;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;

use rmpv::Value;
use sinkbench_policies::remote::msgpack_numpy::{self as mp, NdArray};
use tungstenite::Message;

/// What the server does with observation number `n` (from 0, over all connections).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Behaviour {
    /// A chunk of `h` actions; action `i` has dx = (n * 100 + i) * 1e-5 and gripper 1.
    Chunk(usize),
    /// A text frame with a traceback, as openpi's server sends on an exception, then close.
    Traceback,
    /// Sleep, then answer a chunk of one.
    Stall(Duration),
    /// Binary bytes that are not msgpack.
    Garbage,
    /// Actions of shape [2, 6].
    WrongShape,
    /// Answer a chunk of one, then hang up.
    AnswerThenClose,
}

/// A running server.
pub struct WsServer {
    /// `ws://127.0.0.1:PORT`.
    pub url: String,
    /// Observations received.
    pub requests: Arc<AtomicUsize>,
    /// Connections accepted.
    pub connections: Arc<AtomicUsize>,
}

/// The dx of action `i` of the chunk answering observation `n`.
pub fn dx(n: usize, i: usize) -> f64 {
    ((n * 100 + i) as f32 * 1e-5) as f64
}

fn chunk(n: usize, h: usize, cols: usize) -> Value {
    let mut data = Vec::new();
    for i in 0..h {
        for c in 0..cols {
            let v: f32 = match c {
                0 => (n * 100 + i) as f32 * 1e-5,
                6 => 1.0,
                _ => 0.0,
            };
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let a = NdArray {
        dtype: "<f4".into(),
        shape: vec![h, cols],
        data,
    };
    Value::Map(vec![(Value::from("actions"), mp::encode_array(&a))])
}

/// Checks an observation as openpi's examples send it; returns why it is malformed.
fn check(obs: &Value) -> Result<(), String> {
    let Value::Map(m) = obs else {
        return Err("not a map".into());
    };
    let img = mp::decode_array(mp::get(m, "observation/image").ok_or("no image")?)
        .ok_or("image not an array")??;
    if img.dtype != "|u1" || img.shape.len() != 3 || img.shape[2] != 3 {
        return Err(format!("image {:?} {}", img.shape, img.dtype));
    }
    let state = mp::decode_array(mp::get(m, "observation/state").ok_or("no state")?)
        .ok_or("state not an array")??;
    if state.shape != vec![7] || state.dtype != "<f4" {
        return Err(format!("state {:?} {}", state.shape, state.dtype));
    }
    mp::get(m, "prompt")
        .and_then(|p| p.as_str())
        .ok_or("no prompt")?;
    Ok(())
}

/// Starts a server whose answer to observation `n` is `behave(n)`.
pub fn serve_ws(behave: impl Fn(usize) -> Behaviour + Send + Sync + 'static) -> WsServer {
    let listener = TcpListener::bind("127.0.0.1:0").expect("bind loopback");
    let url = format!("ws://{}", listener.local_addr().unwrap());
    let requests = Arc::new(AtomicUsize::new(0));
    let connections = Arc::new(AtomicUsize::new(0));
    let behave = Arc::new(behave);
    let (req, conns) = (requests.clone(), connections.clone());
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(stream) = stream else { continue };
            conns.fetch_add(1, Ordering::SeqCst);
            let (req, behave) = (req.clone(), behave.clone());
            std::thread::spawn(move || {
                let Ok(mut ws) = tungstenite::accept(stream) else {
                    return;
                };
                let meta = Value::Map(vec![(Value::from("server"), Value::from("loopback"))]);
                if ws.send(Message::binary(mp::pack(&meta))).is_err() {
                    return;
                }
                loop {
                    let msg = match ws.read() {
                        Ok(Message::Binary(b)) => b,
                        Ok(Message::Close(_)) | Err(_) => return,
                        Ok(_) => continue,
                    };
                    let n = req.fetch_add(1, Ordering::SeqCst);
                    let obs = match mp::unpack(&msg) {
                        Ok(v) => v,
                        Err(e) => {
                            let _ = ws.send(Message::text(format!("bad request: {e}")));
                            return;
                        }
                    };
                    if let Err(e) = check(&obs) {
                        let _ = ws.send(Message::text(format!("Traceback: bad observation: {e}")));
                        return;
                    }
                    let reply = match behave(n) {
                        Behaviour::Chunk(h) => chunk(n, h, 7),
                        Behaviour::Stall(d) => {
                            std::thread::sleep(d);
                            chunk(n, 1, 7)
                        }
                        Behaviour::WrongShape => chunk(n, 2, 6),
                        Behaviour::Garbage => {
                            let _ = ws.send(Message::binary(vec![0xc1, 0xff, 0x00]));
                            continue;
                        }
                        Behaviour::Traceback => {
                            let _ = ws.send(Message::text(
                                "Traceback (most recent call last):\n  RuntimeError: CUDA out of memory",
                            ));
                            let _ = ws.close(None);
                            return;
                        }
                        Behaviour::AnswerThenClose => {
                            let _ = ws.send(Message::binary(mp::pack(&chunk(n, 1, 7))));
                            let _ = ws.close(None);
                            let _ = ws.flush();
                            return;
                        }
                    };
                    if ws.send(Message::binary(mp::pack(&reply))).is_err() {
                        return;
                    }
                }
            });
        }
    });
    WsServer {
        url,
        requests,
        connections,
    }
}
