#!/usr/bin/env bash
# The main job on a fresh machine: set up, then dock through the real nodes on sim time,
# with the bag, the paper's figures and the summary in out/<time>/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/env.sh
out=out/$(date +%Y%m%d-%H%M%S)
mkdir -p "$out"
echo "docking_scenario: every topic of the run is recorded to $out/bag" \
  "(about 30 MB for paper.yaml; out/ is never cleaned up)"
.venv/bin/docking_scenario --config "${CONFIG:-config/paper.yaml}" --bag "$out/bag" \
  --plot "$out/figures" "$@" | tee "$out/summary.txt"
echo "results in $out (bag: $(du -sh "$out/bag" | cut -f1))"
