#!/usr/bin/env bash
# Source the workspace, then run the given command (a node executable, run_scenario, bash...).
# The command replaces this script (exec), so it keeps this process id, which is written to the
# pid file first: the healthcheck (rail-abs-healthcheck) looks at that process.
set -e
# shellcheck disable=SC1091
source /rail-abs/env.sh
pidfile=${RAIL_ABS_NODE_PIDFILE:-/tmp/rail-abs-node.pid}
echo "$$" >"$pidfile" || echo "rail-abs: cannot write $pidfile; the healthcheck will fail" >&2
exec "$@"
