//! `sinkbench render TASK --seed N --out frame.png`: the policy's view of a sampled episode,
//! with its depth and segmentation images and the ground-truth annotations.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{anyhow, Context, Result};
use clap::Args;
use sinkbench_sim::render::{
    Annotations, Backend, Camera, Frame, Overlay, RenderOptions, Renderer, OBJECT_ID0,
};
use sinkbench_sim::{SimAssets, SimSettings, World};
use sinkbench_tasks::{load_tasks, sample_episode};

/// Options of `sinkbench render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Task id (from the suites under tasks/, or from `--suite`).
    pub task: String,
    /// A suite file or folder to find the task in, such as the one you are writing
    /// (default: the shipped suites under tasks/).
    #[arg(long)]
    pub suite: Option<PathBuf>,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Trial index.
    #[arg(long, default_value_t = 0)]
    pub trial: u32,
    /// Output PNG of the 256x256 policy view; `-depth.png`, `-seg.png` and `-truth.json` are
    /// written beside it.
    #[arg(long, default_value = "frame.png")]
    pub out: PathBuf,
    /// Graphics backend: auto, vulkan or gl.
    #[arg(long, default_value = "auto")]
    pub backend: Backend,
    /// The real Toy Sink photograph behind the robot and objects (SimplerEnv's visual
    /// matching), as `eval --visual-matching` shows it to policies.
    #[arg(long)]
    pub visual_matching: bool,
    /// Draw without shadows.
    #[arg(long)]
    pub no_shadows: bool,
}

/// Renders the first frame of a sampled episode.
pub fn run(args: &RenderArgs) -> Result<()> {
    let assets = SimAssets::load_default()?;
    let suite = args
        .suite
        .clone()
        .unwrap_or_else(sinkbench_tasks::default_dir);
    let tasks = load_tasks(&suite, &assets)?;
    let task = tasks.iter().find(|t| t.id == args.task).ok_or_else(|| {
        anyhow!(
            "no task `{}` in {}\nhint: `sinkbench tasks ls {}` lists them",
            args.task,
            suite.display(),
            suite.display()
        )
    })?;
    let ep = sample_episode(task, &assets, args.seed, args.trial)?;
    let mut world = World::build(&assets, &ep.scene, &SimSettings::default())?;
    world.settle(0.4)?;
    let renderer = Renderer::new(
        &assets,
        &world,
        RenderOptions {
            backend: args.backend,
            shadows: !args.no_shadows,
            ..Default::default()
        },
    )?;
    let camera = Camera::bridge_sink(world.base_pose()).jittered(&ep.appearance.camera_offset);
    let mut look = ep.appearance.clone();
    if args.visual_matching {
        look.overlay = Some(Arc::new(Overlay::bridge_sink(&assets.dir)?));
    }
    let frame = renderer.render(&assets, &world, &camera, &look)?;
    // The task's extra views, as the policy gets them.
    for extra in &task.cameras {
        let cam = crate::observe::extra_camera(&world, *extra);
        let view = renderer.render_with(&assets, &world, &cam, &ep.appearance, false)?;
        write_frame(
            &view,
            &sibling(&args.out, &format!("-{}.png", extra.name())),
        )?;
    }
    let objects: Vec<(u32, String)> = world
        .objects()
        .iter()
        .enumerate()
        .map(|(k, o)| (OBJECT_ID0 + k as u32, o.name.clone()))
        .collect();
    let truth = Annotations::compute(
        &frame,
        &camera,
        &world.ee_world_position().into(),
        &objects,
        256,
    );
    write_frame(&frame, &args.out)?;
    let json = serde_json::json!({
        "task": task.id, "version": task.version, "seed": args.seed, "trial": args.trial,
        "instruction": ep.instruction, "adapter": renderer.adapter,
        "gripper": truth.gripper,
        "objects": truth.objects.iter().map(|b| serde_json::json!({"name": b.name, "bbox": b.bbox, "visible_fraction": b.visible_fraction})).collect::<Vec<_>>(),
    });
    let truth_path = sibling(&args.out, "-truth.json");
    std::fs::write(&truth_path, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("writing {}", truth_path.display()))?;
    println!(
        "{} rendered on {} -> {}",
        task.id,
        renderer.adapter,
        args.out.display()
    );
    Ok(())
}

fn sibling(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "frame".into());
    out.with_file_name(format!("{stem}{suffix}"))
}

/// Writes the policy view (Lanczos 640x480 -> 256x256, as bridge_orig), depth in millimetres
/// as 16-bit PNG, and segmentation with a colour per id.
pub fn write_frame(frame: &Frame, out: &Path) -> Result<()> {
    let full = image::RgbImage::from_raw(frame.width, frame.height, frame.rgb.clone())
        .ok_or_else(|| anyhow!("bad frame size"))?;
    let small = image::imageops::resize(&full, 256, 256, image::imageops::FilterType::Lanczos3);
    small
        .save(out)
        .with_context(|| format!("writing {}", out.display()))?;
    let depth: Vec<u16> = frame
        .depth
        .iter()
        .map(|d| {
            if d.is_finite() {
                (d * 1000.0).clamp(0.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let d = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(frame.width, frame.height, depth)
        .ok_or_else(|| anyhow!("bad depth size"))?;
    d.save(sibling(out, "-depth.png"))?;
    let seg: Vec<u8> = frame
        .segmentation
        .iter()
        .flat_map(|id| {
            let h = id.wrapping_mul(2654435761);
            if *id == 0 {
                [0, 0, 0]
            } else {
                [
                    (h >> 8) as u8 | 0x40,
                    (h >> 16) as u8 | 0x40,
                    (h >> 24) as u8 | 0x40,
                ]
            }
        })
        .collect();
    image::RgbImage::from_raw(frame.width, frame.height, seg)
        .ok_or_else(|| anyhow!("bad seg size"))?
        .save(sibling(out, "-seg.png"))?;
    Ok(())
}
