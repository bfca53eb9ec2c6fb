//! The training loop: set up (data, tokenizer, config, parameters), resume from the last saved
//! step when the folder has one, then step, validate, save.
//!
//! The output folder:
//! - `config.json`, `tokenizer.json`, `model.safetensors`: the checkpoint, as evaluation loads
//!   it (the weights of the last saved step);
//! - `train/options.json`: what the run was asked, checked again on resume;
//! - `train/ckpt/{model,optimizer}.safetensors` and `train/ckpt/state.json`: the last saved
//!   step ([`super::ckpt`]);
//! - `train/loss.csv`, `train/loss.png`: the curves.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use candle_core::{DType, Device};
use indicatif::{ProgressBar, ProgressStyle};
use sinkbench_policies::prismatic::config::VlaConfig;
use sinkbench_policies::prismatic::init::param_specs;
use sinkbench_policies::prismatic::weights::Weights;
use sinkbench_policies::prismatic::{Kernels, PrismaticVla};

use super::batch::loss_and_grads;
use super::checks;
use super::ckpt;
use super::curves::{self, LossRow};
use super::data::{self, RawFrame, Selection};
use super::draw::{Sampler, Side};
use super::init_from;
use super::optim::AdamW;
use super::params::Params;
use super::sequences::{sequences, shorten_chains};
use super::validate::validate;
use super::vocab;
use super::TrainOptions;
use crate::dataset::DatasetKind;

/// What a run did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TrainSummary {
    /// The checkpoint folder.
    pub out: PathBuf,
    /// Steps done (all of them once finished).
    pub steps: usize,
    /// The step it resumed from (0: a fresh start).
    pub resumed_from: usize,
    /// Parameters.
    pub params: usize,
    /// Tokenizer ids (action bins included).
    pub vocab: usize,
    /// Training and validation frames (robot, human).
    pub frames: [usize; 4],
    /// Mean training loss of the last 20 steps.
    pub final_loss: f64,
    /// The last validation losses (robot, robot action tokens, human).
    pub final_val: [Option<f64>; 3],
    /// Wall seconds of this sitting's steps.
    pub seconds: f64,
}

