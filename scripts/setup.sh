#!/usr/bin/env bash
# Installs what sinkbench needs beyond the Rust toolchain, on Debian-like machines:
# Mesa's software Vulkan (lavapipe, package mesa-vulkan-drivers) for headless rendering.
# Without it rendering still works on Mesa's GL (llvmpipe via EGL, libegl-mesa0), which this
# machine kind ships. Safe to run again: it installs only what is missing.
set -euo pipefail
if ls /usr/share/vulkan/icd.d/lvp_icd.*.json >/dev/null 2>&1; then
  exit 0
fi
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  echo "setup: installing mesa-vulkan-drivers (lavapipe) for headless rendering" >&2
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq mesa-vulkan-drivers >/dev/null
else
  echo "setup: lavapipe is missing and cannot be installed here (need root and apt-get);" >&2
  echo "       rendering falls back to GL (llvmpipe)" >&2
fi
