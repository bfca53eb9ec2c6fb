//! The training loop: set up (data, tokenizer, config, parameters), resume from the last saved
//! step when the folder has one, then step, validate, save.
//!
//! The output folder:
//! - `config.json`, `tokenizer.json`, `model.safetensors`: the checkpoint, as evaluation loads
//!   it (the weights of the last saved step);
//! - `train/options.json`: what the run was asked, checked again on resume;
//! - `train/ckpt/{model,optimizer}.safetensors` and `train/ckpt/state.json`: the last saved
//!   step, written to `train/next/` and renamed into place, so a kill at any moment leaves
//!   a whole one;
//! - `train/loss.csv`, `train/loss.png`: the curves.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};
use candle_core::{DType, Device};
use indicatif::{ProgressBar, ProgressStyle};
use sinkbench_policies::ecot::prompt::{ecot_prompt, gripper_note, openvla_prompt};
use sinkbench_policies::ecot::{ChainTags, Tag};
use sinkbench_policies::openvla::ActionTokenizer;
use sinkbench_policies::prismatic::config::VlaConfig;
use sinkbench_policies::prismatic::init::param_specs;
use sinkbench_policies::prismatic::weights::Weights;
use sinkbench_policies::prismatic::{Kernels, PrismaticVla};
use tokenizers::Tokenizer;

use super::augment;
use super::batch::{forward, Example};
use super::curves::{self, LossRow};
use super::data::{self, validation_episodes, RawFrame, Selection};
use super::init_from;
use super::optim::AdamW;
use super::params::{save_tensors, Params};
use super::recipe::{FrameText, Sequence, SequenceBuilder};
use super::vocab::VocabBuilder;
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

/// The last saved step.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct SavedState {
    step: usize,
}

struct Split {
    train: Vec<(usize, Sequence)>,
    val: Vec<(usize, Sequence)>,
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
    check(opts)?;
    std::fs::create_dir_all(out.join("train"))
        .with_context(|| format!("creating {}", out.display()))?;
    let _lock = crate::folder_lock::FolderLock::acquire(out, "train")?;
    let options_path = out.join("train/options.json");
    let options_text = serde_json::to_string_pretty(opts)?;
    if options_path.exists() {
        let before: TrainOptions =
            serde_json::from_str(&std::fs::read_to_string(&options_path)?)
                .with_context(|| format!("reading {}", options_path.display()))?;
        if &before != opts {
            bail!(
                "{} was trained with other options:\n{}\nhint: pass the same options to resume, or another --out",
                out.display(),
                differences(&before, opts)
            );
        }
    }
    std::fs::write(&options_path, &options_text)?;

