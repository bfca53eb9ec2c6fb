#!/usr/bin/env bash
# The test command of the README: builds and runs every test of the workspace in release mode
# (physics tests crawl unoptimised). Nothing beyond the Rust toolchain is needed yet; later
# issues (headless rendering) install their system packages here.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --workspace --all-targets "$@"
