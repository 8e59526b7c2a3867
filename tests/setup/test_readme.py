"""The README's code blocks marked `<!-- test: runs -->` run, in order, in one fresh interpreter
from the repository's root, as a reader who copies them would run them."""

from __future__ import annotations

import re
import subprocess
import sys

from support.ros_env import REPO

MARKED = re.compile(r"<!-- test: runs -->\n```python\n(.*?)```", re.DOTALL)


def test_the_readmes_marked_blocks_run():
    blocks = MARKED.findall((REPO / "README.md").read_text())
    assert len(blocks) >= 2  # the controller of one's own, and its run in process
    done = subprocess.run([sys.executable, "-c", "\n".join(blocks)], cwd=REPO,
                          capture_output=True, text=True, timeout=300, check=False)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert re.fullmatch(r"\d+\.\d m\n", done.stdout), done.stdout
