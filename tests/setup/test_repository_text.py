"""The repository speaks of the software only: no README, doc, comment, docstring or message
tells how the project was made (numbered issues, work sessions, the machines it was developed
or tested on, what the code used to do). Words that name real things of the code (a ROS
session, a process's session) are not such phrases."""

from __future__ import annotations

import re
from pathlib import Path

from support.ros_env import REPO

ORDINALS = "first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth"
HISTORY = re.compile(
    r"\bissues? #?\d+"
    rf"|\b(?:{ORDINALS}|\d+(?:st|nd|rd|th)|this|last|previous|earlier) session\b"
    r"|\bsession \d+"
    r"|\bdevelopment machines?\b"
    r"|\bCI (?:machines?|runs?)\b"
    r"|\bused to (?:be|wait|give|print|raise|take|run|read)\b",
    re.IGNORECASE,
)
SOURCES = ("ros2_ws/src", "tests", "bench", "scripts", "docker", "docs")
SUFFIXES = {".py", ".md", ".sh", ".yaml", ".yml", ".xml", ".toml", ".msg", ".cfg"}


def texts() -> list[Path]:
    files = [REPO / "README.md", REPO / "pyproject.toml"]
    for folder in SOURCES:
        files += [p for p in (REPO / folder).rglob("*") if p.suffix in SUFFIXES and p.is_file()]
    return [p for p in files if p != Path(__file__).resolve()]


def test_no_text_tells_the_projects_history():
    found = [
        f"{path.relative_to(REPO)}:{number}: {line.strip()}"
        for path in texts()
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
        if HISTORY.search(line)
    ]
    assert found == [], "\n".join(found)


def test_the_scan_finds_such_a_phrase():
    for phrase in ("see issue 15", "in the sixth session", "on the development machine",
                   "a CI run found it", "it used to wait 60 s"):  # fmt: skip
        assert HISTORY.search(phrase), phrase
    for phrase in ("a ROS session", "start_new_session=True", "sessions of their own"):
        assert not HISTORY.search(phrase), phrase
