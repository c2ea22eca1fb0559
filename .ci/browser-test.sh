#!/usr/bin/env bash
# Render a paradyn batch report in headless Chromium and check that every figure was drawn.
#
#   bash .ci/browser-test.sh [REPORT_DIR]
#
# Without REPORT_DIR it runs a small batch of configs/sirac.json (written to a temporary
# directory) with the release binary. The report's inline script sets data-figures="ok" on
# <body> when every <svg> has a non-zero bounding box and drawn elements; this script dumps
# the DOM after scripts ran and greps for it. Chromium missing: a loud skip locally, a
# failure when CI=true.
set -euo pipefail
cd "$(dirname "$0")/.."
BROWSER=""
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then BROWSER="$b"; break; fi
done
if [ -z "$BROWSER" ]; then
  if [ "${CI:-}" = "true" ]; then
    echo "browser-test: FAIL: chromium is not installed (apt-get install -y chromium)" >&2
    exit 1
  fi
  echo "################################################################" >&2
  echo "browser-test: SKIPPED: chromium not found (apt-get install -y chromium)" >&2
  echo "################################################################" >&2
  exit 0
fi
DIR="${1:-}"
if [ -z "$DIR" ]; then
  cargo build --release -q -p paradyn
  TMP="$(mktemp -d)"
  cat > "$TMP/batch.json" <<JSON
{"scenario": "$(realpath configs/sirac.json)",
 "limits": {"max_impact_velocity": "7 m/s", "max_opening_load": {"drag": "45 kN"}},
 "studies": [
  {"name": "flight", "kind": "flight"},
  {"name": "alt", "kind": "sweep", "paths": [{"path": "release.altitude", "from": "300 m", "to": "900 m", "steps": 5}]},
  {"name": "mc", "kind": "monte-carlo", "samples": 50, "seed": 1,
   "dispersions": [{"path": "store.mass", "distribution": "normal", "sd": "1 %"}],
   "min_height": {"probability": 0.9, "from": "200 m", "to": "1500 m"}}]}
JSON
  DIR="$TMP/report"
  ./target/release/paradyn batch "$TMP/batch.json" --out "$DIR" >/dev/null
fi
[ -f "$DIR/report.html" ] || { echo "browser-test: FAIL: no $DIR/report.html" >&2; exit 1; }
PROFILE="$(mktemp -d)"
DOM="$(mktemp)"
timeout 120 "$BROWSER" --headless --no-sandbox --disable-gpu --disable-background-networking \
  --disable-component-update --disable-sync --no-first-run --user-data-dir="$PROFILE" \
  --virtual-time-budget=5000 --dump-dom "file://$(realpath "$DIR/report.html")" > "$DOM" 2>/dev/null || true
rm -rf "$PROFILE"
COUNT="$(grep -o 'data-figures-count="[0-9]*"' "$DOM" | head -1 | tr -dc 0-9 || true)"
if grep -q 'data-figures="ok"' "$DOM" && [ "${COUNT:-0}" -gt 0 ]; then
  echo "browser-test: ok: $COUNT figures drawn in $DIR/report.html"
  rm -f "$DOM"
  exit 0
fi
echo "browser-test: FAIL: figures not drawn (count=${COUNT:-none}; $(grep -o 'data-figures[a-z-]*="[^"]*"' "$DOM" | tr '\n' ' '))" >&2
exit 1
