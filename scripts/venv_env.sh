# Environment of the project venv for building against the ROS 2 wheels (sourced, not run).
# AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH point at the venv, or CMake finds no rosidl typesupport.
_rail_abs_venv_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export VIRTUAL_ENV="$_rail_abs_venv_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
unset _rail_abs_venv_root
