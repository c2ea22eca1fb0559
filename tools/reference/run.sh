#!/usr/bin/env bash
# Create the venv (if needed), then:
#   run.sh          self-checks, the model-1 regression (the committed out/ and random/out/
#                   files are reproduced to 1e-10; they are not rewritten), then the model-2 cases
#   run.sh model2   only the model-2 cases: model2/make_cases.py, model2/out/, their convergence
#   run.sh test     the pytest suite (identities, model 1 kept, stages, input errors)
#   run.sh sweep [PARADYN [N [SEED]]]   the random model-2 sweep (sweep/sweep.py) against a
#                   paradyn binary (default ../../target/release/paradyn, 60 cases, seed 1225)
set -euo pipefail
caller=$PWD
cd "$(dirname "$0")"
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import numpy, scipy, pytest" 2>/dev/null; then
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/pip install -q -r requirements.txt
fi
PY=.venv/bin/python
what=${1:-all}
case "$what" in all|model2|test|sweep) ;; *) echo "usage: run.sh [model2|test|sweep [PARADYN [N [SEED]]]]" >&2; exit 2 ;; esac
if [ "$what" = test ]; then
  exec $PY -m pytest -q .
fi
if [ "$what" = sweep ]; then
  exe=${2:-$(pwd)/../../target/release/paradyn}
  case "$exe" in /*) ;; *) exe=$caller/$exe ;; esac
  exec $PY sweep/sweep.py "$exe" "${3:-60}" "${4:-1225}"
fi
if [ "$what" = all ]; then
  $PY check_reference.py
  $PY model1_regression.py
fi
$PY model2/make_cases.py
mkdir -p model2/out
for c in model2/cases/*.json; do
  echo "running $c"
  $PY paradyn_ref.py "$c" > "model2/out/$(basename "$c")"
done
$PY model2/convergence.py > model2/out/convergence.json
echo "model-2 outputs in $(pwd)/model2/out"
