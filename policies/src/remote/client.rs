//! A client for OpenVLA's deploy server (`POST /act`), shared by the parallel trials.
//!
//! Each trial starts on the server its index picks (round robin) and fails over to the next on
//! error. Every request has a timeout; failures are retried with exponential backoff up to a
//! bound; every reply is validated (seven finite values within physical ranges). A bad or
//! missing reply fails that trial with its reason, never the run.

use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};

use crate::error::{PolicyError, Result};
use crate::observation::Observation;
use crate::policy::{EpisodeInfo, Policy, PolicyId, Step};

use super::json_numpy;
use super::retry::{first_server, remote_id, with_retries};

/// Transport options.
#[derive(Clone, Debug)]
pub struct RemoteOptions {
    /// Per-request timeout (default 30 s: a 7B model on a GPU answers in about 0.2 s, ECoT's
    /// 1024-token reasoning in several seconds).
    pub timeout: Duration,
    /// Retries after the first attempt (default 2).
    pub retries: u32,
    /// First backoff; doubled each retry (default 200 ms).
    pub backoff: Duration,
    /// `unnorm_key` sent with each request (default `bridge_orig`).
    pub unnorm_key: Option<String>,
}

impl Default for RemoteOptions {
    fn default() -> Self {
        Self {
            timeout: Duration::from_secs(30),
            retries: 2,
            backoff: Duration::from_millis(200),
            unnorm_key: Some("bridge_orig".into()),
        }
    }
}

/// Servers shared by all trials.
#[derive(Debug)]
pub struct RemoteClient {
    urls: Vec<String>,
    options: RemoteOptions,
    agent: ureq::Agent,
}

/// A validated reply.
#[derive(Clone, Debug)]
pub struct Reply {
    /// The action.
    pub action: [f64; 7],
    /// Reasoning text, when the server sends it.
    pub text: Option<String>,
    /// Round-trip time.
    pub latency: Duration,
    /// The server that answered.
    pub url: String,
}

/// Physical bounds a Bridge action must lie in: 0.5 m and 2π per step, gripper in [-1, 1.5].
const BOUNDS: [(f64, f64); 7] = [
    (-0.5, 0.5),
    (-0.5, 0.5),
    (-0.5, 0.5),
    (-6.3, 6.3),
    (-6.3, 6.3),
    (-6.3, 6.3),
    (-1.0, 1.5),
];

impl RemoteClient {
    /// A client for these server URLs (e.g. `http://10.0.0.5:8000/act`).
    pub fn new(urls: Vec<String>, options: RemoteOptions) -> Result<Self> {
        if urls.is_empty() {
            return Err(PolicyError::Transport {
                url: String::new(),
                message: "no server URL given\nhint: --url http://HOST:PORT/act".into(),
            });
        }
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_global(Some(options.timeout))
            .http_status_as_error(false)
            .build()
            .into();
        Ok(Self {
            urls,
            options,
            agent,
        })
    }

    /// The server URLs.
    pub fn urls(&self) -> &[String] {
        &self.urls
    }

    /// Asks for an action, starting at server `first`, with retries and failover.
    pub fn act(
        &self,
        first: usize,
        rgb: &[u8],
        width: u32,
        height: u32,
        instruction: &str,
    ) -> Result<Reply> {
        let mut body = json!({
            "image": json_numpy::encode_image(rgb, width, height),
            "instruction": instruction,
        });
        if let Some(k) = &self.options.unnorm_key {
            body["unnorm_key"] = json!(k);
        }
        let body = body.to_string();
        let o = &self.options;
        with_retries(&self.urls, first, o.retries, o.backoff, true, |url| {
            self.once(url, &body)
        })
    }

