# Source this to use rail-abs from this checkout: bash/zsh `source env.sh`.
# It puts the project venv (rclpy from the ROS 2 Jazzy wheels) and the built workspace on the
# paths, so the messages import and the executables under ros2_ws/install/<pkg>/lib/<pkg>/ run.
# Run scripts/setup.sh first.
_rail_abs_root=$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)
if [ ! -f "$_rail_abs_root/ros2_ws/install/setup.bash" ]; then
  echo "rail-abs: workspace not built; run $_rail_abs_root/scripts/setup.sh" >&2
  return 1 2>/dev/null || exit 1
fi
# colcon's setup scripts read unset variables: relax `set -u` while they run, if it is on.
case $- in *u*) _rail_abs_nounset=1; set +u ;; *) _rail_abs_nounset= ;; esac
# shellcheck disable=SC1091
source "$_rail_abs_root/scripts/venv_env.sh"
# shellcheck disable=SC1091
source "$_rail_abs_root/ros2_ws/install/setup.bash"
[ -n "$_rail_abs_nounset" ] && set -u
unset _rail_abs_nounset
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RAIL_ABS_ROOT="$_rail_abs_root"
# run_scenario, report and compare as plain commands (ros2 run works too, where installed)
export PATH="$_rail_abs_root/ros2_ws/install/rail_abs_sim/lib/rail_abs_sim:$PATH"
unset _rail_abs_root
