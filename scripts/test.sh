#!/usr/bin/env bash
# The test command of the README: installs what the tests need (scripts/setup.sh: Mesa's
# lavapipe for headless rendering; scripts/setup_python.sh: pyarrow for the dataset tests),
# then builds and runs every test of the workspace in release mode (physics tests crawl
# unoptimised).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/setup_python.sh
# lavapipe warns when XDG_RUNTIME_DIR is unset; give it a private one.
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  export XDG_RUNTIME_DIR="${TMPDIR:-/tmp}/sinkbench-xdg-$(id -u)"
  mkdir -p -m 0700 "$XDG_RUNTIME_DIR"
fi
cargo test --release --workspace --all-targets "$@"