/// Trains `opts` into `out` (resuming what is there), with a progress bar when `progress`;
/// with `until`, this sitting stops (saved) after that step, and a later call goes on.
pub fn train(
    opts: &TrainOptions,
    out: &Path,
    device: &Device,
    progress: bool,
    until: Option<usize>,
) -> Result<TrainSummary> {
    checks::check(opts)?;
    std::fs::create_dir_all(out.join("train"))
        .with_context(|| format!("creating {}", out.display()))?;
    let _lock = crate::folder_lock::FolderLock::acquire(out, "train")?;
    checks::same_options(out, opts)?;

    let spec = opts.size.spec();
    let log = |m: String| {
        if progress {
            eprintln!("{m}");
        }
    };
    let (mut robot, mut human) = load(opts, spec.image, &log)?;
    let chain_tags = opts.chain_tags()?;
    if !chain_tags.is_full() {
        shorten_chains(&mut robot, &chain_tags, &opts.robot)?;
        if let Some(path) = &opts.human {
            shorten_chains(&mut human, &chain_tags, path)?;
        }
    }
    let texts = vocab::training_texts(&robot, &human, opts.gripper_in_prompt);
    let tokenizer = match &opts.init {
        // A fine-tune keeps the ids its weights were trained with.
        Some(init) => init_from::tokenizer(init)?,
        None => vocab::tokenizer_of(&texts)?,
    };
    let tok_text = tokenizer
        .to_string(false)
        .map_err(|e| anyhow!("serializing the tokenizer: {e}"))?;
    let vocab = tokenizer.get_vocab_size(true);
    let mut config_json = spec.config_json(vocab);
    if opts.gripper_in_prompt {
        config_json["sinkbench_gripper_in_prompt"] = true.into();
    }
    if !chain_tags.is_full() {
        config_json["sinkbench_chain"] = chain_tags.names().into();
    }
    if let Some(init) = &opts.init {
        init_from::check_config(init, &config_json)?;
        init_from::check_coverage(init, &tokenizer, &texts)?;
    }
    write_if_changed(&out.join("tokenizer.json"), &tok_text, "tokenizer.json")?;
    write_if_changed(
        &out.join("config.json"),
        &serde_json::to_string_pretty(&config_json)?,
        "config.json",
    )?;
    // The model trains under the config.json it saves, gripper key and all.
    let config: VlaConfig =
        serde_json::from_value(config_json).context("the checkpoint's config.json")?;

    let split_robot = sequences(opts, &tokenizer, &robot, false)?;
    let split_human = sequences(opts, &tokenizer, &human, true)?;
    if split_robot.train.is_empty() {
        bail!("{}: no training frames", opts.robot.display());
    }
    if opts.recipe.uses_human() && split_human.train.is_empty() {
        bail!("recipe {} needs human-hand training frames", opts.recipe);
    }

    let specs = param_specs(&config, &spec.vits());
    let params = Params::init(&specs, opts.seed, device)?;
    let weights = Weights::from_tensors(params.tensors(), device, DType::F32);
    let model =
        PrismaticVla::from_weights(out, config, &weights, tokenizer, Kernels::Differentiable)?;
    let mut opt = AdamW::new(&params.vars, opts.optim.clone(), |k| {
        k.ends_with("pos_embed") || k.ends_with("cls_token") || k.ends_with("reg_token")
    })?;
    let start = match ckpt::resume(out, &params, &mut opt, device)? {
        Some(step) => {
            log(format!("resuming {} from step {step}", out.display()));
            step
        }
        None => {
            if let Some(init) = &opts.init {
                params.load(&init_from::weights(init), device)?;
                log(format!("starting from the weights of {}", init.display()));
            }
            0
        }
    };
    let csv_path = out.join("train/loss.csv");
    let mut rows = curves::read(&csv_path, start)?;

    let bar = bar(progress, opts.steps, start)?;
    let t0 = Instant::now();
    let sampler = Sampler::new(
        opts,
        spec.image,
        model.tokenizer(),
        Side {
            frames: &robot,
            split: &split_robot,
        },
        Side {
            frames: &human,
            split: &split_human,
        },
    )?;
    let stop = until.unwrap_or(opts.steps).min(opts.steps);
    for step in start..stop {
        let ts = Instant::now();
        let drawn = sampler.draw(step)?;
        let (loss, grads) = loss_and_grads(
            &model,
            &sampler.examples(&drawn),
            spec.image,
            opts.batch_parts,
            &params.vars,
        )?;
        if !loss.is_finite() {
            bail!("step {}: the loss is {loss}: lower --lr", step + 1);
        }
        let lr = opts.optim.lr_at(step, opts.steps);
        let report = opt.step(&grads, lr)?;
        drop(grads);
        let done = step + 1;
        let mut row = LossRow {
            step: done,
            lr,
            loss,
            grad_norm: report.grad_norm,
            samples_per_s: opts.batch as f64 / ts.elapsed().as_secs_f64().max(1e-9),
            ..LossRow::default()
        };
        if done % opts.eval_every == 0 || done == opts.steps {
            let (v, va) = validate(&model, &split_robot, &robot, opts, spec.image, true)?;
            row.val_loss = v;
            row.val_action_loss = va;
            if opts.recipe.uses_human() {
                row.val_human_loss =
                    validate(&model, &split_human, &human, opts, spec.image, false)?.0;
            }
        }
        if progress && bar.is_hidden() && row.val_loss.is_some() {
            // No terminal (a log file): a line at each validation instead of the bar.
            let left = t0.elapsed().as_secs_f64() / (done - start) as f64 * (stop - done) as f64;
            eprintln!(
                "step {done}/{} loss {loss:.3} val {:.3} (actions {:.3}) · {:.1} samples/s · {:.0} s left",
                opts.steps,
                row.val_loss.unwrap_or(f64::NAN),
                row.val_action_loss.unwrap_or(f64::NAN),
                row.samples_per_s,
                left
            );
        }
        bar.set_message(format!(
            "loss {loss:.3}{} · {:.1} samples/s",
            row.val_loss
                .map(|v| format!(" (val {v:.3})"))
                .unwrap_or_default(),
            row.samples_per_s
        ));
        bar.set_position(done as u64);
        rows.push(row);
        if done % opts.save_every == 0 || done == stop {
            ckpt::save(out, &params, &opt, done)?;
            curves::write(&csv_path, &rows)?;
            curves::plot(
                &out.join("train/loss.png"),
                &rows,
                &format!("{} {} (seed {})", opts.recipe, opts.size.name(), opts.seed),
            )?;
        }
    }
    bar.finish_and_clear();
    let tail = &rows[rows.len().saturating_sub(20)..];
    let last_val = |f: fn(&LossRow) -> Option<f64>| rows.iter().rev().find_map(f);
    Ok(TrainSummary {
        out: out.to_path_buf(),
        steps: stop.max(start),
        resumed_from: start,
        params: params.count(),
        vocab,
        frames: [
            split_robot.train.len(),
            split_robot.val.len(),
            split_human.train.len(),
            split_human.val.len(),
        ],
        final_loss: tail.iter().map(|r| r.loss).sum::<f64>() / tail.len().max(1) as f64,
        final_val: [
            last_val(|r| r.val_loss),
            last_val(|r| r.val_action_loss),
            last_val(|r| r.val_human_loss),
        ],
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The run's frames at `side` pixels: the robot dataset's, and the human videos' for a recipe
/// that uses them, each refused when it is the other kind.
fn load(
    opts: &TrainOptions,
    side: usize,
    log: &dyn Fn(String),
) -> Result<(Vec<RawFrame>, Vec<RawFrame>)> {
    log(format!("reading {} ...", opts.robot.display()));
    let robot_selection = Selection {
        axis: None,
        done_frames: opts.done_frames,
        caps: Vec::new(),
        drop_noops: opts.drop_noops,
    };
    let (kind, robot) = data::load(&opts.robot, side, &robot_selection)?;
    if kind != DatasetKind::Robot {
        bail!(
            "{}: --robot needs a robot dataset, this one is {kind:?}",
            opts.robot.display()
        );
    }
    let human = match (&opts.human, opts.recipe.uses_human()) {
        (Some(path), true) => {
            log(format!("reading {} ...", path.display()));
            let selection = Selection {
                axis: opts.axis,
                done_frames: opts.done_frames,
                caps: opts.human_caps.clone(),
                drop_noops: false,
            };
            let (kind, frames) = data::load(path, side, &selection)?;
            if kind != DatasetKind::Hand {
                bail!(
                    "{}: --human needs a human-hand dataset, this one is {kind:?}",
                    path.display()
                );
            }
            frames
        }
        _ => Vec::new(),
    };
    Ok((robot, human))
}

/// The progress bar of `steps`, at `start`; hidden without `progress`.
fn bar(progress: bool, steps: usize, start: usize) -> Result<ProgressBar> {
    if !progress {
        return Ok(ProgressBar::hidden());
    }
    let b = crate::progress::bar(steps as u64);
    b.set_style(
        ProgressStyle::with_template(
            "{spinner} train {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
        )
        .map_err(|e| anyhow!("{e}"))?,
    );
    b.set_position(start as u64);
    Ok(b)
}

/// Writes `text` to `path`; on a resumed run it must be what is there.
fn write_if_changed(path: &Path, text: &str, what: &str) -> Result<()> {
    if path.exists() {
        let before = std::fs::read_to_string(path)?;
        if before != text {
            bail!(
                "{}: the {what} this run builds differs from the one there (the datasets changed?)\nhint: train into another --out",
                path.display()
            );
        }
        return Ok(());
    }
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}
