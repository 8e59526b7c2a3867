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
# the manual: its generated reference current, and the site built with every link checked
python scripts/docs_reference.py --check
NO_MKDOCS_2_WARNING=1 mkdocs build --strict --quiet --site-dir "$(mktemp -d)"
# Two test processes (pytest-xdist; each module on one, which builds its fixtures once), each
# graph on a ROS domain of its own. Then, alone, the tests that act at a wall-clock moment of a
# run, which another test's load would shift. Exit 5: the arguments select nothing of a tier.
set +e
python -m pytest --numprocesses 2 --dist loadscope -m "not serial" "$@"
parallel=$?
python -m pytest -m serial "$@"
alone=$?
set -e
for rc in "$parallel" "$alone"; do
  [ "$rc" -eq 0 ] || [ "$rc" -eq 5 ] || exit "$rc"
done
[ "$parallel" -eq 0 ] || [ "$alone" -eq 0 ] || exit 5
# each package's own tests (test/, ament layout), as `colcon test` runs them in a ROS install
(cd ros2_ws && colcon test --packages-select rail_abs_controller rail_abs_sim \
  --event-handlers console_cohesion+ && colcon test-result --verbose)
