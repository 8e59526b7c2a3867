#!/usr/bin/env bash
# The test command: set up (idempotent), lint, type-check, then run every test tier.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
source env.sh
ruff check .
mypy --no-incremental --no-error-summary ros2_ws/src/rail_abs_controller/rail_abs_controller ros2_ws/src/rail_abs_sim/rail_abs_sim bench
python -m pytest "$@"
# each package's own tests (test/, ament layout), as `colcon test` runs them in a ROS install
(cd ros2_ws && colcon test --packages-select rail_abs_controller rail_abs_sim \
  --event-handlers console_cohesion+ && colcon test-result --verbose)
