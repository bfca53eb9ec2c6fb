//! The checkpoint's tensors: its safetensors shards, memory-mapped, read under their own key
//! names (`vision_backbone.featurizer.blocks.0.attn.qkv.weight`, `language_model.model.layers.0
//! .self_attn.q_proj.weight`, ...). Every read states the shape the architecture expects, so a
//! mismatched checkpoint fails at load time naming the key and both shapes.
//!
//! The same reads serve training: [`Weights::from_tensors`] wraps in-memory tensors (candle
//! `Var`s, `crate::prismatic` model code unchanged), so the model that trains is the model
//! that loads, and the `Var`s saved under their keys are a checkpoint folder.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use candle_core::safetensors::MmapedSafetensors;
use candle_core::{DType, Device, Tensor};

use super::config::{hint_download, read};
use super::error::{ModelError, Result};

/// Where the tensors live.
enum Source {
    /// A checkpoint folder's shards, memory-mapped.
    Mapped(MmapedSafetensors),
    /// Tensors already in memory (a model being trained).
    Memory(BTreeMap<String, Tensor>),
}

/// All tensors of one checkpoint folder.
pub struct Weights {
    source: Source,
    files: Vec<PathBuf>,
    keys: BTreeSet<String>,
    device: Device,
    dtype: DType,
}

impl Weights {
    /// Maps the shards of `dir`: those `model.safetensors.index.json` names, else every
    /// `model*.safetensors`. Tensors are converted to `dtype` on `device` as they are read.
    pub fn open(dir: &Path, device: &Device, dtype: DType) -> Result<Self> {
        let files = shard_files(dir)?;
        // SAFETY: the files are memory-mapped read-only; like every mmap user (candle,
        // safetensors, PyTorch) we rely on no other process truncating a checkpoint while it
        // is being evaluated. Nothing is written through the mapping.
        #[allow(unsafe_code)]
        let st = unsafe { MmapedSafetensors::multi(&files) }.map_err(|e| ModelError::Config {
            path: dir.to_path_buf(),
            message: format!("cannot map the safetensors shards: {e}"),
        })?;
        let keys = st.tensors().into_iter().map(|(k, _)| k).collect();
        Ok(Weights {
            source: Source::Mapped(st),
            files,
            keys,
            device: device.clone(),
            dtype,
        })
    }

    /// In-memory tensors under their checkpoint keys (a model being trained: each tensor is
    /// a `Var`'s, so the modules built from them carry its gradient). Reads return the tensor
    /// itself when it has `dtype` already.
    pub fn from_tensors(tensors: BTreeMap<String, Tensor>, device: &Device, dtype: DType) -> Self {
        Weights {
            keys: tensors.keys().cloned().collect(),
            source: Source::Memory(tensors),
            files: Vec::new(),
            device: device.clone(),
            dtype,
        }
    }

    /// A view of the keys under `prefix.`.
    pub fn scope(&self, prefix: &str) -> Scope<'_> {
        Scope {
            weights: self,
            prefix: prefix.to_string(),
        }
    }

    /// Whether the checkpoint has `key`.
    pub fn has(&self, key: &str) -> bool {
        self.keys.contains(key)
    }

    /// The shape of `key` in the file.
    pub fn shape(&self, key: &str) -> Result<Vec<usize>> {
        match &self.source {
            Source::Mapped(st) => Ok(st.get(key).map_err(|_| self.missing(key))?.shape().to_vec()),
            Source::Memory(map) => Ok(map
                .get(key)
                .ok_or_else(|| self.missing(key))?
                .dims()
                .to_vec()),
        }
    }

    /// Reads `key`, which must have `shape`.
    pub fn get(&self, key: &str, shape: &[usize]) -> Result<Tensor> {
        let found = self.shape(key)?;
        if found != shape {
            return Err(ModelError::ShapeMismatch {
                key: key.to_string(),
                expected: shape.to_vec(),
                found,
            });
        }
        let tensor = match &self.source {
            Source::Mapped(st) => st.load(key, &self.device)?,
            Source::Memory(map) => map.get(key).ok_or_else(|| self.missing(key))?.clone(),
        };
        // Both are no-ops (the same tensor, gradient and all) when nothing needs converting.
        Ok(tensor.to_dtype(self.dtype)?.contiguous()?)
    }

    fn missing(&self, key: &str) -> ModelError {
        let parent = key.rsplit_once('.').map(|(p, _)| p).unwrap_or("");
        let near: Vec<&str> = self
            .keys
            .iter()
            .filter(|k| !parent.is_empty() && k.starts_with(parent))
            .take(4)
            .map(String::as_str)
            .collect();
        let hint = if near.is_empty() && self.files.is_empty() {
            "the in-memory model has no such tensor".to_string()
        } else if near.is_empty() {
            "the checkpoint is not an OpenVLA-family (Prismatic dinosiglip + Llama-2) model, or a shard is missing".to_string()
        } else {
            format!("keys under `{parent}`: {}", near.join(", "))
        };
        ModelError::MissingTensor {
            key: key.to_string(),
            files: self
                .files
                .iter()
                .filter_map(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
                .collect::<Vec<_>>()
                .join(", "),
            hint,
        }
    }

    /// The device tensors are read onto.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The dtype tensors are read as.
    pub fn dtype(&self) -> DType {
        self.dtype
    }
}

