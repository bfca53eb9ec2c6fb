//! A client for openpi's policy servers (`scripts/serve_policy.py`: a websocket server, msgpack
//! with NumPy arrays, see [`super::msgpack_numpy`]), shared by the parallel trials.
//!
//! The protocol: on connect the server sends its metadata; then each binary message is one
//! observation and each reply one action chunk `{"actions": [H, D]}`; an exception on the
//! server comes back as a text frame with its traceback. Each trial keeps its own connection
//! (opened on the first step, on the server its index picks) and plays each chunk's first
//! `replan_every` actions (all by default) before asking again, as openpi's action-chunk broker
//! does. Every read has a timeout; a failed request is retried with backoff on the next server,
//! over a new connection; a bad reply fails that trial, never the run.

use std::collections::VecDeque;
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rmpv::Value;
use serde_json::json;
use tungstenite::{Message, WebSocket};

use super::client::{check_action, short};
use super::msgpack_numpy::{self as mp, NdArray};
use super::retry::{first_server, remote_id, with_retries};
use crate::error::{PolicyError, Result};
use crate::geometry::bridge_state;
use crate::observation::Observation;
use crate::policy::{EpisodeInfo, Policy, PolicyId, Step};

/// Transport and observation options.
#[derive(Clone, Debug)]
pub struct OpenPiOptions {
    /// Connect and per-reply timeout (default 30 s).
    pub timeout: Duration,
    /// Retries after the first attempt (default 2).
    pub retries: u32,
    /// First backoff; doubled each retry (default 200 ms).
    pub backoff: Duration,
    /// Observation key of the camera image (`observation/image`, as openpi's examples).
    pub image_key: String,
    /// Observation key of the 7-D end-effector state `[x, y, z, roll, pitch, yaw, gripper]`.
    pub state_key: String,
    /// Observation key of the instruction (`prompt`).
    pub prompt_key: String,
    /// Actions played from each chunk before the next request (default: the whole chunk).
    pub replan_every: Option<usize>,
}

impl Default for OpenPiOptions {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(30),
            retries: 2,
            backoff: Duration::from_millis(200),
            image_key: "observation/image".into(),
            state_key: "observation/state".into(),
            prompt_key: "prompt".into(),
            replan_every: None,
        }
    }
}

/// openpi servers shared by all trials.
#[derive(Debug)]
pub struct OpenPiClient {
    urls: Vec<String>,
    options: OpenPiOptions,
}

/// One open connection.
pub struct Connection {
    ws: WebSocket<TcpStream>,
    /// The server's URL.
    pub url: String,
    /// What the server sent on connect.
    pub metadata: Value,
}

/// One validated reply.
#[derive(Clone, Debug)]
pub struct Chunk {
    /// The actions, in order.
    pub actions: Vec<[f64; 7]>,
    /// Reasoning text, when the server sends one (`reasoning` or `text`).
    pub text: Option<String>,
}

impl OpenPiClient {
    /// A client for `ws://HOST:PORT` servers.
    pub fn new(urls: Vec<String>, options: OpenPiOptions) -> Result<Self> {
        if urls.is_empty() {
            return Err(PolicyError::Transport {
                url: String::new(),
                message: "no server URL given\nhint: --url ws://HOST:8000".into(),
            });
        }
        for u in &urls {
            host_port(u)?;
        }
        Ok(Self { urls, options })
    }

    /// The server URLs.
    pub fn urls(&self) -> &[String] {
        &self.urls
    }

    /// Opens a connection and reads the server's metadata.
    pub fn connect(&self, url: &str) -> Result<Connection> {
        let t = |message: String| PolicyError::Transport {
            url: url.to_string(),
            message,
        };
        let addr = host_port(url)?
            .to_socket_addrs()
            .map_err(|e| t(e.to_string()))?
            .next()
            .ok_or_else(|| t("the host has no address".into()))?;
        let stream = TcpStream::connect_timeout(&addr, self.options.timeout)
            .map_err(|e| t(e.to_string()))?;
        stream
            .set_read_timeout(Some(self.options.timeout))
            .and_then(|_| stream.set_write_timeout(Some(self.options.timeout)))
            .and_then(|_| stream.set_nodelay(true))
            .map_err(|e| t(e.to_string()))?;
        let (mut ws, _) = tungstenite::client::client(url, stream)
            .map_err(|e| t(format!("websocket handshake: {e}")))?;
        let metadata = read_reply(&mut ws, url, self.options.timeout)?;
        Ok(Connection {
            ws,
            url: url.to_string(),
            metadata,
        })
    }

