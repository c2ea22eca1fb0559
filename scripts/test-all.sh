#!/bin/sh
# Every test of the project: the Rust workspace, then the Python package in a virtual
# environment (package and test dependencies from PyPI), its pytest suite (which also runs the
# dask example on a LocalCluster and executes the notebook).
# Usage: scripts/test-all.sh      (VENV=DIR reuses or places the virtual environment)
set -eu
cd "$(dirname "$0")/.."
cargo test --workspace
VENV=${VENV:-target/test-venv}
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
# maturin builds the extension with cargo in the workspace's target/ (release profile).
"$VENV/bin/python" -m pip install --quiet ./crates/paradyn-py
"$VENV/bin/python" -m pip install --quiet pytest numpy pandas "dask[distributed]" nbclient ipykernel matplotlib
cargo build --quiet -p paradyn   # the CLI the agreement tests compare with
"$VENV/bin/python" -m pytest -q crates/paradyn-py/tests
