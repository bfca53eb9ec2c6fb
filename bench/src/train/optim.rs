//! The optimizer: AdamW with a linear warmup and a cosine decay, after clipping the gradients'
//! global norm.
//!
//! The update is candle-nn's `AdamW` step for step (a test checks it bit for bit), but its
//! moments are kept here, in the open, so that a run saves them with its weights and resumes
//! exactly where it stopped; candle-nn keeps them private. Weight decay applies to matrices
//! only, not to biases, norm gains, LayerScale or the ViT's tokens, as is usual.

use std::collections::BTreeMap;

use anyhow::{anyhow, Result};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};

/// The optimizer's settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OptimSettings {
    /// Peak learning rate.
    pub lr: f64,
    /// Steps of linear warmup from 0.
    pub warmup: usize,
    /// The learning rate at the last step, as a fraction of the peak.
    pub final_lr_fraction: f64,
    /// Adam's betas.
    pub betas: (f64, f64),
    /// Adam's epsilon.
    pub eps: f64,
    /// Decoupled weight decay (matrices only).
    pub weight_decay: f64,
    /// Gradients are scaled down to this global norm when above it.
    pub clip_norm: f64,
}

impl Default for OptimSettings {
    fn default() -> Self {
        OptimSettings {
            lr: 1e-3,
            warmup: 100,
            final_lr_fraction: 0.1,
            betas: (0.9, 0.95),
            eps: 1e-8,
            weight_decay: 0.01,
            clip_norm: 1.0,
        }
    }
}

impl OptimSettings {
    /// The learning rate of step `step` (0-based) of `total`.
    pub fn lr_at(&self, step: usize, total: usize) -> f64 {
        if step < self.warmup {
            return self.lr * (step + 1) as f64 / self.warmup as f64;
        }
        let span = total.saturating_sub(self.warmup).max(1) as f64;
        let t = ((step - self.warmup) as f64 / span).min(1.0);
        let floor = self.lr * self.final_lr_fraction;
        floor + 0.5 * (self.lr - floor) * (1.0 + (std::f64::consts::PI * t).cos())
    }
}

/// One parameter and its moments.
struct Slot {
    key: String,
    var: Var,
    m: Var,
    v: Var,
    decay: bool,
}

/// AdamW over named parameters.
pub struct AdamW {
    slots: Vec<Slot>,
    /// Updates applied so far.
    pub t: usize,
    settings: OptimSettings,
}

/// What one step did.
#[derive(Clone, Copy, Debug)]
pub struct StepReport {
    /// The gradients' global norm before clipping.
    pub grad_norm: f64,
    /// The learning rate used.
    pub lr: f64,
}

