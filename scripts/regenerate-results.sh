#!/bin/sh
# Regenerate every committed example output under results/ with the release binary
# (the commands of results/README.md; outputs are deterministic).
set -eu
cd "$(dirname "$0")/.."
cargo build --release --quiet -p paradyn
P=target/release/paradyn
rm -rf results/sirac results/design-min-altitude results/fit-drag results/sirac-review
$P simulate configs/sirac.json --out results/sirac --format json > /dev/null
$P design configs/sirac.json --min-altitude --max-impact-velocity "7 m/s" --max-opening-load "drag=45 kN" \
    --out results/design-min-altitude > /dev/null
$P fit tests/data/drag-chute-tunnel.csv --out results/fit-drag --format json > /dev/null
# A requirement the review finds unmet is its answer, not a failure of the script.
$P batch configs/sirac-review.json --out results/sirac-review || [ $? -eq 3 ]
# The per-study resume files and the run's lock are not committed.
printf 'studies/\n.paradyn-batch.lock\n.paradyn-batch.json\n' > results/sirac-review/.gitignore
echo "results/ regenerated"
