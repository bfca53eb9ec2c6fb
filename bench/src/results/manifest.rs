//! manifest.json: what produced a run, so that a number can be traced to its code, tasks,
//! policy, seeds and adapter.

use std::path::Path;
use std::time::SystemTime;

use anyhow::Result;
use serde::Serialize;
use sinkbench_policies::PolicyId;
use sinkbench_tasks::Task;

use super::rows::TrialRow;
use crate::runner::EvalOptions;

/// The manifest.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// sinkbench's version.
    pub sinkbench: String,
    /// The git commit the binary was built from, if it was built in a checkout.
    pub git_commit: Option<String>,
    /// Whether the code it was built from (crates, workspace manifests) had uncommitted
    /// changes.
    pub git_dirty: Option<bool>,
    /// Versions of the key crates.
    pub crates: std::collections::BTreeMap<String, String>,
    /// The graphics adapter that rendered (None when nothing was rendered).
    pub adapter: Option<String>,
    /// The policy.
    pub policy: PolicyId,
    /// The command line.
    pub args: Vec<String>,
    /// Run seed.
    pub seed: u64,
    /// Trials per task.
    pub trials: u32,
    /// The trial settings that change what happens in a trial (`eval --resume` checks them).
    pub trial: super::same_run::TrialSettings,
    /// Shard `i/n`, if sharded.
    pub shard: Option<String>,
    /// The suite files the tasks came from, in load order (`merge` orders rows by them).
    pub suites: Vec<std::path::PathBuf>,
    /// Tasks and their versions, in work order.
    pub tasks: Vec<TaskEntry>,
    /// Start time (RFC 3339).
    pub started: String,
    /// End time, once finished.
    pub finished: Option<String>,
    /// Trials in trials.csv at the end.
    pub n_trials: usize,
    /// Of which failed.
    pub failed: usize,
}

/// The command line as a manifest records it: the program by its file name, so that a
/// committed manifest names no folder of the machine that ran it.
pub fn command_line() -> Vec<String> {
    let mut args: Vec<String> = std::env::args().collect();
    if let Some(name) = args
        .first()
        .and_then(|p| Path::new(p).file_name())
        .map(|n| n.to_string_lossy().into_owned())
    {
        args[0] = name;
    }
    args
}

/// A task of the run.
#[derive(Clone, Debug, Serialize)]
pub struct TaskEntry {
    /// Suite.
    pub suite: String,
    /// Id.
    pub id: String,
    /// Version.
    pub version: u32,
}

/// The commit the binary was built from (bench/build.rs), if it was built in a checkout.
pub fn build_commit() -> Option<String> {
    Some(env!("SINKBENCH_GIT_COMMIT"))
        .filter(|c| !c.is_empty())
        .map(String::from)
}

fn now() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

impl Manifest {
    /// A manifest for a run that starts now.
    pub fn start(opts: &EvalOptions, tasks: &[Task], policy: &PolicyId) -> Self {
        let crates = [
            ("rapier3d", "0.36.1"),
            ("wgpu", "30.0.2"),
            ("sinkbench-sim", env!("CARGO_PKG_VERSION")),
            ("sinkbench-tasks", env!("CARGO_PKG_VERSION")),
            ("sinkbench-policies", env!("CARGO_PKG_VERSION")),
        ]
        .into_iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        Manifest {
            sinkbench: env!("CARGO_PKG_VERSION").into(),
            git_commit: build_commit(),
            git_dirty: env!("SINKBENCH_GIT_DIRTY").parse().ok(),
            crates,
            adapter: None,
            policy: policy.clone(),
            args: std::env::current_dir()
                .map(|cwd| recorded_args(&opts.args, &cwd))
                .unwrap_or_else(|_| opts.args.clone()),
            seed: opts.seed,
            trials: opts.trials,
            trial: super::same_run::TrialSettings::of(&opts.trial),
            shard: opts.shard.map(|(i, n)| format!("{i}/{n}")),
            suites: tasks.iter().fold(Vec::new(), |mut v, t| {
                let p = recorded_path(&t.path);
                if !v.contains(&p) {
                    v.push(p);
                }
                v
            }),
            tasks: tasks
                .iter()
                .map(|t| TaskEntry {
                    suite: t.suite.clone(),
                    id: t.id.clone(),
                    version: t.version,
                })
                .collect(),
            started: now(),
            finished: None,
            n_trials: 0,
            failed: 0,
        }
    }

    /// Marks the run finished.
    pub fn finish(&mut self, rows: &[TrialRow]) {
        self.finished = Some(now());
        self.n_trials = rows.len();
        self.failed = rows.iter().filter(|r| r.failed()).count();
    }

    /// Writes manifest.json.
    pub fn write(&self, out: &Path) -> Result<()> {
        let tmp = out.join("manifest.json.tmp");
        std::fs::write(&tmp, serde_json::to_string_pretty(self)? + "\n")?;
        std::fs::rename(tmp, out.join("manifest.json"))?;
        Ok(())
    }
}

/// The command line as the manifest records it: each absolute path under `cwd` (a word, or the
/// value of a `--flag=PATH`) made relative to it, so that a committed manifest names no
/// machine's folders; the rest word for word.
pub fn recorded_args(args: &[String], cwd: &Path) -> Vec<String> {
    let cwd = cwd.canonicalize().unwrap_or_else(|_| cwd.to_path_buf());
    let relative = |word: &str| -> Option<String> {
        let rest = Path::new(word).strip_prefix(&cwd).ok()?;
        Some(match rest.as_os_str().is_empty() {
            true => ".".to_string(),
            false => rest.to_string_lossy().into_owned(),
        })
    };
    args.iter()
        .map(|a| {
            if let Some(r) = relative(a) {
                return r;
            }
            match a.split_once('=') {
                Some((flag, value)) if flag.starts_with("--") => match relative(value) {
                    Some(r) => format!("{flag}={r}"),
                    None => a.clone(),
                },
                _ => a.clone(),
            }
        })
        .collect()
}

/// A suite's path as the manifest records it: relative to the working directory when the file
/// is under it (so a committed manifest names no machine's folders, and `merge` from the same
/// folder finds it), absolute otherwise.
pub(crate) fn recorded_path(path: &std::path::Path) -> std::path::PathBuf {
    let abs = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    std::env::current_dir()
        .and_then(|d| d.canonicalize())
        .ok()
        .and_then(|d| abs.strip_prefix(d).ok().map(std::path::Path::to_path_buf))
        .unwrap_or(abs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_manifest_names_the_commit_this_binary_was_built_from() {
        // Built in this checkout: a full commit hash that the checkout's history holds (HEAD
        // itself, unless a commit came after the build).
        let commit = build_commit().expect("built in a git checkout");
        assert!(
            commit.len() == 40 && commit.chars().all(|c| c.is_ascii_hexdigit()),
            "{commit}"
        );
        let ancestor = std::process::Command::new("git")
            .args(["merge-base", "--is-ancestor", &commit, "HEAD"])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status()
            .unwrap();
        assert!(ancestor.success(), "{commit} is not in HEAD's history");
        assert!(env!("SINKBENCH_GIT_DIRTY").parse::<bool>().is_ok());
    }

    #[test]
    fn the_command_line_names_the_program_without_its_folder() {
        let args = command_line();
        let full = std::env::args().next().unwrap();
        assert!(
            full.contains('/'),
            "a test binary runs from its folder: {full}"
        );
        assert_eq!(
            Path::new(&full).file_name().unwrap().to_str().unwrap(),
            args[0]
        );
        assert_eq!(args[1..], std::env::args().collect::<Vec<_>>()[1..]);
    }
}
