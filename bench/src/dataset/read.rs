//! Reading a dataset back: its metadata, and each episode's frames, for training and tests.

use std::fs::File;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use arrow_array::cast::AsArray;
use arrow_array::types::{Float32Type, Int32Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use super::write::episode_path;
use super::{DatasetKind, Episode, EpisodeMeta, FrameRow, IMAGE_KEY};

/// An opened dataset: its kind, instructions and episode list.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// The dataset folder.
    pub root: PathBuf,
    /// Robot or hand.
    pub kind: DatasetKind,
    /// meta/info.json.
    pub info: serde_json::Value,
    /// The instructions, by task_index.
    pub tasks: Vec<String>,
    /// The episodes.
    pub episodes: Vec<EpisodeMeta>,
}

fn jsonl(path: &Path) -> Result<Vec<serde_json::Value>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| {
            serde_json::from_str(l).with_context(|| format!("{}:{}", path.display(), k + 1))
        })
        .collect()
}

impl Dataset {
    /// Opens the dataset at `root` (the folder holding meta/ and data/).
    pub fn open(root: &Path) -> Result<Self> {
        let info_path = root.join("meta/info.json");
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&info_path).with_context(|| {
                format!("{} is not a dataset: no meta/info.json", root.display())
            })?)
            .with_context(|| format!("parsing {}", info_path.display()))?;
        let kind = match info["robot_type"].as_str() {
            Some("widowx_250s") => DatasetKind::Robot,
            Some("human_hand") => DatasetKind::Hand,
            other => bail!("{}: unknown robot_type {other:?}", info_path.display()),
        };
        let mut tasks = Vec::new();
        for t in jsonl(&root.join("meta/tasks.jsonl"))? {
            tasks.push(
                t["task"]
                    .as_str()
                    .ok_or_else(|| anyhow!("task without text"))?
                    .to_string(),
            );
        }
        let episodes = jsonl(&root.join("meta/episodes.jsonl"))?
            .into_iter()
            .map(serde_json::from_value)
            .collect::<Result<Vec<EpisodeMeta>, _>>()?;
        Ok(Self {
            root: root.to_path_buf(),
            kind,
            info,
            tasks,
            episodes,
        })
    }

    /// Total frames.
    pub fn frames(&self) -> usize {
        self.episodes.iter().map(|e| e.length).sum()
    }

    /// The frames of episode `index`.
    pub fn episode(&self, index: usize) -> Result<Episode> {
        let meta = self
            .episodes
            .get(index)
            .ok_or_else(|| anyhow!("no episode {index}"))?;
        let mut ep = read_episode(&self.root.join(episode_path(index)))?;
        ep.task_id = meta.sinkbench_task.clone();
        ep.trial = meta.trial;
        ep.seed = meta.seed;
        Ok(ep)
    }
}

/// The frames of one episode parquet file (task id, trial and seed are left empty: they live
/// in episodes.jsonl).
pub fn read_episode(path: &Path) -> Result<Episode> {
    let file = File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)?.build()?;
    let mut frames = Vec::new();
    for batch in reader {
        frames.extend(rows(&batch?).with_context(|| format!("reading {}", path.display()))?);
    }
    Ok(Episode {
        task_id: String::new(),
        trial: 0,
        seed: 0,
        frames,
    })
}

fn rows(b: &RecordBatch) -> Result<Vec<FrameRow>> {
    let col = |name: &str| {
        b.column_by_name(name)
            .ok_or_else(|| anyhow!("no column `{name}`"))
    };
    let image = col(IMAGE_KEY)?.as_struct();
    let bytes = image
        .column_by_name("bytes")
        .ok_or_else(|| anyhow!("image without bytes"))?
        .as_binary::<i32>();
    let fixed = |name: &str| -> Result<Option<Vec<f32>>> {
        match b.column_by_name(name) {
            None => Ok(None),
            Some(c) => Ok(Some(
                c.as_fixed_size_list()
                    .values()
                    .as_primitive::<Float32Type>()
                    .values()
                    .to_vec(),
            )),
        }
    };
    let state = fixed("observation.state")?.ok_or_else(|| anyhow!("no observation.state"))?;
    let action = fixed("action")?;
    let px = col("reasoning.gripper_position")?
        .as_fixed_size_list()
        .values()
        .as_primitive::<Int32Type>()
        .values()
        .to_vec();
    let s = |name: &str| -> Result<Vec<String>> {
        let c = col(name)?.as_string::<i32>();
        Ok((0..c.len()).map(|k| c.value(k).to_string()).collect())
    };
    let (instruction, reasoning) = (s("instruction")?, s("reasoning")?);
    let (bboxes, movement, subtask) = (
        s("reasoning.bboxes")?,
        s("reasoning.move")?,
        s("reasoning.subtask")?,
    );
    let seven = |v: &[f32], k: usize| -> [f32; 7] { std::array::from_fn(|i| v[7 * k + i]) };
    Ok((0..b.num_rows())
        .map(|k| FrameRow {
            image_png: bytes.value(k).to_vec(),
            state: seven(&state, k),
            action: action.as_ref().map(|a| seven(a, k)),
            instruction: instruction[k].clone(),
            reasoning: reasoning[k].clone(),
            gripper_px: [px[2 * k], px[2 * k + 1]],
            bboxes: bboxes[k].clone(),
            movement: movement[k].clone(),
            subtask: subtask[k].clone(),
        })
        .collect())
}
