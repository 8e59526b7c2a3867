"""The set-up command: idempotent, and each missing prerequisite named with its install command.

Prerequisites are removed by running scripts/setup.sh with a PATH made of symlinks to every
system tool except the one under test, so the real script runs, unmodified.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from support.ros_env import REPO

SETUP = REPO / "scripts" / "setup.sh"
REAL_PYTHON = Path(sys.base_prefix) / "bin" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
SYSTEM_DIRS = ("/usr/local/bin", "/usr/bin", "/bin")


def sandbox_path(tmp_path: Path, drop: set[str], python: Path | None) -> str:
    """A bin folder linking every system tool but `drop` and the system Pythons."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for directory in SYSTEM_DIRS:
        for tool in Path(directory).iterdir():
            name = tool.name
            if name in drop or name.startswith("python") or (bin_dir / name).exists():
                continue
            (bin_dir / name).symlink_to(tool)
    if python is not None:
        for name in ("python3", "python3.11"):
            (bin_dir / name).symlink_to(python)
    return str(bin_dir)


def fake_python(tmp_path: Path, body: str) -> Path:
    script = tmp_path / "fake_python"
    script.write_text(f"#!/bin/sh\n{body}\n")
    script.chmod(0o755)
    return script


def run_setup(path: str, root: Path = REPO, **extra: str) -> subprocess.CompletedProcess[str]:
    env = {"PATH": path, "HOME": os.environ.get("HOME", "/root"), **extra}
    return subprocess.run(
        ["bash", str(root / "scripts" / "setup.sh")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_second_run_does_no_work():
    env = {**os.environ}
    first = subprocess.run(
        ["bash", str(SETUP)], env=env, capture_output=True, text=True, timeout=900, check=False
    )
    assert first.returncode == 0, first.stderr
    second = subprocess.run(
        ["bash", str(SETUP)], env=env, capture_output=True, text=True, timeout=300, check=False
    )
    assert second.returncode == 0, second.stderr
    assert "installing" not in second.stderr
    assert "building" not in second.stderr
    assert "ready" in second.stderr


@pytest.mark.parametrize(
    ("missing", "named", "install_hint"),
    [
        ({"cmake"}, "cmake not found", "apt-get install cmake"),
        (
            {"cc", "gcc", "x86_64-linux-gnu-gcc", "gcc-12", "x86_64-linux-gnu-gcc-12"},
            "no C compiler",
            "apt-get install build-essential",
        ),
        (
            {"c++", "g++", "x86_64-linux-gnu-g++", "g++-12", "x86_64-linux-gnu-g++-12"},
            "no C++ compiler",
            "apt-get install build-essential",
        ),
    ],
)
def test_missing_tool_is_named(tmp_path, missing, named, install_hint):
    result = run_setup(sandbox_path(tmp_path, missing, REAL_PYTHON))
    assert result.returncode != 0
    assert named in result.stderr
    assert install_hint in result.stderr


def test_wrong_python_version_is_named(tmp_path):
    python = fake_python(tmp_path, 'case "$1" in --version) echo "Python 3.10.12";; esac\nexit 1')
    result = run_setup(sandbox_path(tmp_path, set(), python))
    assert result.returncode != 0
    assert "CPython 3.11 not found" in result.stderr
    assert "Python 3.10.12" in result.stderr
    assert "apt-get install python3.11" in result.stderr


def test_missing_venv_module_is_named(tmp_path):
    python = fake_python(
        tmp_path, f'case "$2" in *ensurepip*) exit 1;; esac\nexec {REAL_PYTHON} "$@"'
    )
    result = run_setup(sandbox_path(tmp_path, set(), python))
    assert result.returncode != 0
    assert "venv module" in result.stderr
    assert "apt-get install python3.11-venv" in result.stderr


def test_unreachable_package_index_is_named(tmp_path):
    root = tmp_path / "repo"
    (root / "scripts").mkdir(parents=True)
    for name in ("setup.sh", "venv_env.sh", "patch_wheels.py"):
        shutil.copy(REPO / "scripts" / name, root / "scripts" / name)
    shutil.copy(REPO / "requirements.lock", root / "requirements.lock")
    (root / "ros2_ws" / "src").mkdir(parents=True)
    result = run_setup(
        os.environ["PATH"],
        root,
        PIP_CONFIG_FILE=os.devnull,
        PIP_INDEX_URL="http://127.0.0.1:9/simple",
        PIP_RETRIES="0",
        PIP_TIMEOUT="3",
        RAIL_ABS_PYTHON=str(REAL_PYTHON),
    )
    assert result.returncode != 0
    assert "cannot reach the Python package index" in result.stderr
    assert not (root / ".stamps" / "lock").exists()


@pytest.mark.slow
def test_a_changed_msg_triggers_a_rebuild(tmp_path):
    """In a copy of the checkout (sharing the venv): nothing changed, no build; a .msg edited, a
    rebuild of the message package alone, whose generated code carries the edit."""
    root = tmp_path / "repo"
    (root / "ros2_ws").mkdir(parents=True)
    for name in ("scripts", ".stamps"):
        shutil.copytree(REPO / name, root / name)
    shutil.copy(REPO / "requirements.lock", root / "requirements.lock")
    for name in ("src", "install"):
        shutil.copytree(REPO / "ros2_ws" / name, root / "ros2_ws" / name, symlinks=True)
    (root / ".venv").symlink_to(REPO / ".venv")
    env = dict(os.environ)
    unchanged = run_setup(env["PATH"], root)
    assert unchanged.returncode == 0, unchanged.stderr
    assert "building" not in unchanged.stderr
    msg = root / "ros2_ws/src/rail_abs_msgs/msg/BrakeDemand.msg"
    msg.write_text(msg.read_text() + "# a comment added by the rebuild test\n")
    changed = run_setup(env["PATH"], root)
    assert changed.returncode == 0, changed.stderr
    assert "building the workspace with colcon: rail_abs_msgs\n" in changed.stderr
    installed = root / "ros2_ws/install/rail_abs_msgs/share/rail_abs_msgs/msg/BrakeDemand.msg"
    assert "added by the rebuild test" in installed.read_text()
