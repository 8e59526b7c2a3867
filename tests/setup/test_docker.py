"""The Dockerfile cannot be built here (no engine), so check what can drift: sources and recipe."""

from __future__ import annotations

import shlex

from support.ros_env import REPO

DOCKERFILE = REPO / "docker" / "Dockerfile"


def instructions() -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) pairs, continuation lines joined, comments dropped."""
    joined, current = [], ""
    for raw in DOCKERFILE.read_text().splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        current = f"{current} {line[:-1]}" if line.endswith("\\") else f"{current} {line}"
        if not line.endswith("\\"):
            joined.append(current.strip())
            current = ""
    return [(text.split(None, 1)[0].upper(), text.split(None, 1)[1]) for text in joined]


def test_every_copy_source_exists():
    sources = []
    for instruction, args in instructions():
        if instruction in ("COPY", "ADD"):
            words = [w for w in shlex.split(args) if not w.startswith("--")]
            sources += words[:-1]
    assert sources, "the Dockerfile copies nothing"
    missing = [s for s in sources if not (REPO / s).exists()]
    assert not missing, f"COPY/ADD sources missing from the repository: {missing}"


def test_run_steps_call_the_setup_entry_point():
    runs = [args for instruction, args in instructions() if instruction == "RUN"]
    assert any("scripts/setup.sh" in run for run in runs)
    assert not any("colcon build" in run or "pip install" in run for run in runs), (
        "the image must not carry a second install recipe"
    )
