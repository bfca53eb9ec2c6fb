//! The trainable tensors: one candle `Var` per key of the architecture
//! (`prismatic::init::param_specs`), initialised from the seed and the key alone, so a
//! parameter's start does not depend on which others exist; saved and read back as
//! safetensors under those keys.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use anyhow::{anyhow, Context, Result};
use candle_core::{Device, Tensor, Var};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use sha2::{Digest, Sha256};
use sinkbench_policies::prismatic::init::{Init, ParamSpec};

/// The parameters, in key order.
pub struct Params {
    /// (key, var), sorted by key.
    pub vars: Vec<(String, Var)>,
}

fn key_seed(seed: u64, key: &str) -> u64 {
    let digest = Sha256::new()
        .chain_update(seed.to_le_bytes())
        .chain_update(key.as_bytes())
        .finalize();
    u64::from_le_bytes(digest[..8].try_into().expect("8 bytes"))
}

impl Params {
    /// Fresh parameters for `specs`.
    pub fn init(specs: &[ParamSpec], seed: u64, device: &Device) -> Result<Self> {
        let mut vars = Vec::with_capacity(specs.len());
        for p in specs {
            let n: usize = p.shape.iter().product();
            let values: Vec<f32> = match p.init {
                Init::Constant(c) => vec![c as f32; n],
                Init::Normal(std) => {
                    let mut rng = ChaCha8Rng::seed_from_u64(key_seed(seed, &p.key));
                    let normal =
                        Normal::new(0.0f32, std as f32).map_err(|e| anyhow!("{}: {e}", p.key))?;
                    (0..n).map(|_| normal.sample(&mut rng)).collect()
                }
            };
            let t = Tensor::from_vec(values, p.shape.as_slice(), device)?;
            vars.push((p.key.clone(), Var::from_tensor(&t)?));
        }
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        Ok(Params { vars })
    }

    /// The tensors under their keys (the `Var`s' own tensors: modules built from them train).
    pub fn tensors(&self) -> BTreeMap<String, Tensor> {
        self.vars
            .iter()
            .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
            .collect()
    }

    /// Parameters in all.
    pub fn count(&self) -> usize {
        self.vars.iter().map(|(_, v)| v.elem_count()).sum()
    }

    /// Writes them to `path` (safetensors), through a temporary file and a rename.
    pub fn save(&self, path: &Path) -> Result<()> {
        save_tensors(&self.tensors(), path)
    }

    /// Sets every parameter from a file [`Params::save`] wrote.
    pub fn load(&self, path: &Path, device: &Device) -> Result<()> {
        let saved = candle_core::safetensors::load(path, device)
            .with_context(|| format!("reading {}", path.display()))?;
        for (key, var) in &self.vars {
            let t = saved
                .get(key)
                .ok_or_else(|| anyhow!("{} has no `{key}`", path.display()))?;
            var.set(t)
                .with_context(|| format!("{}: `{key}`", path.display()))?;
        }
        Ok(())
    }
}

/// Writes `tensors` to `path` as safetensors, atomically.
pub fn save_tensors(tensors: &BTreeMap<String, Tensor>, path: &Path) -> Result<()> {
    let map: HashMap<String, Tensor> = tensors
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let tmp = path.with_extension("safetensors.tmp");
    candle_core::safetensors::save(&map, &tmp)
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
