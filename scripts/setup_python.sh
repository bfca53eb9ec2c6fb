#!/usr/bin/env bash
# Installs the Python package the dataset tests read datasets with (pyarrow, as LeRobot and
# other Python loaders use it), pinned, from PyPI. Safe to run again: it installs only what
# is missing.
set -euo pipefail
PYARROW=26.0.1
if python3 -c "import pyarrow, sys; sys.exit(pyarrow.__version__ != '$PYARROW')" 2>/dev/null; then
  exit 0
fi
echo "setup: installing pyarrow $PYARROW for the dataset tests" >&2
python3 -m pip install --quiet --disable-pip-version-check --root-user-action=ignore "pyarrow==$PYARROW"
