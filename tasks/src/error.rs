//! Typed errors of the task layer: every one names the file (and line where known), the task
//! and the field, with a hint where one can be guessed.

use std::fmt;
use std::path::PathBuf;

/// Where in a file something is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, if known.
    pub line: Option<usize>,
    /// 1-based column, if known.
    pub column: Option<usize>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        Ok(())
    }
}

/// An error of the task layer.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The YAML is malformed or does not fit the task language.
    #[error("{at}: {message}{}", hint_line(.hint))]
    Parse {
        /// Where.
        at: Location,
        /// What the parser said.
        message: String,
        /// A guess at the fix.
        hint: Option<String>,
    },
    /// The task parses but does not make sense.
    #[error("{at}: task `{task}`: {field}: {message}{}", hint_line(.hint))]
    Invalid {
        /// Where.
        at: Location,
        /// The task id.
        task: String,
        /// The field at fault.
        field: String,
        /// What is wrong.
        message: String,
        /// A guess at the fix.
        hint: Option<String>,
    },
    /// No layout satisfies the placement constraints.
    #[error("{}: task `{task}`: cannot place `{object}` after {attempts} tries: {constraint}", path.display())]
    Infeasible {
        /// The task's file.
        path: PathBuf,
        /// The task id.
        task: String,
        /// The object that could not be placed.
        object: String,
        /// How many samples were tried.
        attempts: usize,
        /// The constraint that rejected the most samples.
        constraint: String,
    },
    /// The simulator refused the assets or a scene.
    #[error(transparent)]
    Sim(#[from] sinkbench_sim::SimError),
}

fn hint_line(h: &Option<String>) -> String {
    h.as_ref()
        .map(|h| format!("\n  hint: {h}"))
        .unwrap_or_default()
}

/// The closest candidate to `word`, if close enough to be a likely typo.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    candidates
        .into_iter()
        .map(|c| (sinkbench_sim::catalog::edit_distance(word, c), c))
        .filter(|(d, c)| *d <= (c.len().max(word.len()) / 3).max(2))
        .min()
        .map(|(_, c)| format!("did you mean `{c}`?"))
}
