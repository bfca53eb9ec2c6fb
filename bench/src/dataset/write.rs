//! Writing episodes as LeRobot v2.1 parquet files, and the dataset's `meta/` files.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use arrow_array::builder::{BinaryBuilder, StringBuilder};
use arrow_array::{
    ArrayRef, FixedSizeListArray, Float32Array, Int32Array, Int64Array, RecordBatch, StringArray,
    StructArray,
};
use arrow_schema::{DataType, Field, Fields, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use serde_json::{json, Value};

use super::{DatasetKind, Episode, EpisodeMeta, CHUNK_SIZE, CODEBASE_VERSION, FPS, IMAGE_KEY};
use super::{IMAGE_SIDE, STATE_NAMES};

/// Where episode `index` lives, relative to the dataset root.
pub fn episode_path(index: usize) -> PathBuf {
    PathBuf::from(format!(
        "data/chunk-{:03}/episode_{index:06}.parquet",
        index / CHUNK_SIZE
    ))
}

fn image_fields() -> Fields {
    Fields::from(vec![
        Field::new("bytes", DataType::Binary, true),
        Field::new("path", DataType::Utf8, true),
    ])
}

fn list_of(item: DataType, n: i32) -> DataType {
    DataType::FixedSizeList(Arc::new(Field::new("item", item, true)), n)
}

/// The parquet schema of a dataset of `kind`.
pub fn schema(kind: DatasetKind) -> Schema {
    let mut fields = vec![
        Field::new(IMAGE_KEY, DataType::Struct(image_fields()), true),
        Field::new("observation.state", list_of(DataType::Float32, 7), true),
    ];
    if kind.has_action() {
        fields.push(Field::new("action", list_of(DataType::Float32, 7), true));
    }
    for (name, t) in [
        ("timestamp", DataType::Float32),
        ("frame_index", DataType::Int64),
        ("episode_index", DataType::Int64),
        ("index", DataType::Int64),
        ("task_index", DataType::Int64),
        ("instruction", DataType::Utf8),
        ("reasoning", DataType::Utf8),
    ] {
        fields.push(Field::new(name, t, true));
    }
    fields.push(Field::new(
        "reasoning.gripper_position",
        list_of(DataType::Int32, 2),
        true,
    ));
    for name in ["reasoning.bboxes", "reasoning.move", "reasoning.subtask"] {
        fields.push(Field::new(name, DataType::Utf8, true));
    }
    Schema::new(fields)
}

fn fixed_f32(rows: impl Iterator<Item = [f32; 7]>) -> Result<ArrayRef> {
    let values: Vec<f32> = rows.flatten().collect();
    let field = Arc::new(Field::new("item", DataType::Float32, true));
    Ok(Arc::new(FixedSizeListArray::try_new(
        field,
        7,
        Arc::new(Float32Array::from(values)),
        None,
    )?))
}

/// One episode as a record batch, with its dataset indices: `episode_index`, the index of its
/// instruction in tasks.jsonl, and the dataset-wide index of its first frame.
pub fn episode_batch(
    kind: DatasetKind,
    ep: &Episode,
    episode_index: i64,
    task_index: i64,
    first_index: i64,
) -> Result<RecordBatch> {
    let n = ep.frames.len();
    let mut png = BinaryBuilder::new();
    let mut path = StringBuilder::new();
    for f in &ep.frames {
        png.append_value(&f.image_png);
        path.append_null();
    }
    let image = StructArray::try_new(
        image_fields(),
        vec![Arc::new(png.finish()) as ArrayRef, Arc::new(path.finish())],
        None,
    )?;
    let mut columns: Vec<ArrayRef> = vec![
        Arc::new(image),
        fixed_f32(ep.frames.iter().map(|f| f.state))?,
    ];
    if kind.has_action() {
        let missing = ep.frames.iter().position(|f| f.action.is_none());
        anyhow::ensure!(missing.is_none(), "robot frame {missing:?} has no action");
        columns.push(fixed_f32(
            ep.frames.iter().map(|f| f.action.unwrap_or_default()),
        )?);
    }
    let strings = |get: &dyn Fn(&super::FrameRow) -> &str| -> ArrayRef {
        Arc::new(StringArray::from_iter_values(ep.frames.iter().map(get)))
    };
    columns.push(Arc::new(Float32Array::from_iter_values(
        (0..n).map(|k| k as f32 / FPS as f32),
    )));
    columns.push(Arc::new(Int64Array::from_iter_values(0..n as i64)));
    columns.push(Arc::new(Int64Array::from(vec![episode_index; n])));
    columns.push(Arc::new(Int64Array::from_iter_values(
        (0..n as i64).map(|k| first_index + k),
    )));
    columns.push(Arc::new(Int64Array::from(vec![task_index; n])));
    columns.push(strings(&|f| &f.instruction));
    columns.push(strings(&|f| &f.reasoning));
    let px: Vec<i32> = ep.frames.iter().flat_map(|f| f.gripper_px).collect();
    columns.push(Arc::new(FixedSizeListArray::try_new(
        Arc::new(Field::new("item", DataType::Int32, true)),
        2,
        Arc::new(Int32Array::from(px)),
        None,
    )?));
    columns.push(strings(&|f| &f.bboxes));
    columns.push(strings(&|f| &f.movement));
    columns.push(strings(&|f| &f.subtask));
    Ok(RecordBatch::try_new(Arc::new(schema(kind)), columns)?)
}

/// Writes a batch as one parquet file (snappy), through a temporary file renamed into place
/// so that an interrupted write never leaves a partial episode.
pub fn write_parquet(path: &Path, batch: &RecordBatch) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = path.with_extension("parquet.tmp");
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_created_by(format!("sinkbench {}", env!("CARGO_PKG_VERSION")))
        .build();
    let file = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let mut w = ArrowWriter::try_new(file, batch.schema(), Some(props))?;
    w.write(batch)?;
    w.close()?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}