    let spec = opts.size.spec();
    let log = |m: String| {
        if progress {
            eprintln!("{m}");
        }
    };
    log(format!("reading {} ...", opts.robot.display()));
    let robot_selection = Selection {
        axis: None,
        done_frames: opts.done_frames,
        caps: Vec::new(),
        drop_noops: opts.drop_noops,
    };
    let (kind, mut robot) = data::load(&opts.robot, spec.image, &robot_selection)?;
    if kind != DatasetKind::Robot {
        bail!(
            "{}: --robot needs a robot dataset, this one is {kind:?}",
            opts.robot.display()
        );
    }
    let mut human = match (&opts.human, opts.recipe.uses_human()) {
        (Some(path), true) => {
            log(format!("reading {} ...", path.display()));
            let selection = Selection {
                axis: opts.axis,
                done_frames: opts.done_frames,
                caps: opts.human_caps.clone(),
                drop_noops: false,
            };
            let (kind, frames) = data::load(path, spec.image, &selection)?;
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

    let chain_tags = opts.chain_tags()?;
    if !chain_tags.is_full() {
        shorten_chains(&mut robot, &chain_tags, &opts.robot)?;
        if let Some(path) = &opts.human {
            shorten_chains(&mut human, &chain_tags, path)?;
        }
    }
    let texts = training_texts(&robot, &human, opts.gripper_in_prompt);
    let tokenizer = match &opts.init {
        // A fine-tune keeps the ids its weights were trained with.
        Some(init) => init_from::tokenizer(init)?,
        None => build_tokenizer(&texts)?,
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

    // Resume.
    let ckpt = out.join("train/ckpt");
    let mut start = 0;
    if !ckpt.join("state.json").exists() && out.join("train/old/state.json").exists() {
        // A kill between the two renames of a save: the previous step is whole.
        std::fs::rename(out.join("train/old"), &ckpt)?;
    }
    if ckpt.join("state.json").exists() {
        let state: SavedState =
            serde_json::from_str(&std::fs::read_to_string(ckpt.join("state.json"))?)?;
        params.load(&ckpt.join("model.safetensors"), device)?;
        let moments = candle_core::safetensors::load(ckpt.join("optimizer.safetensors"), device)?;
        opt.restore(&moments.into_iter().collect(), state.step)?;
        start = state.step;
        log(format!("resuming {} from step {start}", out.display()));
    } else if let Some(init) = &opts.init {
        params.load(&init_from::weights(init), device)?;
        log(format!("starting from the weights of {}", init.display()));
    }
    let csv_path = out.join("train/loss.csv");
    let mut rows = curves::read(&csv_path, start)?;

    let n_human = if opts.recipe.uses_human() {
        ((opts.batch as f64) * opts.human_fraction).round() as usize
    } else {
        0
    };
    let n_robot = opts.batch - n_human;
    let bar = if progress {
        let b = crate::progress::bar(opts.steps as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} train {pos}/{len} [{elapsed_precise}<{eta_precise}] {msg}",
            )
            .map_err(|e| anyhow!("{e}"))?,
        );
        b.set_position(start as u64);
        b
    } else {
        ProgressBar::hidden()
    };
    let t0 = Instant::now();
    let frame_of = |human_side: bool, i: usize| -> &RawFrame {
        if human_side {
            &human[i]
        } else {
            &robot[i]
        }
    };
    let robot_weights = (opts.phase_balance > 0.0).then(|| {
        let phases: Vec<String> = split_robot
            .train
            .iter()
            .map(|(i, _)| data::phase(&robot[*i].chain))
            .collect();
        data::phase_weights(&phases, opts.phase_balance)
    });
    // For the shifted frames' sequences, built as their step draws them.
    let builder =
        SequenceBuilder::new(model.tokenizer())?.with_action_weight(opts.action_weight as f32);
    let action_tok = ActionTokenizer::new(vocab as u32);
    let stop = until.unwrap_or(opts.steps).min(opts.steps);
    for step in start..stop {
        let ts = Instant::now();
        let (ri, hi) = match &robot_weights {
            Some(cum) => data::draw_weighted(
                opts.seed,
                step,
                (n_robot, cum),
                (n_human, split_human.train.len()),
            ),
            None => data::draw(
                opts.seed,
                step,
                (n_robot, split_robot.train.len()),
                (n_human, split_human.train.len()),
            ),
        };
        // (human?, index into that split's training frames), robot frames first.
        let picks: Vec<(bool, usize)> = ri
            .iter()
            .map(|&k| (false, k))
            .chain(hi.iter().map(|&k| (true, k)))
            .collect();
        let pick = |(h, k): (bool, usize)| -> &(usize, Sequence) {
            if h {
                &split_human.train[k]
            } else {
                &split_robot.train[k]
            }
        };
        let shifts = augment::draw_shifts(opts.seed, step, picks.len(), opts.shift_px);
        let shifted: Vec<Option<(Vec<u8>, Sequence)>> = picks
            .iter()
            .zip(&shifts)
            .map(|(&p, &s)| -> Result<_> {
                if s.is_zero() {
                    return Ok(None);
                }
                let frame = frame_of(p.0, pick(p).0);
                let image = augment::shift_image(&frame.image, spec.image, s)?;
                let chain = augment::shift_chain(&frame.chain, s.in_chain(spec.image))?;
                let seq = frame_sequence(opts, &builder, &action_tok, frame, &chain, p.0)?;
                Ok(Some((image, seq)))
            })
            .collect::<Result<_>>()?;
        let examples: Vec<Example<'_>> = picks
            .iter()
            .zip(&shifted)
            .map(|(&p, sh)| match sh {
                Some((image, seq)) => Example { image, seq },
                None => {
                    let (frame, seq) = pick(p);
                    Example {
                        image: &frame_of(p.0, *frame).image,
                        seq,
                    }
                }
            })
            .collect();
        let fwd = forward(&model, &examples, spec.image)?;
        let loss = fwd.loss.to_scalar::<f32>()? as f64;
        if !loss.is_finite() {
            bail!("step {}: the loss is {loss}: lower --lr", step + 1);
        }
        let grads = fwd.loss.backward()?;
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
            save(out, &params, &opt, done)?;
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

fn check(opts: &TrainOptions) -> Result<()> {
    let r = opts.recipe;
    if r.uses_human() && opts.human.is_none() {
        bail!("recipe {r} trains on human videos: pass --human DATASET");
    }
    if !r.uses_human() && opts.human.is_some() {
        bail!(
            "recipe {r} does not use human videos: drop --human (ecot-gt, rad and rad-a use them)"
        );
    }
    if !opts.human_caps.is_empty() && !r.uses_human() {
        bail!("--human-episodes caps human videos, which recipe {r} does not use");
    }
    match (r, opts.axis) {
        (super::Recipe::RadA, None) => {
            bail!("recipe rad-a needs --axis compositional|new_object|new_scene")
        }
        (super::Recipe::RadA, Some(_)) | (_, None) => {}
        (_, Some(_)) => bail!("--axis is for recipe rad-a only"),
    }
    if opts.batch == 0 || opts.steps == 0 || opts.eval_every == 0 || opts.save_every == 0 {
        bail!("--batch, --steps, --eval-every and --save-every must be at least 1");
    }
    if let Some(init) = &opts.init {
        init_from::check_weights(init)?;
    }
    if !(0.0..=1.0).contains(&opts.phase_balance) {
        bail!("--phase-balance must be in [0, 1] (0: frames uniformly, 1: phases uniformly)");
    }
    if !(opts.action_weight.is_finite() && opts.action_weight > 0.0) {
        bail!(
            "--action-weight must be a positive number (1: the action tokens weigh as the chain's)"
        );
    }
    if !(0.0..1.0).contains(&opts.human_fraction) {
        bail!("--human-fraction must be in [0, 1)");
    }
    let tags = opts.chain_tags()?;
    if !tags.is_full() {
        let has = |t: Tag| tags.tags().contains(&t);
        if r == super::Recipe::Openvla {
            bail!("recipe openvla trains on no chain: drop --chain");
        }
        if r == super::Recipe::EcotGt && !has(Tag::GripperPosition) {
            bail!("recipe ecot-gt supervises the human videos' GRIPPER POSITION: --chain must keep `gripper`");
        }
        if opts.phase_balance > 0.0 && !has(Tag::Subtask) {
            bail!("--phase-balance draws frames by their SUBTASK: --chain must keep `subtask`");
        }
    }
    Ok(())
}

/// The options that differ, one per line.
fn differences(a: &TrainOptions, b: &TrainOptions) -> String {
    let (a, b) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return String::new();
    };
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| {
            format!(
                "  {k}: was {v}, now {}",
                b.get(k).cloned().unwrap_or_default()
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The texts a tokenizer must cover: both prompts of every instruction, every chain with the
/// ` ACTION:` after it, and (with the gripper in the prompt) every gripper note, each once.
/// Rewrites every frame's chain with only `tags` (`--chain`), naming the dataset and episode
/// of a chain that lacks one of them.
fn shorten_chains(frames: &mut [RawFrame], tags: &ChainTags, dataset: &Path) -> Result<()> {
    for f in frames {
        f.chain = tags.shorten(&f.chain).map_err(|e| {
            anyhow!(
                "{}, episode {}: {e}\nhint: --chain keeps tags the collected chains have",
                dataset.display(),
                f.episode
            )
        })?;
    }
    Ok(())
}

fn training_texts(robot: &[RawFrame], human: &[RawFrame], gripper: bool) -> Vec<String> {
    let mut texts = Vec::new();
    if gripper {
        for tenths in 0..=10 {
            texts.push(gripper_note(tenths as f64 / 10.0));
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    for f in robot.iter().chain(human) {
        if seen.insert(f.instruction.as_str()) {
            texts.push(ecot_prompt(&f.instruction));
            texts.push(openvla_prompt(&f.instruction));
        }
        texts.push(format!("{} ACTION:", f.chain));
    }
    texts
}

/// The tokenizer of these texts (and, from [`VocabBuilder::build`], every pixel coordinate, so
/// shifted chains tokenize too).
fn build_tokenizer(texts: &[String]) -> Result<Tokenizer> {
    let mut b = VocabBuilder::default();
    for t in texts {
        b.add(t)?;
    }
    Ok(b.build()?.0)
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

/// Each frame's sequence for the recipe, split by episode.
fn sequences(
    opts: &TrainOptions,
    tok: &Tokenizer,
    frames: &[RawFrame],
    human: bool,
) -> Result<Split> {
    if frames.is_empty() {
        return Ok(Split {
            train: Vec::new(),
            val: Vec::new(),
        });
    }
    let builder = SequenceBuilder::new(tok)?.with_action_weight(opts.action_weight as f32);
    let action_tok = ActionTokenizer::new((tok.get_vocab_size(true)) as u32);
    let mut split = Split {
        train: Vec::new(),
        val: Vec::new(),
    };
    let episodes: Vec<usize> = frames.iter().map(|f| f.episode).collect();
    let held_out = validation_episodes(&episodes);
    for (i, f) in frames.iter().enumerate() {
        let seq = frame_sequence(opts, &builder, &action_tok, f, &f.chain, human)?;
        if held_out.contains(&f.episode) {
            split.val.push((i, seq));
        } else {
            split.train.push((i, seq));
        }
    }
    Ok(split)
}

/// The recipe's sequence of `frame`, with `chain` as its chain (its own, or shifted).
fn frame_sequence(
    opts: &TrainOptions,
    builder: &SequenceBuilder<'_>,
    action_tok: &ActionTokenizer,
    frame: &RawFrame,
    chain: &str,
    human: bool,
) -> Result<Sequence> {
    let text = FrameText {
        instruction: &frame.instruction,
        chain,
        action: frame.action.map(|a| data::action_ids(action_tok, &a)),
        opening: opts.gripper_in_prompt.then_some(frame.opening as f64),
    };
    if human {
        builder.human(opts.recipe, &text)
    } else {
        builder.robot(opts.recipe, &text)
    }
}

/// Validation losses on `val_frames` frames spread over the held-out episodes: all supervised
/// tokens, and (robot) the seven action tokens.
fn validate(
    model: &PrismaticVla,
    split: &Split,
    frames: &[RawFrame],
    opts: &TrainOptions,
    side: usize,
    robot: bool,
) -> Result<(Option<f64>, Option<f64>)> {
    if split.val.is_empty() {
        return Ok((None, None));
    }
    let n = opts.val_frames.min(split.val.len()).max(1);
    let stride = split.val.len() as f64 / n as f64;
    let picks: Vec<usize> = (0..n).map(|k| (k as f64 * stride) as usize).collect();
    let (mut all, mut act) = ((0.0, 0.0), (0.0, 0.0));
    for chunk in picks.chunks(opts.batch) {
        let examples: Vec<Example<'_>> = chunk
            .iter()
            .map(|&k| Example {
                image: &frames[split.val[k].0].image,
                seq: &split.val[k].1,
            })
            .collect();
        let f = forward(model, &examples, side)?;
        if let Some((s, w)) = f.mean_where(|_, _| true)? {
            all.0 += s;
            all.1 += w;
        }
        if robot {
            // The action tokens are the seven before each row's EOS.
            let eos = model.eos();
            if let Some((s, w)) = f.mean_where(|t, j| {
                let end = t.iter().position(|&x| x == eos).unwrap_or(t.len());
                j + 7 >= end && j < end
            })? {
                act.0 += s;
                act.1 += w;
            }
        }
    }
    let mean = |(s, w): (f64, f64)| (w > 0.0).then(|| s / w);
    Ok((mean(all), mean(act)))
}

/// Saves step `step`: the checkpoint's weights and the optimizer, whole or not at all.
fn save(out: &Path, params: &Params, opt: &AdamW, step: usize) -> Result<()> {
    let train = out.join("train");
    let next = train.join("next");
    if next.exists() {
        std::fs::remove_dir_all(&next)?;
    }
    std::fs::create_dir_all(&next)?;
    params.save(&next.join("model.safetensors"))?;
    save_tensors(&opt.state(), &next.join("optimizer.safetensors"))?;
    std::fs::write(
        next.join("state.json"),
        serde_json::to_string(&SavedState { step })?,
    )?;
    let ckpt = train.join("ckpt");
    let old = train.join("old");
    if old.exists() {
        std::fs::remove_dir_all(&old)?;
    }
    if ckpt.exists() {
        std::fs::rename(&ckpt, &old)?;
    }
    std::fs::rename(&next, &ckpt)?;
    if old.exists() {
        std::fs::remove_dir_all(&old)?;
    }
    // The checkpoint evaluation loads: a copy of the saved weights, renamed into place.
    let tmp = out.join("model.safetensors.tmp");
    std::fs::copy(ckpt.join("model.safetensors"), &tmp)?;
    std::fs::rename(&tmp, out.join("model.safetensors"))?;
    Ok(())
}
