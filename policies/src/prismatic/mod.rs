//! RAD, ECoT and ECoT-GT in-process: the OpenVLA (Prismatic) architecture in candle, loading
//! the released Hugging Face checkpoint folders as they are.
//!
//! Where it sits in the data flow: the runner hands a [`VlaPolicy`] the 256x256 camera image;
//! [`preprocess`] resizes and normalizes it for each [`vit`] backbone (DINOv2 + SigLIP, fused per
//! patch); the [`projector`] maps the patches into [`llama`]'s width, where they sit after BOS;
//! [`model`] decodes greedily, alone or, through a [`batcher`], in batches across the trials
//! running at once; [`policy`] turns the tokens into an ECoT chain (crate::ecot) and
//! a Bridge action (crate::openvla). [`config`] and [`weights`] read the checkpoint folder;
//! [`init`] lists the tensors of a model that starts from nothing (`sinkbench train`), which
//! trains through [`kernels`] and, on the CPU, the fused backward passes of [`grad_ops`];
//! [`threads`] sets candle's CPU threads once per process.
//!
//! The golden tests (tests/policies_golden.rs) check every stage against a tiny checkpoint of
//! the exact architecture built with timm and transformers (policies/reference/).

pub mod batcher;
pub mod config;
pub mod error;
pub mod grad_ops;
pub mod init;
pub mod kernels;
pub mod llama;
pub mod model;
pub mod policy;
pub mod preprocess;
pub mod projector;
pub mod threads;
pub mod vit;
pub mod weights;

pub use batcher::Batcher;
pub use config::VlaConfig;
pub use error::ModelError;
pub use kernels::Kernels;
pub use model::{Generation, GenerationRequest, PrismaticVla};
pub use policy::{checkpoint_hash, Preset, VlaOptions, VlaPolicy};
pub use threads::set_candle_threads;