impl AdamW {
    /// An optimizer over `params` (key, var), with zero moments. Matrices (2-D and up, except
    /// the keys `decay_exempt` says) get weight decay.
    pub fn new(
        params: &[(String, Var)],
        settings: OptimSettings,
        decay_exempt: impl Fn(&str) -> bool,
    ) -> Result<Self> {
        let slots = params
            .iter()
            .map(|(key, var)| {
                Ok(Slot {
                    key: key.clone(),
                    m: Var::zeros(var.shape(), var.dtype(), var.device())?,
                    v: Var::zeros(var.shape(), var.dtype(), var.device())?,
                    decay: var.rank() >= 2 && !decay_exempt(key),
                    var: var.clone(),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(AdamW {
            slots,
            t: 0,
            settings,
        })
    }

    /// Clips `grads` to the global norm, then applies one update at learning rate `lr`.
    pub fn step(&mut self, grads: &GradStore, lr: f64) -> Result<StepReport> {
        let mut sq = 0f64;
        for s in &self.slots {
            if let Some(g) = grads.get(&s.var) {
                sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
            }
        }
        let grad_norm = sq.sqrt();
        let clip = self.settings.clip_norm;
        let scale = if grad_norm > clip && grad_norm.is_finite() {
            clip / grad_norm
        } else {
            1.0
        };
        if !grad_norm.is_finite() {
            return Err(anyhow!(
                "the gradients are not finite (norm {grad_norm}): lower --lr"
            ));
        }
        self.t += 1;
        let (b1, b2) = self.settings.betas;
        let scale_m = 1.0 / (1.0 - b1.powi(self.t as i32));
        let scale_v = 1.0 / (1.0 - b2.powi(self.t as i32));
        for s in &self.slots {
            let Some(g) = grads.get(&s.var) else { continue };
            let g = if scale == 1.0 {
                g.clone()
            } else {
                (g * scale)?
            };
            let next_m = ((s.m.as_tensor() * b1)? + (&g * (1.0 - b1))?)?;
            let next_v = ((s.v.as_tensor() * b2)? + (g.sqr()? * (1.0 - b2))?)?;
            let decay = if s.decay {
                lr * self.settings.weight_decay
            } else {
                0.0
            };
            let theta = (s.var.as_tensor() * (1.0 - decay))?;
            let m_hat = (&next_m * scale_m)?;
            let v_hat = (&next_v * scale_v)?;
            let adjusted = (m_hat / (v_hat.sqrt()? + self.settings.eps)?)?;
            let next = (theta - (adjusted * lr)?)?;
            s.m.set(&next_m)?;
            s.v.set(&next_v)?;
            s.var.set(&next)?;
        }
        Ok(StepReport { grad_norm, lr })
    }

    /// The moments, as `m.KEY` and `v.KEY`, for saving.
    pub fn state(&self) -> BTreeMap<String, Tensor> {
        let mut out = BTreeMap::new();
        for s in &self.slots {
            out.insert(format!("m.{}", s.key), s.m.as_tensor().clone());
            out.insert(format!("v.{}", s.key), s.v.as_tensor().clone());
        }
        out
    }

    /// Restores moments saved by [`AdamW::state`] after `t` updates.
    pub fn restore(&mut self, state: &BTreeMap<String, Tensor>, t: usize) -> Result<()> {
        for s in &self.slots {
            for (name, var) in [("m", &s.m), ("v", &s.v)] {
                let key = format!("{name}.{}", s.key);
                let saved = state
                    .get(&key)
                    .ok_or_else(|| anyhow!("the optimizer state has no `{key}`"))?;
                var.set(saved)?;
            }
        }
        self.t = t;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};
    use candle_nn::Optimizer;

    #[test]
    fn the_update_is_candle_nns_adamw() {
        let dev = Device::Cpu;
        let init = Tensor::new(&[[0.3f32, -1.2], [2.0, 0.5]], &dev).unwrap();
        let target = Tensor::new(&[[1f32, 0.0], [0.0, 1.0]], &dev).unwrap();
        let ours = Var::from_tensor(&init).unwrap();
        let theirs = Var::from_tensor(&init).unwrap();
        let settings = OptimSettings {
            clip_norm: f64::INFINITY,
            ..OptimSettings::default()
        };
        let mut a = AdamW::new(&[("w".into(), ours.clone())], settings.clone(), |_| false).unwrap();
        let mut b = candle_nn::AdamW::new(
            vec![theirs.clone()],
            candle_nn::ParamsAdamW {
                lr: 0.01,
                beta1: settings.betas.0,
                beta2: settings.betas.1,
                eps: settings.eps,
                weight_decay: settings.weight_decay,
            },
        )
        .unwrap();
        for _ in 0..5 {
            let loss = |v: &Var| {
                (v.as_tensor() - &target)
                    .unwrap()
                    .sqr()
                    .unwrap()
                    .sum_all()
                    .unwrap()
            };
            a.step(&loss(&ours).backward().unwrap(), 0.01).unwrap();
            b.backward_step(&loss(&theirs)).unwrap();
        }
        let x = ours
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        let y = theirs
            .as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap();
        assert_eq!(x, y);
        assert_ne!(x, init.flatten_all().unwrap().to_vec1::<f32>().unwrap());
        assert_eq!(ours.dtype(), DType::F32);
    }

    #[test]
    fn clipping_bounds_the_step_and_the_schedule_warms_then_decays() {
        let s = OptimSettings {
            warmup: 10,
            ..OptimSettings::default()
        };
        assert!((s.lr_at(0, 100) - s.lr / 10.0).abs() < 1e-12);
        assert!((s.lr_at(9, 100) - s.lr).abs() < 1e-12);
        assert!(s.lr_at(50, 100) < s.lr && s.lr_at(50, 100) > s.lr * s.final_lr_fraction);
        assert!((s.lr_at(100, 100) - s.lr * s.final_lr_fraction).abs() < 1e-12);

        let dev = Device::Cpu;
        let w = Var::from_tensor(&Tensor::new(&[100f32], &dev).unwrap()).unwrap();
        let mut a = AdamW::new(&[("w".into(), w.clone())], s, |_| false).unwrap();
        let grads = (w.as_tensor() * 1000.0)
            .unwrap()
            .sum_all()
            .unwrap()
            .backward()
            .unwrap();
        let r = a.step(&grads, 0.1).unwrap();
        assert!((r.grad_norm - 1000.0).abs() < 1e-3, "{}", r.grad_norm);
        // Adam's first step moves each entry by about lr whatever the gradient's size.
        let moved = 100.0 - w.as_tensor().to_vec1::<f32>().unwrap()[0];
        assert!((moved - 0.1).abs() < 1e-3, "{moved}");
    }
}
