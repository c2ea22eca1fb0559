#!/usr/bin/env bash
# Render a paradyn batch report in headless Chromium and check it:
#  1. every figure was drawn: the report's inline script sets data-figures="ok" on <body> when
#     every <svg> has a non-zero bounding box and drawn elements (DOM dumped after scripts ran);
#  2. the verdict is the first screen: at 1280x800 the DOM's first <section> is #verdict and its
#     heading ends within the first 800 px (data-first-section-heading-bottom); a screenshot of
#     that screen is written (to $SCREENSHOT if set);
#  3. it prints: --print-to-pdf (A4 and Letter) gives at least one page and the PDF's text
#     (pdftotext, poppler-utils) holds every column heading of every table in report.html,
#     and its first page holds the verdict's heading.
#
#   bash .ci/browser-test.sh [REPORT_DIR]
#
# Without REPORT_DIR it runs a small batch of configs/sirac.json (written to a temporary
# directory) with the release binary. Chromium or pdftotext missing: a loud skip locally, a
# failure when CI=true.
set -euo pipefail
cd "$(dirname "$0")/.."
BROWSER=""
for b in chromium chromium-browser google-chrome; do
  if command -v "$b" >/dev/null 2>&1; then BROWSER="$b"; break; fi
done
if [ -z "$BROWSER" ] || ! command -v pdftotext >/dev/null 2>&1; then
  if [ "${CI:-}" = "true" ]; then
    echo "browser-test: FAIL: chromium or pdftotext is not installed (apt-get install -y chromium poppler-utils)" >&2
    exit 1
  fi
  echo "################################################################" >&2
  echo "browser-test: SKIPPED: chromium or pdftotext not found (apt-get install -y chromium poppler-utils)" >&2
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
URL="file://$(realpath "$DIR/report.html")"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
chrome() {
  local profile
  profile="$(mktemp -d "$WORK/profile.XXXXXX")"
  timeout 120 "$BROWSER" --headless --no-sandbox --disable-gpu --disable-background-networking \
    --disable-component-update --disable-sync --no-first-run --user-data-dir="$profile" \
    --hide-scrollbars --window-size=1280,800 --virtual-time-budget=5000 "$@" 2>/dev/null || true
}
DOM="$WORK/dom.html"
chrome --dump-dom "$URL" > "$DOM"
FAIL=0
COUNT="$(grep -o 'data-figures-count="[0-9]*"' "$DOM" | head -1 | tr -dc 0-9 || true)"
if grep -q 'data-figures="ok"' "$DOM" && [ "${COUNT:-0}" -gt 0 ]; then
  echo "browser-test: ok: $COUNT figures drawn in $DIR/report.html"
