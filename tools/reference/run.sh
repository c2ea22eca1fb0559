#!/usr/bin/env bash
# Create the venv (if needed), run the self-checks, run every case into out/,
# and the convergence study of the standard case.
set -euo pipefail
cd "$(dirname "$0")"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
  .venv/bin/pip install -q -r requirements.txt
fi
PY=.venv/bin/python
mkdir -p out
$PY check_reference.py
for c in cases/*.json; do
  echo "running $c"
  $PY paradyn_ref.py "$c" > "out/$(basename "$c")"
done
$PY convergence.py cases/sirac.json > out/convergence_sirac.json
echo "outputs in $(pwd)/out"