    /// The observation message of one step.
    pub fn observation(&self, obs: &Observation, instruction: &str) -> Result<Value> {
        let img = obs
            .primary()
            .ok_or_else(|| PolicyError::InvalidAction("no camera image to send".into()))?;
        let state = bridge_state(&obs.proprio.ee_pose, obs.proprio.gripper);
        // `+ 0.0` sends no negative zeros (NumPy's zeros are positive).
        let state: Vec<f32> = state.iter().map(|&v| v as f32 + 0.0).collect();
        let o = &self.options;
        Ok(Value::Map(vec![
            (
                Value::from(o.image_key.as_str()),
                mp::encode_array(&NdArray::image(&img.rgb, img.width, img.height)),
            ),
            (
                Value::from(o.state_key.as_str()),
                mp::encode_array(&NdArray::f32s(&state)),
            ),
            (Value::from(o.prompt_key.as_str()), Value::from(instruction)),
        ]))
    }

    /// Sends one observation over `conn` (reconnecting and failing over as needed) and returns
    /// the validated chunk.
    pub fn infer(
        &self,
        conn: &mut Option<Connection>,
        first: usize,
        obs: &Value,
    ) -> Result<(Chunk, String)> {
        let bytes = mp::pack(obs);
        let o = &self.options;
        // A malformed reply is the server's answer, not a transport accident: not retried.
        with_retries(&self.urls, first, o.retries, o.backoff, false, |url| {
            let result = self.exchange(conn, url, &bytes);
            // A connection that failed is not reused.
            if matches!(result, Err(PolicyError::Transport { .. })) {
                *conn = None;
            }
            result.map(|chunk| (chunk, url.to_string()))
        })
    }

    /// One request on `url`: connects when `conn` is not open to it, sends, reads the reply.
    fn exchange(&self, conn: &mut Option<Connection>, url: &str, bytes: &[u8]) -> Result<Chunk> {
        if conn.as_ref().is_none_or(|c| c.url != url) {
            *conn = Some(self.connect(url)?);
        }
        let c = conn.as_mut().expect("connected");
        c.ws.send(Message::binary(bytes.to_vec()))
            .map_err(|e| PolicyError::Transport {
                url: url.to_string(),
                message: format!("send: {e}"),
            })?;
        let reply = read_reply(&mut c.ws, url, self.options.timeout)?;
        parse_chunk(&reply).map_err(|message| PolicyError::BadReply {
            url: url.to_string(),
            message,
        })
    }
}

/// `HOST:PORT` of a `ws://HOST[:PORT][/path]` URL (port 80 when absent).
fn host_port(url: &str) -> Result<String> {
    let rest = url
        .strip_prefix("ws://")
        .ok_or_else(|| PolicyError::Transport {
            url: url.to_string(),
            message: "not a ws:// URL (wss:// is not supported)\nhint: --url ws://HOST:8000".into(),
        })?;
    let authority = rest.split('/').next().unwrap_or(rest);
    if authority.is_empty() {
        return Err(PolicyError::Transport {
            url: url.to_string(),
            message: "no host".into(),
        });
    }
    Ok(if authority.contains(':') {
        authority.to_string()
    } else {
        format!("{authority}:80")
    })
}