    fn once(&self, url: &str, body: &str) -> Result<Reply> {
        let t0 = Instant::now();
        let transport = |message: String| PolicyError::Transport {
            url: url.to_string(),
            message,
        };
        let mut resp = self
            .agent
            .post(url)
            .header("content-type", "application/json")
            .send(body)
            .map_err(|e| transport(e.to_string()))?;
        let status = resp.status();
        let text = resp
            .body_mut()
            .read_to_string()
            .map_err(|e| transport(e.to_string()))?;
        if !status.is_success() {
            return Err(transport(format!("HTTP {status}: {}", short(&text))));
        }
        let (action, reasoning) = parse_reply(&text).map_err(|message| PolicyError::BadReply {
            url: url.to_string(),
            message,
        })?;
        Ok(Reply {
            action,
            text: reasoning,
            latency: t0.elapsed(),
            url: url.to_string(),
        })
    }
}

/// Reads and validates a reply: a 7-value array (plain or json_numpy), or an object with
/// `action` and an optional `reasoning` (or `text`) string.
pub fn parse_reply(text: &str) -> std::result::Result<([f64; 7], Option<String>), String> {
    let v: Value =
        serde_json::from_str(text).map_err(|e| format!("not JSON ({e}): {}", short(text)))?;
    let (action_v, reasoning) = match &v {
        Value::String(s) => return Err(format!("the server said \"{}\"", short(s))),
        Value::Object(m) if m.contains_key("action") => (
            m["action"].clone(),
            m.get("reasoning")
                .or_else(|| m.get("text"))
                .and_then(|t| t.as_str())
                .map(str::to_string),
        ),
        other => (other.clone(), None),
    };
    let values = json_numpy::decode_f64(&action_v)?;
    Ok((check_action(&values)?, reasoning))
}

/// Checks that `values` is one Bridge action: seven finite values within physical bounds.
pub(crate) fn check_action(values: &[f64]) -> std::result::Result<[f64; 7], String> {
    if values.len() != 7 {
        return Err(format!("{} values, expected 7", values.len()));
    }
    for (i, (v, (lo, hi))) in values.iter().zip(BOUNDS).enumerate() {
        if !v.is_finite() {
            return Err(format!("component {i} is {v}"));
        }
        if *v < lo || *v > hi {
            return Err(format!("component {i} = {v} is outside [{lo}, {hi}]"));
        }
    }
    Ok(std::array::from_fn(|i| values[i]))
}

pub(crate) fn short(s: &str) -> String {
    let t: String = s.chars().take(120).collect();
    if t.len() < s.len() {
        format!("{t}...")
    } else {
        t
    }
}

/// A policy served elsewhere.
#[derive(Clone, Debug)]
pub struct RemotePolicy {
    client: Arc<RemoteClient>,
    instruction: String,
    first: usize,
}

impl RemotePolicy {
    /// A policy on the shared client.
    pub fn new(client: Arc<RemoteClient>) -> Self {
        Self {
            client,
            instruction: String::new(),
            first: 0,
        }
    }
}

impl Policy for RemotePolicy {
    fn id(&self) -> PolicyId {
        remote_id(&self.client.urls)
    }

    fn reasons(&self) -> bool {
        true
    }

    fn reset(&mut self, ep: &EpisodeInfo) -> Result<()> {
        self.instruction = ep.instruction.clone();
        self.first = first_server(ep);
        Ok(())
    }

    fn act(&mut self, obs: &Observation) -> Result<Step> {
        let img = obs
            .primary()
            .ok_or_else(|| PolicyError::InvalidAction("no camera image to send".into()))?;
        let reply = self.client.act(
            self.first,
            &img.rgb,
            img.width,
            img.height,
            &self.instruction,
        )?;
        let mut step = Step::action(reply.action);
        if let Some(t) = &reply.text {
            step.reasoning = Some(crate::ecot::parse_chain(t).reasoning);
            step.raw_text = Some(t.clone());
        }
        step.info.insert(
            "latency_ms".into(),
            json!(reply.latency.as_secs_f64() * 1e3),
        );
        step.info.insert("server".into(), json!(reply.url));
        Ok(step)
    }
}
