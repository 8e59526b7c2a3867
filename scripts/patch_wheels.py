"""Rewrite the build-machine include paths hard-coded in the ROS wheels' CMake export files.

The ros-python-wheels builds bake `/opt/python/cp311-cp311/...` into
INTERFACE_INCLUDE_DIRECTORIES, and CMake refuses to generate when those paths do not exist
("Imported target ... includes non-existent path"). This rewrites them, inside the given virtual
environment only, to this interpreter's include directory and numpy's. Idempotent: a second run
changes nothing.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

BUILD_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILD_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def patch(venv: Path) -> int:
    """Patch every .cmake file under venv/share; return how many files changed."""
    replacements = {
        BUILD_PYTHON_INCLUDE: sysconfig.get_paths()["include"],
        BUILD_NUMPY_INCLUDE: numpy.get_include(),
    }
    for target in replacements.values():
        if not Path(target).is_dir():
            msg = f"include directory {target} does not exist; install the Python headers"
            raise SystemExit(msg)
    changed = 0
    for path in sorted((venv / "share").rglob("*.cmake")):
        text = path.read_text()
        new = text
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: patch_wheels.py VENV")
    print(f"patched {patch(Path(sys.argv[1]))} CMake export file(s)")
