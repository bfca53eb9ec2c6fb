//! The JSON Schema of suite files, generated from the Rust types (tasks/schema.json).

use crate::spec::SuiteFile;

/// The schema as pretty JSON, with a trailing newline.
pub fn suite_schema_json() -> String {
    let schema = schemars::schema_for!(SuiteFile);
    let mut s = serde_json::to_string_pretty(&schema).unwrap_or_default();
    s.push('\n');
    s
}
