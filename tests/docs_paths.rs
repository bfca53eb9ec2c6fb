//! Every file path the README, ARCHITECTURE.md and docs/ name exists: markdown links (relative
//! to the page) and backticked repository paths (relative to the root), so a rename cannot
//! leave a reader with a dead pointer.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The pages checked.
fn pages() -> Vec<PathBuf> {
    let mut v = vec![
        root().join("README.md"),
        root().join("ARCHITECTURE.md"),
        root().join("tasks/README.md"),
    ];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            v.push(p);
        }
    }
    v
}

/// Top-level folders a backticked path must start with to count as a repository path.
const TOP: &[&str] = &[
    "sim/",
    "tasks/",
    "policies/",
    "bench/",
    "tests/",
    "assets/",
    "docs/",
    "scripts/",
    ".ci/",
];

/// Files the docs ask a reader to create: examples, not pointers.
const EXAMPLES: &[&str] = &["tasks/my_suite.yaml"];

/// Placeholders that mark a path as a pattern, not a file.
fn is_pattern(p: &str) -> bool {
    if EXAMPLES.contains(&p) {
        return true;
    }
    p.contains(['*', '{', '<', '~', ' ', '$'])
        || p.split('/').any(|part| {
            part.chars().any(|c| c.is_ascii_uppercase())
                && part
                    .chars()
                    .all(|c| c.is_ascii_uppercase() || c == '_' || c == '.' || c.is_ascii_digit())
        })
}

fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(j) = rest.find(')') {
            out.push(rest[..j].to_string());
            rest = &rest[j..];
        }
    }
    out
}

fn backticked(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .flat_map(|s| s.split_whitespace().map(str::to_string).collect::<Vec<_>>())
        .map(|s| s.trim_end_matches([',', '.', ':', ';', ')']).to_string())
        .filter(|s| TOP.iter().any(|t| s.starts_with(t)))
        .collect()
}

#[test]
fn every_path_the_docs_name_exists() {
    let mut missing = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let dir = page.parent().unwrap().to_path_buf();
        for l in links(&text) {
            let target = l.split('#').next().unwrap_or_default();
            if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            if !dir.join(target).exists() {
                missing.push(format!("{}: link {l}", page.display()));
            }
        }
        for p in backticked(&text) {
            let p = p.split(':').next().unwrap_or_default().to_string();
            if is_pattern(&p) {
                continue;
            }
            if !root().join(&p).exists() {
                missing.push(format!("{}: `{p}`", page.display()));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "paths that do not exist:\n{}",
        missing.join("\n")
    );
}

#[test]
fn the_checker_sees_a_dead_path() {
    assert_eq!(
        backticked("see `sim/src/nothing_here.rs` and `data/x`"),
        ["sim/src/nothing_here.rs"]
    );
    assert!(!root().join("sim/src/nothing_here.rs").exists());
    assert_eq!(
        links("[a](docs/x.md#y) [b](https://e.org)"),
        ["docs/x.md#y", "https://e.org"]
    );
    assert!(is_pattern("results/RUN/trials.csv") && !is_pattern("tasks/train/robot.yaml"));
}
