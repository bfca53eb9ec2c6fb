//! Records the commit the binary is built from, for the run manifest: a run names the code
//! that produced it, not whatever the checkout holds when it runs. `SINKBENCH_GIT_COMMIT` is
//! empty outside a git checkout; `SINKBENCH_GIT_DIRTY` says whether the code (the crates and
//! the workspace manifests) had uncommitted changes at build time.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What goes into the binary: its changes make a build dirty.
const CODE: [&str; 6] = [
    "sim",
    "tasks",
    "policies",
    "bench",
    "Cargo.toml",
    "Cargo.lock",
];

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(root)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .parent()
        .unwrap()
        .to_path_buf();
    let commit = git(&root, &["rev-parse", "HEAD"]).unwrap_or_default();
    let mut status = vec!["status", "--porcelain", "--untracked-files=no", "--"];
    status.extend(CODE);
    let dirty = git(&root, &status).map(|s| !s.is_empty());
    println!("cargo:rustc-env=SINKBENCH_GIT_COMMIT={commit}");
    println!(
        "cargo:rustc-env=SINKBENCH_GIT_DIRTY={}",
        dirty.map_or(String::new(), |d| d.to_string())
    );
    // Build again when the commit moves (HEAD or a branch's ref) or the code changes; not on
    // the index, which `git status` itself may rewrite.
    let dirs = ["--absolute-git-dir", "--git-common-dir"].map(|a| git(&root, &["rev-parse", a]));
    for dir in dirs.into_iter().flatten() {
        let dir = root.join(dir);
        for f in ["HEAD", "packed-refs", "refs/heads"] {
            let p = dir.join(f);
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        }
    }
    for c in CODE {
        let p = root.join(c);
        if p.exists() {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
}