else
  echo "browser-test: FAIL: figures not drawn (count=${COUNT:-none}; $(grep -o 'data-figures[a-z-]*="[^"]*"' "$DOM" | tr '\n' ' '))" >&2
  FAIL=1
fi

# 2. The verdict on the first screen.
FIRST="$(grep -o 'data-first-section="[^"]*"' "$DOM" | head -1 | sed 's/.*="//; s/"$//' || true)"
BOTTOM="$(grep -o 'data-first-section-heading-bottom="[0-9]*"' "$DOM" | head -1 | tr -dc 0-9 || true)"
VIEW="$(grep -o 'data-viewport="[0-9x]*"' "$DOM" | head -1 | sed 's/.*="//; s/"$//' || true)"
# The first screen: 800 px, or less when the headless window's viewport is smaller.
SCREEN_H="${VIEW#*x}"
if ! [ "${SCREEN_H:-x}" -eq "${SCREEN_H:-x}" ] 2>/dev/null || [ "$SCREEN_H" -gt 800 ]; then SCREEN_H=800; fi
if [ "$FIRST" = "verdict" ] && [ -n "$BOTTOM" ] && [ "$BOTTOM" -le "$SCREEN_H" ]; then
  echo "browser-test: ok: the first section is the verdict, its heading ends at ${BOTTOM} px (viewport $VIEW)"
else
  echo "browser-test: FAIL: the verdict is not on the first screen (first section '${FIRST:-none}', heading bottom ${BOTTOM:-?} px, viewport ${VIEW:-?})" >&2
  FAIL=1
fi
SHOT="${SCREENSHOT:-$WORK/first-screen.png}"
chrome --screenshot="$SHOT" "$URL" >/dev/null
if [ -s "$SHOT" ] && [ "$(head -c 4 "$SHOT" | tail -c 3)" = "PNG" ]; then
  echo "browser-test: ok: screenshot of the first screen (1280x800) in $SHOT"
else
  echo "browser-test: FAIL: no screenshot" >&2
  FAIL=1
fi

# 3. Printing: every table's column headings in the PDF's text, on A4 and on Letter.
# The headings as the HTML has them (entities decoded), one a line.
HEADS="$WORK/headings.txt"
grep -o '<th>[^<]*</th>' "$DIR/report.html" | sed 's/<th>//; s/<\/th>//; s/&lt;/</g; s/&gt;/>/g; s/&quot;/"/g; s/&#39;/'"'"'/g; s/&amp;/\&/g' | sort -u > "$HEADS"
NHEADS="$(wc -l < "$HEADS")"
for PAPER in A4 Letter; do
  PRINT="$WORK/print-$PAPER.html"
  # Chromium prints on Letter by default; the A4 run sets the page size in a copy.
  if [ "$PAPER" = "A4" ]; then
    sed 's/@page{margin:12mm}/@page{size:A4;margin:12mm}/' "$DIR/report.html" > "$PRINT"
  else
    sed 's/@page{margin:12mm}/@page{size:letter;margin:12mm}/' "$DIR/report.html" > "$PRINT"
  fi
  PDF="$WORK/report-$PAPER.pdf"
  chrome --no-pdf-header-footer --print-to-pdf="$PDF" "file://$PRINT" >/dev/null
  if [ ! -s "$PDF" ]; then
    echo "browser-test: FAIL: --print-to-pdf wrote nothing ($PAPER)" >&2
    FAIL=1
    continue
  fi
  PAGES="$(pdfinfo "$PDF" 2>/dev/null | sed -n 's/^Pages: *//p')"
  # -raw keeps the text in the order it was drawn, so a heading wrapped inside its cell stays
  # together; whitespace is ignored in the comparison (wrapping adds line breaks).
  pdftotext -raw "$PDF" - | tr -d ' \n\t\f' > "$WORK/text-$PAPER.txt"
  MISSING=0
  while IFS= read -r h; do
    key="$(printf '%s' "$h" | tr -d ' \n\t')"
    [ -z "$key" ] && continue
    if ! grep -qF -- "$key" "$WORK/text-$PAPER.txt"; then
      echo "browser-test: FAIL: column heading '$h' is not in the printed PDF ($PAPER)" >&2
      MISSING=$((MISSING + 1))
    fi
  done < "$HEADS"
  # The printed review leads with its verdict too: the first page holds the verdict's heading
  # (a verdict box kept whole once pushed it to page 2 on Letter, leaving page 1 a bare title).
  if ! pdftotext -f 1 -l 1 "$PDF" - | grep -q "Verdict:"; then
    echo "browser-test: FAIL: the first printed page ($PAPER) does not hold the verdict" >&2
    FAIL=1
  fi
  if [ "${PAGES:-0}" -ge 1 ] && [ "$MISSING" -eq 0 ]; then
    echo "browser-test: ok: printed on $PAPER: $PAGES pages, all $NHEADS column headings present"
  else
    echo "browser-test: FAIL: printed on $PAPER: ${PAGES:-0} pages, $MISSING of $NHEADS column headings missing" >&2
    FAIL=1
  fi
  [ -n "${PDF_OUT:-}" ] && cp "$PDF" "$PDF_OUT-$PAPER.pdf"
done
exit "$FAIL"
