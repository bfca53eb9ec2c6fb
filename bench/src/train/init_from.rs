//! Fine-tuning's start (`train --init DIR`): the checkpoint whose weights a run starts from,
//! and the checks that those weights mean the same to it.
//!
//! Where it sits in the data flow: [`super::run`] calls [`check_weights`] with the options,
//! takes DIR's [`tokenizer`] instead of building one from the datasets (the in-tree
//! tokenizer orders its words by count, so one rebuilt from other data would renumber them),
//! checks DIR's config and that the tokenizer covers the datasets' texts, all before it
//! writes anything, then loads DIR's [`weights`] where a fresh run would initialise.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use tokenizers::Tokenizer;

use super::vocab::pieces;

/// The weights file of the checkpoint `init`.
pub fn weights(init: &Path) -> PathBuf {
    init.join("model.safetensors")
}

/// Checks that `init` holds weights, before any data is read.
pub fn check_weights(init: &Path) -> Result<()> {
    if !weights(init).is_file() {
        bail!(
            "--init {}: no model.safetensors there\nhint: the folder a `sinkbench train` run wrote",
            init.display()
        );
    }
    Ok(())
}

/// Checks that the checkpoint `init` a run starts from has the config the run would write:
/// its weights then have the shapes and prompt this run trains.
pub fn check_config(init: &Path, config: &serde_json::Value) -> Result<()> {
    let text = std::fs::read_to_string(init.join("config.json"))
        .with_context(|| format!("--init {}: reading its config.json", init.display()))?;
    let theirs: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("--init {}: its config.json", init.display()))?;
    // Ours read back from its text as theirs was: serde_json's parser is not exact to the last
    // bit, so a value and its parsed text may differ there.
    let config: serde_json::Value = serde_json::from_str(&serde_json::to_string_pretty(config)?)?;
    if theirs != config {
        bail!(
            "--init {}: its config.json differs from this run's in {}\nhint: the same --config and --gripper-in-prompt as the run that made it",
            init.display(),
            differing_keys(&theirs, &config).join(", ")
        );
    }
    Ok(())
}

/// The tokenizer of the checkpoint `init`.
pub fn tokenizer(init: &Path) -> Result<Tokenizer> {
    Tokenizer::from_file(init.join("tokenizer.json"))
        .map_err(|e| anyhow!("--init {}: reading its tokenizer.json: {e}", init.display()))
}

/// Checks that every piece of `texts` is known to the tokenizer of the checkpoint `init`: a
/// word it lacks would be `<unk>`, which its weights never saw.
pub fn check_coverage(init: &Path, tokenizer: &Tokenizer, texts: &[String]) -> Result<()> {
    let mut unknown = BTreeSet::new();
    let distinct: BTreeSet<&String> = texts.iter().collect();
    for t in distinct {
        for p in pieces(t)? {
            if tokenizer.token_to_id(&p).is_none() {
                unknown.insert(p);
            }
        }
    }
    if !unknown.is_empty() {
        let some: Vec<String> = unknown.iter().take(8).map(|p| format!("{p:?}")).collect();
        bail!(
            "--init {}: its tokenizer has no id for {} piece(s) of these datasets' texts: {}\nhint: fine-tune on data of the tasks and objects it was trained on",
            init.display(),
            unknown.len(),
            some.join(", ")
        );
    }
    Ok(())
}

/// The keys (dotted paths, down to the first level of nesting that differs) where two JSON
/// objects differ.
fn differing_keys(a: &serde_json::Value, b: &serde_json::Value) -> Vec<String> {
    match (a.as_object(), b.as_object()) {
        (Some(x), Some(y)) => {
            let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter()
                .filter(|k| x.get(*k) != y.get(*k))
                .flat_map(|k| match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) if u.is_object() && v.is_object() => differing_keys(u, v)
                        .into_iter()
                        .map(|d| format!("{k}.{d}"))
                        .collect(),
                    _ => vec![k.clone()],
                })
                .collect()
        }
        _ => Vec::new(),
    }
}
