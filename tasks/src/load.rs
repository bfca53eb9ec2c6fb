//! Reading suite files: YAML to [`SuiteFile`]s, following `include`, with errors that give the
//! file, line, column and field, and a "did you mean" hint for misspelt fields and values.

use std::path::{Path, PathBuf};

use crate::error::{did_you_mean, Location, TaskError};
use crate::spec::{Defaults, SuiteFile, TaskSpec};

/// A task as read, with the defaults of its file applied and where it came from.
#[derive(Clone, Debug)]
pub struct LoadedTask {
    /// The suite it belongs to.
    pub suite: String,
    /// The task with the file's defaults filled in.
    pub spec: TaskSpec,
    /// The file it was written in.
    pub path: PathBuf,
    /// That file's text, for locating later errors.
    pub text: std::sync::Arc<String>,
}

/// Parses one suite file and those it includes; tasks come out in file order, includes first.
/// An included file is a base: its defaults apply to the including file's tasks unless that
/// file overrides them, and its tasks keep their own file's defaults.
pub fn load_suite(path: &Path) -> Result<Vec<LoadedTask>, TaskError> {
    let mut out = Vec::new();
    load_into(path, &mut Vec::new(), &mut out)?;
    Ok(out)
}

/// All `*.yaml` suite files under a folder, or the file itself, sorted by path.
pub fn suite_files(path: &Path) -> Result<Vec<PathBuf>, TaskError> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let rd = std::fs::read_dir(path).map_err(|source| TaskError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "yaml" || e == "yml"))
        .collect();
    files.sort();
    Ok(files)
}

/// Loads `path` (its includes first) into `out`; returns the file's effective defaults: those
/// of its includes, in order, overridden by its own.
fn load_into(
    path: &Path,
    stack: &mut Vec<PathBuf>,
    out: &mut Vec<LoadedTask>,
) -> Result<Defaults, TaskError> {
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    if stack.contains(&canonical) {
        return Err(TaskError::Parse {
            at: Location {
                path: path.to_path_buf(),
                line: None,
                column: None,
            },
            message: "include cycle".into(),
            hint: Some(format!(
                "{} includes itself through {}",
                path.display(),
                stack
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" -> ")
            )),
        });
    }
    let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: SuiteFile = parse(&text, path)?;
    let mut base = Defaults::default();
    stack.push(canonical);
    for inc in &file.include {
        let inc_path = path.parent().unwrap_or(Path::new(".")).join(inc);
        if !inc_path.is_file() {
            return Err(TaskError::Parse {
                at: locate(&text, path, &[], inc),
                message: format!("include `{inc}` not found"),
                hint: Some(format!("paths are relative to {}", path.display())),
            });
        }
        let included = load_into(&inc_path, stack, out)?;
        base = merge_defaults(&base, &included);
    }
    stack.pop();
    let defaults = merge_defaults(&base, &file.defaults);
    let text = std::sync::Arc::new(text);
    for mut t in file.tasks {
        apply_defaults(&mut t, &defaults);
        out.push(LoadedTask {
            suite: file.suite.clone(),
            spec: t,
            path: path.to_path_buf(),
            text: text.clone(),
        });
    }
    Ok(defaults)
}

fn merge_defaults(base: &Defaults, own: &Defaults) -> Defaults {
    Defaults {
        axis: own.axis.or(base.axis),
        split: own.split.or(base.split),
        max_steps: own.max_steps.or(base.max_steps),
        judge: own.judge.or(base.judge),
        min_separation: own.min_separation.or(base.min_separation),
        scene: own.scene.clone().or_else(|| base.scene.clone()),
        cameras: own.cameras.clone().or_else(|| base.cameras.clone()),
        distractors: own.distractors.clone().or_else(|| base.distractors.clone()),
    }
}

fn apply_defaults(t: &mut TaskSpec, d: &Defaults) {
    t.axis = t.axis.or(d.axis);
    t.split = t.split.or(d.split);
    t.max_steps = t.max_steps.or(d.max_steps);
    t.judge = t.judge.or(d.judge);
    t.min_separation = t.min_separation.or(d.min_separation);
    if t.scene.is_none() {
        t.scene = d.scene.clone();
    }
    if t.cameras.is_none() {
        t.cameras = d.cameras.clone();
    }
    if t.distractors.is_none() {
        t.distractors = d.distractors.clone();
    }
}

