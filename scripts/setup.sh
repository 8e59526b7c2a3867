#!/usr/bin/env bash
# One idempotent set-up: project venv with the pinned ROS 2 Jazzy wheels, the wheel fixes,
# the colcon build, and env.sh to source. A second run with nothing changed does no work.
# Writes only inside the repository.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV="$ROOT/.venv"
STAMPS="$ROOT/.stamps"
WS="$ROOT/ros2_ws"
PYTHON="${RAIL_ABS_PYTHON:-}"

say() { printf '[setup] %s\n' "$*" >&2; }
die() { printf '[setup] error: %s\n' "$*" >&2; exit 1; }

find_python() {
  local candidate
  for candidate in "$PYTHON" python3.11 python3; do
    [ -n "$candidate" ] || continue
    command -v "$candidate" >/dev/null 2>&1 || continue
    if "$candidate" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
      command -v "$candidate"; return 0
    fi
  done
  return 1
}

check_prerequisites() {
  PYTHON=$(find_python) || die "CPython 3.11 not found (the ROS 2 Jazzy wheels are pinned for cp311).
  Found: $(python3 --version 2>&1 || echo 'no python3'). Install it: apt-get install python3.11 python3.11-venv python3.11-dev
  or point RAIL_ABS_PYTHON at a 3.11 interpreter."
  command -v cmake >/dev/null 2>&1 || die "cmake not found. Install it: apt-get install cmake"
  command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 \
    || die "no C compiler (cc/gcc) found. Install it: apt-get install build-essential"
  command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 \
    || die "no C++ compiler (c++/g++) found. Install it: apt-get install build-essential"
  "$PYTHON" -c 'import venv, ensurepip' 2>/dev/null \
    || die "the Python venv module (with ensurepip) is missing. Install it: apt-get install python3.11-venv"
  "$PYTHON" -c 'import sysconfig, os, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
    || die "Python.h not found (needed to build the message package). Install it: apt-get install python3.11-dev"
}

# A content hash of the files that, when changed, call for the step to run again.
hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -d' ' -f1; }
stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; printf '%s' "$2" > "$STAMPS/$1"; }

check_index() {
  "$VENV/bin/pip" index versions ros-jazzy-rclpy >/dev/null 2>&1 \
    || die "cannot reach the Python package index (pip index versions ros-jazzy-rclpy failed).
  Check the network or pip's index-url (pip config list), then run this again."
}

install_venv() {
  if [ ! -x "$VENV/bin/python" ]; then
    say "creating virtual environment $VENV"
    "$PYTHON" -m venv "$VENV" || die "python -m venv failed. Install it: apt-get install python3.11-venv"
    stamp_set venv-python "$("$VENV/bin/python" -c 'import sys; print(sys.version)')"
  fi
  local want
  want=$(hash_of "$ROOT/requirements.lock")
  if stamp_ok lock "$want"; then return 0; fi
  check_index
  say "installing pinned packages from requirements.lock"
  export PIP_CACHE_DIR="$ROOT/.cache/pip"  # nothing written outside the repository
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "$(grep -E '^pip==' "$ROOT/requirements.lock")"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$ROOT/requirements.lock"
  "$VENV/bin/python" "$ROOT/scripts/patch_wheels.py" "$VENV" >&2
  stamp_set lock "$want"
  rm -f "$STAMPS"/build-*  # new wheels: rebuild the workspace
}

PACKAGES=(rail_abs_msgs rail_abs_controller rail_abs_sim)

package_hash() {
  # RAIL_ABS_PURE_PYTHON=1 builds the model without mypyc (rail_abs_sim/setup.py): part of its key
  local extra=""
  [ "$1" = rail_abs_sim ] && extra="pure=${RAIL_ABS_PURE_PYTHON:-}"
  (cd "$WS/src/$1" && find . -type f -not -name '*.pyc' -not -path '*/__pycache__/*' | LC_ALL=C sort | xargs sha256sum; echo "$extra") | sha256sum | cut -d' ' -f1
}

build_workspace() {
  # each package is built when its own files have changed: the two Python packages generate
  # nothing from the messages, so an edited .msg rebuilds rail_abs_msgs alone
  local pkg changed=()
  for pkg in "${PACKAGES[@]}"; do
    if ! stamp_ok "build-$pkg" "$(package_hash "$pkg")" || [ ! -d "$WS/install/$pkg" ]; then
      changed+=("$pkg")
    fi
  done
  [ -f "$WS/install/setup.bash" ] || changed=("${PACKAGES[@]}")
  [ "${#changed[@]}" -gt 0 ] || return 0
  say "building the workspace with colcon: ${changed[*]}"
  if [[ " ${changed[*]} " == *" rail_abs_sim "* ]]; then
    # colcon and setuptools leave built and installed files in place: an earlier build's compiled
    # modules would shadow the .py files of modules the build no longer compiles (or, pure, none)
    rm -rf "$WS/build/rail_abs_sim"
    if [ -d "$WS/install/rail_abs_sim" ]; then
      find "$WS/install/rail_abs_sim" -name '*.so' -delete
      remove_stale_modules
    fi
  fi
  (
    # shellcheck disable=SC1091
    source "$ROOT/scripts/venv_env.sh"
    cd "$WS"
    colcon build --packages-select "${changed[@]}" --event-handlers console_cohesion- \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python" >"$STAMPS/colcon.log" 2>&1 \
      || { tail -n 60 "$STAMPS/colcon.log" >&2; exit 1; }
  ) || die "colcon build failed; full log in $STAMPS/colcon.log"
  if [[ " ${changed[*]} " == *" rail_abs_sim "* ]]; then warm_kernel; fi
  for pkg in "${changed[@]}"; do stamp_set "build-$pkg" "$(package_hash "$pkg")"; done
}

remove_stale_modules() {
  # the installed .py files of modules the sources no longer have: colcon leaves them in place
  local site installed
  for site in "$WS"/install/rail_abs_sim/lib/python3*/site-packages/rail_abs_sim; do
    [ -d "$site" ] || continue
    while IFS= read -r installed; do
      [ -f "$WS/src/rail_abs_sim/rail_abs_sim/$installed" ] || rm -f "$site/$installed"
    done < <(cd "$site" && find . -name '*.py' -not -path '*/__pycache__/*')
  done
}

warm_kernel() {
  # numba compiles the plant kernel into its cache in the installed package (model/kernel/)
  (
    # shellcheck disable=SC1091
    source "$ROOT/scripts/venv_env.sh"
    set +u  # colcon's setup scripts read unset variables
    # shellcheck disable=SC1091
    source "$WS/install/setup.bash"
    python -m rail_abs_sim.model.kernel_warm "$WS/src/rail_abs_sim/scenarios"
  ) || die "the plant kernel did not compile (python -m rail_abs_sim.model.kernel_warm)"
}

main() {
  check_prerequisites
  mkdir -p "$STAMPS"
  install_venv
  build_workspace
  say "ready: source $ROOT/env.sh"
}

main "$@"
