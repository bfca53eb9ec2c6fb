//! Remote policies: evaluate checkpoints where they already run. The wire format
//! ([`json_numpy`]) only encodes and decodes; [`client`] owns transport, timeouts, retries and
//! reply validation, in one place.

pub mod client;
pub mod json_numpy;

pub use client::{RemoteClient, RemoteOptions, RemotePolicy};