/// `meta/info.json`.
pub fn info(kind: DatasetKind, episodes: usize, frames: usize, tasks: usize) -> Value {
    let string = json!({"dtype": "string", "shape": [1], "names": null});
    let scalar = |t: &str| json!({"dtype": t, "shape": [1], "names": null});
    let mut features = serde_json::Map::new();
    features.insert(
        IMAGE_KEY.into(),
        json!({"dtype": "image", "shape": [IMAGE_SIDE, IMAGE_SIDE, 3],
               "names": ["height", "width", "channel"]}),
    );
    features.insert(
        "observation.state".into(),
        json!({"dtype": "float32", "shape": [7], "names": STATE_NAMES}),
    );
    if kind.has_action() {
        features.insert(
            "action".into(),
            json!({"dtype": "float32", "shape": [7],
                   "names": ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"]}),
        );
    }
    features.insert("timestamp".into(), scalar("float32"));
    for k in ["frame_index", "episode_index", "index", "task_index"] {
        features.insert(k.into(), scalar("int64"));
    }
    for k in ["instruction", "reasoning"] {
        features.insert(k.into(), string.clone());
    }
    features.insert(
        "reasoning.gripper_position".into(),
        json!({"dtype": "int32", "shape": [2], "names": ["u", "v"]}),
    );
    for k in ["reasoning.bboxes", "reasoning.move", "reasoning.subtask"] {
        features.insert(k.into(), string.clone());
    }
    json!({
        "codebase_version": CODEBASE_VERSION,
        "robot_type": kind.robot_type(),
        "total_episodes": episodes,
        "total_frames": frames,
        "total_tasks": tasks,
        "total_videos": 0,
        "total_chunks": episodes.div_ceil(CHUNK_SIZE).max(1),
        "chunks_size": CHUNK_SIZE,
        "fps": FPS,
        "splits": {"train": format!("0:{episodes}")},
        "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
        "video_path": null,
        "features": features,
    })
}

/// Writes `meta/`: info.json, tasks.jsonl, episodes.jsonl, episodes_stats.jsonl.
pub fn write_meta(
    root: &Path,
    kind: DatasetKind,
    tasks: &[String],
    episodes: &[EpisodeMeta],
    stats: &[Value],
) -> Result<()> {
    let meta = root.join("meta");
    std::fs::create_dir_all(&meta)?;
    let frames = episodes.iter().map(|e| e.length).sum();
    let jsonl = |name: &str, lines: Vec<Value>| -> Result<()> {
        let mut s = String::new();
        for l in lines {
            s.push_str(&serde_json::to_string(&l)?);
            s.push('\n');
        }
        std::fs::write(meta.join(name), s)?;
        Ok(())
    };
    jsonl(
        "tasks.jsonl",
        tasks
            .iter()
            .enumerate()
            .map(|(k, t)| json!({"task_index": k, "task": t}))
            .collect(),
    )?;
    jsonl(
        "episodes.jsonl",
        episodes
            .iter()
            .map(serde_json::to_value)
            .collect::<Result<_, _>>()?,
    )?;
    jsonl("episodes_stats.jsonl", stats.to_vec())?;
    std::fs::write(
        meta.join("info.json"),
        serde_json::to_string_pretty(&info(kind, episodes.len(), frames, tasks.len()))? + "\n",
    )?;
    Ok(())
}
