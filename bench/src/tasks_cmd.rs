//! `sinkbench tasks ls | validate | schema`: authoring tools for task suites.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Subcommand;
use sinkbench_sim::SimAssets;
use sinkbench_tasks::{load_tasks, validate};

/// Task authoring commands.
#[derive(Subcommand, Debug, Clone)]
pub enum TasksCmd {
    /// List suites and their tasks.
    Ls {
        /// Suite files or folders (default: the tasks/ folder).
        paths: Vec<PathBuf>,
    },
    /// Parse, resolve, sample 20 layouts per task and settle each for 1 s in physics.
    Validate {
        /// Suite files or folders (default: the tasks/ folder).
        paths: Vec<PathBuf>,
        /// Layouts sampled per task.
        #[arg(long, default_value_t = validate::LAYOUTS)]
        layouts: u32,
    },
    /// Print the JSON Schema of suite files (tasks/schema.json).
    Schema,
    /// Render the initial scene of each trial into a contact sheet: one row per task.
    Preview {
        /// Suite file or folder.
        suite: PathBuf,
        /// Trials per task (columns).
        #[arg(long, default_value_t = 10)]
        trials: u32,
        /// Run seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output PNG; a `.txt` legend of the rows is written beside it.
        #[arg(long, default_value = "preview.png")]
        out: PathBuf,
    },
}

fn paths_or_default(paths: &[PathBuf]) -> Vec<PathBuf> {
    if paths.is_empty() {
        vec![sinkbench_tasks::default_dir()]
    } else {
        paths.to_vec()
    }
}

/// Runs a tasks subcommand.
pub fn run(cmd: &TasksCmd) -> Result<()> {
    match cmd {
        TasksCmd::Schema => {
            print!("{}", sinkbench_tasks::schema::suite_schema_json());
            Ok(())
        }
        TasksCmd::Preview {
            suite,
            trials,
            seed,
            out,
        } => preview(suite, *trials, *seed, out),
        TasksCmd::Ls { paths } => {
            let assets = SimAssets::load_default()?;
            for p in paths_or_default(paths) {
                let tasks = load_tasks(&p, &assets)?;
                let mut suite = String::new();
                for t in tasks {
                    if t.suite != suite {
                        suite = t.suite.clone();
                        println!("{suite}  ({})", t.path.display());
                    }
                    println!(
                        "  {:<34} v{:<2} {:<13} {:<18} {:>3} steps  \"{}\"",
                        t.id,
                        t.version,
                        t.axis.as_str(),
                        t.split.as_str(),
                        t.max_steps,
                        t.instruction
                    );
                }
            }
            Ok(())
        }
        TasksCmd::Validate { paths, layouts } => {
            let assets = SimAssets::load_default()?;
            let mut bad = 0;
            let mut total = 0;
            for p in paths_or_default(paths) {
                let tasks = load_tasks(&p, &assets)?;
                for r in validate::validate(&tasks, &assets, *layouts) {
                    total += 1;
                    if r.problems.is_empty() {
                        println!("ok    {}", r.task);
                    } else {
                        bad += 1;
                        println!("FAIL  {}", r.task);
                        for pr in r.problems.iter().take(5) {
                            println!("        {pr}");
                        }
                    }
                }
            }
            println!("{} passed, {bad} failed", total - bad);
            if bad > 0 {
                bail!("{bad} task(s) failed validation");
            }
            Ok(())
        }
    }
}

/// Side of one contact-sheet tile (pixels).
const TILE: u32 = 128;

/// One tile of a preview: a task's trial as the policy's camera first sees it.
pub struct PreviewTile {
    /// Task id.
    pub task: String,
    /// Trial index.
    pub trial: u32,
    /// The sink camera's frame (colour, depth, segmentation), before resizing.
    pub frame: sinkbench_sim::render::Frame,
    /// (segmentation id, instance name) of each object in the scene.
    pub objects: Vec<(u32, String)>,
}

/// Renders the first frame of `trials` trials of every task in `suite`, row by row.
pub fn preview_tiles(suite: &std::path::Path, trials: u32, seed: u64) -> Result<Vec<PreviewTile>> {
    use sinkbench_sim::render::{Camera, RenderOptions, Renderer, OBJECT_ID0};
    use sinkbench_sim::{SimSettings, World};
    let assets = SimAssets::load_default()?;
    let tasks = load_tasks(suite, &assets)?;
    if tasks.is_empty() {
        bail!("no tasks in {}", suite.display());
    }
    let mut renderer: Option<Renderer> = None;
    let mut tiles = Vec::new();
    for task in &tasks {
        for trial in 0..trials {
            let ep = sinkbench_tasks::sample_episode(task, &assets, seed, trial)?;
            let mut world = World::build(&assets, &ep.scene, &SimSettings::default())?;
            world.settle(0.4)?;
            // One renderer for the sheet; each world's toys are uploaded before it is drawn.
            let r = match renderer.as_mut() {
                Some(r) => {
                    r.prepare(&assets, &world)?;
                    r
                }
                None => renderer.insert(Renderer::new(&assets, &world, RenderOptions::default())?),
            };
            let camera =
                Camera::bridge_sink(world.base_pose()).jittered(&ep.appearance.camera_offset);
            let frame = r.render(&assets, &world, &camera, &ep.appearance)?;
            let objects = world
                .objects()
                .iter()
                .enumerate()
                .map(|(k, o)| (OBJECT_ID0 + k as u32, o.name.clone()))
                .collect();
            tiles.push(PreviewTile {
                task: task.id.clone(),
                trial,
                frame,
                objects,
            });
        }
    }
    Ok(tiles)
}

fn preview(suite: &std::path::Path, trials: u32, seed: u64, out: &std::path::Path) -> Result<()> {
    let assets = SimAssets::load_default()?;
    let tasks = load_tasks(suite, &assets)?;
    let tiles = preview_tiles(suite, trials, seed)?;
    let mut sheet = image::RgbImage::new(TILE * trials, TILE * tasks.len() as u32);
    let mut legend = String::new();
    for (row, task) in tasks.iter().enumerate() {
        legend.push_str(&format!(
            "row {row}: {} v{} \"{}\"\n",
            task.id, task.version, task.instruction
        ));
    }
    for (i, t) in tiles.into_iter().enumerate() {
        let (row, col) = (i as u32 / trials, t.trial);
        let full = image::RgbImage::from_raw(t.frame.width, t.frame.height, t.frame.rgb)
            .ok_or_else(|| anyhow::anyhow!("bad frame size"))?;
        let tile =
            image::imageops::resize(&full, TILE, TILE, image::imageops::FilterType::Triangle);
        image::imageops::replace(&mut sheet, &tile, (col * TILE) as i64, (row * TILE) as i64);
    }
    sheet.save(out)?;
    std::fs::write(out.with_extension("txt"), &legend)?;
    print!("{legend}");
    println!(
        "{} tasks x {trials} trials -> {}",
        tasks.len(),
        out.display()
    );
    Ok(())
}
