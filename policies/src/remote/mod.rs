//! Remote policies: evaluate checkpoints where they already run. Two protocols, each a codec
//! that only encodes and decodes and a client that owns transport, timeouts, retries and reply
//! validation: OpenVLA's deploy.py (`http://`, [`json_numpy`], [`client`]) and openpi's policy
//! servers (`ws://`, [`msgpack_numpy`], [`openpi`]).

pub mod client;
pub mod json_numpy;
pub mod msgpack_numpy;
pub mod openpi;
pub mod retry;

pub use client::{RemoteClient, RemoteOptions, RemotePolicy};
pub use openpi::{OpenPiClient, OpenPiOptions, OpenPiPolicy};
