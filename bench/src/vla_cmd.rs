//! `sinkbench vla`: one real checkpoint folder on one image, for users who have the weights:
//! prints the reasoning, the action and the speed (tokens per second).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use sinkbench_bench::policy_spec::model_device;
use sinkbench_policies::prismatic::{checkpoint_hash, Preset, PrismaticVla, VlaOptions, VlaPolicy};
use sinkbench_policies::{CameraImage, EpisodeInfo, Observation, Policy};

/// Options of `sinkbench vla`.
#[derive(Args, Debug)]
pub struct VlaArgs {
    /// Hugging Face checkpoint folder (config.json, tokenizer.json, model*.safetensors).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// The camera image (PNG, any size; resized as the model expects).
    #[arg(long)]
    pub image: PathBuf,
    /// The task instruction.
    #[arg(long)]
    pub instruction: String,
    /// How to prompt it: openvla, ecot, ecot-gt or rad.
    #[arg(long, default_value = "ecot")]
    pub preset: String,
    /// cpu, cuda or cuda:N.
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Dataset statistics that un-normalize the action.
    #[arg(long, default_value = "bridge_orig")]
    pub unnorm_key: String,
    /// Generation budget (default: the preset's).
    #[arg(long)]
    pub max_new_tokens: Option<usize>,
    /// The gripper's opening (1 open, 0 closed), for checkpoints trained with
    /// `--gripper-in-prompt`: what their prompt tells them.
    #[arg(long, default_value_t = 1.0)]
    pub gripper: f64,
}

/// Runs `sinkbench vla`.
pub fn run(args: &VlaArgs) -> Result<()> {
    let preset = Preset::from_name(&args.preset).with_context(|| {
        format!(
            "unknown preset `{}`\nhint: openvla, ecot, ecot-gt or rad",
            args.preset
        )
    })?;
    if !(0.0..=1.0).contains(&args.gripper) {
        bail!(
            "--gripper {}: must be between 0 (closed) and 1 (open)",
            args.gripper
        );
    }
    let device = model_device(&args.device)?;
    let t0 = Instant::now();
    let model = Arc::new(PrismaticVla::load(&args.checkpoint, &device)?);
    let load_s = t0.elapsed().as_secs_f64();
    let hash = checkpoint_hash(&args.checkpoint)?;
    let img = image::open(&args.image)
        .with_context(|| format!("reading {}", args.image.display()))?
        .to_rgb8();
    let (width, height) = img.dimensions();
    let options = VlaOptions {
        unnorm_key: args.unnorm_key.clone(),
        max_new_tokens: args.max_new_tokens,
        ..Default::default()
    };
    let mut policy = VlaPolicy::new(model, preset, options, hash.clone())?;
    policy.reset(&EpisodeInfo {
        task: "vla".into(),
        instruction: args.instruction.clone(),
        seed: 0,
        trial: 0,
        trial_seed: 0,
        control_hz: 5.0,
        plan: None,
    })?;
    let image = CameraImage {
        name: "primary".into(),
        width,
        height,
        rgb: img.into_raw(),
    };
    let mut obs = Observation::from_camera(0, &args.instruction, image);
    obs.proprio.gripper = args.gripper;
    let prompt = policy.prompt(&obs);
    let t1 = Instant::now();
    let step = policy.act(&obs)?;
    let step_s = t1.elapsed().as_secs_f64();
    println!(
        "checkpoint: {} ({hash}), loaded in {load_s:.1} s",
        args.checkpoint.display()
    );
    println!("preset:     {}", preset.name());
    println!("prompt:     {prompt}");
    println!("text:       {}", step.raw_text.as_deref().unwrap_or(""));
    if let Some(r) = &step.reasoning {
        println!("move:       {}", r.movement.as_deref().unwrap_or("-"));
        println!("gripper:    {:?}", r.gripper);
    }
    let a = step.action;
    println!(
        "action:     [{:+.4}, {:+.4}, {:+.4}, {:+.4}, {:+.4}, {:+.4}, {:.3}] (valid action tokens: {})",
        a[0], a[1], a[2], a[3], a[4], a[5], a[6], step.info["action_tokens_valid"]
    );
    println!(
        "speed:      {} tokens in {step_s:.2} s, {:.1} tokens/s",
        step.info["tokens"],
        step.info["tokens_per_s"].as_f64().unwrap_or(0.0)
    );
    Ok(())
}
