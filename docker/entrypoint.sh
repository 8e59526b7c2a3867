#!/usr/bin/env bash
# Source the workspace, then run the given command (a node executable, run_scenario, bash...).
set -e
# shellcheck disable=SC1091
source /rail-abs/env.sh
exec "$@"