/// The keys under one prefix, e.g. `language_model.model.layers.3`.
#[derive(Clone)]
pub struct Scope<'a> {
    weights: &'a Weights,
    prefix: String,
}

impl<'a> Scope<'a> {
    /// The scope one level down.
    pub fn pp(&self, name: impl std::fmt::Display) -> Scope<'a> {
        Scope {
            weights: self.weights,
            prefix: format!("{}.{name}", self.prefix),
        }
    }

    /// The full key of `name`.
    pub fn key(&self, name: &str) -> String {
        format!("{}.{name}", self.prefix)
    }

    /// Reads `name`, which must have `shape`.
    pub fn get(&self, name: &str, shape: &[usize]) -> Result<Tensor> {
        self.weights.get(&self.key(name), shape)
    }

    /// Whether `name` exists.
    pub fn has(&self, name: &str) -> bool {
        self.weights.has(&self.key(name))
    }

    /// The shape of `name` in the file.
    pub fn shape(&self, name: &str) -> Result<Vec<usize>> {
        self.weights.shape(&self.key(name))
    }

    /// A `Linear` layer (`weight` `[out, in]`, optional `bias` `[out]`).
    pub fn linear(
        &self,
        name: &str,
        input: usize,
        output: usize,
        bias: bool,
    ) -> Result<candle_nn::Linear> {
        let s = self.pp(name);
        let w = s.get("weight", &[output, input])?;
        let b = if bias {
            Some(s.get("bias", &[output])?)
        } else {
            None
        };
        Ok(candle_nn::Linear::new(w, b))
    }

    /// A `LayerNorm` with weight and bias.
    pub fn layer_norm(&self, name: &str, dim: usize, eps: f64) -> Result<candle_nn::LayerNorm> {
        let s = self.pp(name);
        Ok(candle_nn::LayerNorm::new(
            s.get("weight", &[dim])?,
            s.get("bias", &[dim])?,
            eps,
        ))
    }
}

/// The shard files of a checkpoint folder.
fn shard_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let index = dir.join("model.safetensors.index.json");
    if index.exists() {
        let text = read(&index, "the shard index")?;
        let json: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| ModelError::Config {
                path: index.clone(),
                message: e.to_string(),
            })?;
        let map = json
            .get("weight_map")
            .and_then(|m| m.as_object())
            .ok_or_else(|| ModelError::Config {
                path: index.clone(),
                message: "no `weight_map` object".into(),
            })?;
        let names: BTreeSet<&str> = map.values().filter_map(|v| v.as_str()).collect();
        let mut files = Vec::new();
        for name in names {
            let path = dir.join(name);
            if !path.exists() {
                return Err(ModelError::MissingFile {
                    hint: hint_download(&path),
                    path,
                    what: "a weight shard the index names",
                });
            }
            files.push(path);
        }
        return Ok(files);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|source| ModelError::Io {
            path: dir.to_path_buf(),
            source,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("model") && n.ends_with(".safetensors"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(ModelError::MissingFile {
            hint: hint_download(&index),
            path: dir.join("model.safetensors"),
            what: "the weights (model*.safetensors)",
        });
    }
    Ok(files)
}
