#!/usr/bin/env bash
# The demo command: set up (idempotent), then run the paper's stop (80 km/h, 300 m curve,
# bang-bang ABS at 100 Hz) through the node graph; prints the summary and the bag and plot paths.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
source env.sh
run_scenario ros2_ws/src/rail_abs_sim/scenarios/paper.yaml --dt 0.01 \
  --out "runs/paper-$(date +%Y%m%d-%H%M%S)" "$@"