/// Parses YAML text into `T`, turning serde errors into located ones with hints.
pub fn parse<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T, TaskError> {
    serde_yaml::from_str(text).map_err(|e| {
        let loc = e.location();
        // serde_yaml writes " at line L column C" into its messages; the location says it.
        let message = strip_positions(&e.to_string());
        let mut at = Location {
            path: path.to_path_buf(),
            line: loc.as_ref().map(|l| l.line()),
            column: loc.as_ref().map(|l| l.column()),
        };
        // Errors inside a value that was read whole (scoring, placements) point at its start;
        // point at the unknown word itself when it can be found after that.
        if let (Some(l), Some(word)) = (loc.as_ref(), unknown_word(&message)) {
            if let Some(i) = text
                .get(l.index()..)
                .and_then(|t| t.find(&format!("{word}:")))
            {
                let refined = offset_location(text, path, l.index() + i);
                if refined.line != at.line || refined.column != at.column {
                    at = refined;
                }
            }
        }
        TaskError::Parse {
            at,
            hint: hint_for(&message),
            message,
        }
    })
}

/// The word of "unknown field `x`" or "unknown variant `x`".
fn unknown_word(message: &str) -> Option<&str> {
    ["unknown field `", "unknown variant `"]
        .iter()
        .find_map(|k| {
            let i = message.find(k)?;
            message[i + k.len()..].split('`').next()
        })
}

/// The location of a byte offset.
fn offset_location(text: &str, path: &Path, i: usize) -> Location {
    let before = &text[..i];
    Location {
        path: path.to_path_buf(),
        line: Some(before.matches('\n').count() + 1),
        column: Some(i - before.rfind('\n').map(|j| j + 1).unwrap_or(0) + 1),
    }
}

/// Removes every " at line L column C" from a message.
fn strip_positions(message: &str) -> String {
    let mut out = String::new();
    let mut rest = message;
    while let Some(i) = rest.find(" at line ") {
        out.push_str(&rest[..i]);
        let tail = &rest[i + " at line ".len()..];
        let skip = tail
            .char_indices()
            .find(|(_, c)| !(c.is_ascii_digit() || *c == ' ' || "column".contains(*c)))
            .map(|(j, _)| j)
            .unwrap_or(tail.len());
        rest = &tail[skip..];
    }
    out.push_str(rest);
    out
}

/// "unknown field `objets`, expected one of `id`, `objects`" -> "did you mean `objects`?".
fn hint_for(message: &str) -> Option<String> {
    for kind in ["unknown field `", "unknown variant `"] {
        if let Some(i) = message.find(kind) {
            let rest = &message[i + kind.len()..];
            let word = rest.split('`').next()?;
            let expected: Vec<&str> = rest
                .split("expected ")
                .nth(1)?
                .split('`')
                .skip(1)
                .step_by(2)
                .collect();
            return did_you_mean(word, expected.iter().copied())
                .or_else(|| Some(format!("expected one of: {}", expected.join(", "))));
        }
    }
    if message.contains("data did not match any variant of untagged enum Placement") {
        return Some(
            "`at` is a region name or a map with one of `region`, `rect`, `on` (and `yaw`)".into(),
        );
    }
    if message.contains("untagged enum ScoringSpec") {
        return Some("`scoring` is a template name or a map with `stages`".into());
    }
    None
}

/// The location of the `n`-th (0-based) occurrence of `needle` in a file's text, as a whole
/// word (`id: pick_up_cup` does not match `id: pick_up_cup_unseen`).
pub fn locate_nth(text: &str, path: &Path, needle: &str, n: usize) -> Location {
    let whole = |i: usize| {
        !text[i + needle.len()..]
            .chars()
            .next()
            .is_some_and(|c| c.is_alphanumeric() || c == '_')
    };
    match text.match_indices(needle).filter(|(i, _)| whole(*i)).nth(n) {
        Some((i, _)) => offset_location(text, path, i),
        None => Location {
            path: path.to_path_buf(),
            line: None,
            column: None,
        },
    }
}

/// Best-effort location of `needle` inside the task whose id appears in `anchors` order.
pub fn locate(text: &str, path: &Path, anchors: &[&str], needle: &str) -> Location {
    let mut offset = 0;
    for a in anchors {
        if let Some(i) = text[offset..].find(a) {
            offset += i;
        }
    }
    let found = text[offset..].find(needle).map(|i| offset + i);
    let (line, column) = match found {
        Some(i) => {
            let before = &text[..i];
            let line = before.matches('\n').count() + 1;
            let column = i - before.rfind('\n').map(|j| j + 1).unwrap_or(0) + 1;
            (Some(line), Some(column))
        }
        None => (None, None),
    };
    Location {
        path: path.to_path_buf(),
        line,
        column,
    }
}
