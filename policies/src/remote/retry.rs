//! What both remote clients share: the server a trial starts on, the policy id, and the
//! attempt loop (failover to the next server, exponential backoff, the attempt count in the
//! final error).

use std::time::Duration;

use crate::error::{PolicyError, Result};
use crate::policy::{EpisodeInfo, PolicyId};

/// The index of the server a trial starts on: trials spread round robin.
pub fn first_server(ep: &EpisodeInfo) -> usize {
    ep.trial as usize + ep.task.len()
}

/// The id of a remote policy: `remote`, with its servers as the checkpoint.
pub fn remote_id(urls: &[String]) -> PolicyId {
    PolicyId {
        name: "remote".into(),
        checkpoint: Some(urls.join(",")),
    }
}

/// Runs `once(url)` on server `first`, then the next ones, `retries` more times with a
/// doubling `backoff`; a bad reply is retried only when `retry_bad_replies`.
pub fn with_retries<T>(
    urls: &[String],
    first: usize,
    retries: u32,
    backoff: Duration,
    retry_bad_replies: bool,
    mut once: impl FnMut(&str) -> Result<T>,
) -> Result<T> {
    let attempts = retries + 1;
    let mut last: Option<PolicyError> = None;
    let mut backoff = backoff;
    for attempt in 0..attempts {
        let url = &urls[(first + attempt as usize) % urls.len()];
        match once(url) {
            Ok(r) => return Ok(r),
            Err(e @ PolicyError::BadReply { .. }) if !retry_bad_replies => return Err(e),
            Err(e) => last = Some(e),
        }
        if attempt + 1 < attempts {
            std::thread::sleep(backoff);
            backoff *= 2;
        }
    }
    Err(match last {
        Some(PolicyError::Transport { url, message }) => PolicyError::Transport {
            url,
            message: format!("{message} (after {attempts} attempts)"),
        },
        Some(e) => e,
        None => PolicyError::Transport {
            url: urls.first().cloned().unwrap_or_default(),
            message: "no attempt made".into(),
        },
    })
}
