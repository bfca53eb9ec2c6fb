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
    load_task_sets(&[path.to_path_buf()], assets)
}

/// Loads and resolves the suites under each of `paths` (files or folders), in order. Task ids
/// must be unique across all of them: a second task with an id already loaded is an error
/// naming both places (the same task reached twice, through includes or by naming its file
/// twice, is loaded once).
pub fn load_task_sets(
    paths: &[std::path::PathBuf],
    assets: &SimAssets,
) -> Result<Vec<Task>, TaskError> {
    // Each task with where it was written: (canonical file, n-th task of that id in it).
    let mut tasks: Vec<(Task, std::path::PathBuf, usize, error::Location)> = Vec::new();
    for path in paths {
        for file in load::suite_files(path)? {
            let mut seen_in_file: Vec<(std::path::PathBuf, String)> = Vec::new();
            for loaded in load::load_suite(&file)? {
                let canonical = loaded
                    .path
                    .canonicalize()
                    .unwrap_or_else(|_| loaded.path.clone());
                let nth = seen_in_file
                    .iter()
                    .filter(|(p, id)| *p == canonical && *id == loaded.spec.id)
                    .count();
                seen_in_file.push((canonical.clone(), loaded.spec.id.clone()));
                let at = load::locate_nth(
                    &loaded.text,
                    &loaded.path,
                    &format!("id: {}", loaded.spec.id),
                    nth,
                );
                if let Some((_, _, _, prev_at)) = tasks
                    .iter()
                    .find(|(t, p, n, _)| t.id == loaded.spec.id && !(*p == canonical && *n == nth))
                {
                    return Err(TaskError::Invalid {
                        at,
                        task: loaded.spec.id.clone(),
                        field: "id".into(),
                        message: format!("the id is already used at {prev_at}"),
                        hint: Some("task ids are unique across all loaded suites".into()),
                    });
                }
                if tasks
                    .iter()
                    .any(|(t, p, n, _)| t.id == loaded.spec.id && *p == canonical && *n == nth)
                {
                    continue; // the same task reached twice
                }
                let task = resolve::resolve(&loaded, assets)?;
                tasks.push((task, canonical, nth, at));
            }
        }
    }
    Ok(tasks.into_iter().map(|(t, ..)| t).collect())
}

/// The tasks folder of this checkout.
pub fn default_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}