/// Reads one message: binary is msgpack; text is the server's error; pings are skipped.
fn read_reply(ws: &mut WebSocket<TcpStream>, url: &str, timeout: Duration) -> Result<Value> {
    let t = |message: String| PolicyError::Transport {
        url: url.to_string(),
        message,
    };
    loop {
        match ws.read() {
            Ok(Message::Binary(b)) => {
                return mp::unpack(&b).map_err(|message| PolicyError::BadReply {
                    url: url.to_string(),
                    message,
                })
            }
            Ok(Message::Text(s)) => {
                return Err(t(format!("the server failed: {}", short(s.as_str()))));
            }
            Ok(Message::Close(_)) => return Err(t("the server closed the connection".into())),
            Ok(_) => continue,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(t(format!("no reply within {:.1} s", timeout.as_secs_f64())));
            }
            Err(e) => return Err(t(e.to_string())),
        }
    }
}

/// Validates a reply: `actions` of shape `[H, 7]` or `[7]` (finite, in physical bounds), and an
/// optional `reasoning`/`text` string.
pub fn parse_chunk(reply: &Value) -> std::result::Result<Chunk, String> {
    let Value::Map(m) = reply else {
        return Err(format!("expected a map, got {}", short(&reply.to_string())));
    };
    let actions = mp::get(m, "actions").ok_or("no `actions` in the reply")?;
    let array = mp::decode_array(actions).ok_or("`actions` is not a NumPy array")??;
    let values = array.to_f64()?;
    let rows: Vec<&[f64]> = match array.shape.as_slice() {
        [7] => vec![&values[..]],
        [h, 7] if *h > 0 => values.chunks_exact(7).collect(),
        other => {
            return Err(format!(
                "`actions` has shape {other:?}, expected [H, 7] or [7]"
            ))
        }
    };
    let actions = rows
        .into_iter()
        .enumerate()
        .map(|(i, r)| check_action(r).map_err(|e| format!("action {i}: {e}")))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let text = ["reasoning", "text"]
        .iter()
        .find_map(|k| mp::get(m, k).and_then(|v| v.as_str()).map(str::to_string));
    Ok(Chunk { actions, text })
}

/// A policy behind an openpi server.
pub struct OpenPiPolicy {
    client: Arc<OpenPiClient>,
    conn: Option<Connection>,
    first: usize,
    instruction: String,
    queue: VecDeque<[f64; 7]>,
    text: Option<String>,
}

impl OpenPiPolicy {
    /// A policy on the shared client.
    pub fn new(client: Arc<OpenPiClient>) -> Self {
        Self {
            client,
            conn: None,
            first: 0,
            instruction: String::new(),
            queue: VecDeque::new(),
            text: None,
        }
    }
}

impl Policy for OpenPiPolicy {
    fn id(&self) -> PolicyId {
        remote_id(&self.client.urls)
    }

    fn reasons(&self) -> bool {
        true
    }

    fn reset(&mut self, ep: &EpisodeInfo) -> Result<()> {
        self.instruction = ep.instruction.clone();
        self.first = first_server(ep);
        self.queue.clear();
        self.text = None;
        Ok(())
    }

    fn act(&mut self, obs: &Observation) -> Result<Step> {
        let mut info = Vec::new();
        if self.queue.is_empty() {
            let t0 = Instant::now();
            let msg = self.client.observation(obs, &self.instruction)?;
            let (chunk, url) = self.client.infer(&mut self.conn, self.first, &msg)?;
            let keep = self
                .client
                .options
                .replan_every
                .unwrap_or(usize::MAX)
                .max(1);
            self.queue.extend(chunk.actions.into_iter().take(keep));
            self.text = chunk.text;
            info.push(("latency_ms", json!(t0.elapsed().as_secs_f64() * 1e3)));
            info.push(("server", json!(url)));
        }
        let action = self.queue.pop_front().expect("a chunk has an action");
        let mut step = Step::action(action);
        if let Some(t) = &self.text {
            step.reasoning = Some(crate::ecot::parse_chain(t).reasoning);
            step.raw_text = Some(t.clone());
        }
        for (k, v) in info {
            step.info.insert(k.into(), v);
        }
        step.info
            .insert("chunk_left".into(), json!(self.queue.len()));
        Ok(step)
    }
}
