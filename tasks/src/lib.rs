//! sinkbench's task layer: suites of generalization tasks written in YAML.
//!
//! Where it sits in the data flow: `load` parses suite files into [`spec`] types (what is
//! written), `resolve` checks them against the catalog and regions into [`Task`]s (what is
//! meant), `sample` turns a task and a trial seed into an [`Episode`] (a `SceneSpec` for the
//! simulator and an appearance for the renderer), and `score` judges a running world against
//! the task's stages with partial credit. `validate` runs all of it for task authors.

// Task errors carry a location, the task, the field and a hint for the author; they are rare
// and boxing them would only hide that context.
#![allow(clippy::result_large_err)]

pub mod error;
pub mod load;
pub mod regions;
pub mod resolve;
pub mod sample;
pub mod schema;
pub mod score;
pub mod spec;
pub mod validate;

pub use error::TaskError;
pub use resolve::{Stage, Task};
pub use sample::{sample_episode, trial_seed, Episode};
pub use score::{Scorer, TrialScore};

use std::path::Path;

use sinkbench_sim::SimAssets;

/// Loads and resolves every suite file under `path` (a file or a folder); task ids must be
/// unique across them.
pub fn load_tasks(path: &Path, assets: &SimAssets) -> Result<Vec<Task>, TaskError> {
    let mut tasks: Vec<Task> = Vec::new();
    for file in load::suite_files(path)? {
        for loaded in load::load_suite(&file)? {
            let task = resolve::resolve(&loaded, assets)?;
            if let Some(prev) = tasks.iter().find(|t| t.id == task.id) {
                if prev.path != task.path || prev.version != task.version {
                    return Err(TaskError::Invalid {
                        at: load::locate(
                            &loaded.text,
                            &loaded.path,
                            &[],
                            &format!("id: {}", task.id),
                        ),
                        task: task.id.clone(),
                        field: "id".into(),
                        message: format!("the id is also used in {}", prev.path.display()),
                        hint: Some("task ids are unique across suites".into()),
                    });
                }
                continue; // the same task reached twice through includes
            }
            tasks.push(task);
        }
    }
    Ok(tasks)
}

/// The tasks folder of this checkout.
pub fn default_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}
