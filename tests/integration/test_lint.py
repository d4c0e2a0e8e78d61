"""The tree is ruff-clean under the pinned ruff (the ``test`` extra) and the rules in pyproject.toml: a lint
finding fails the suite, so CI, which runs no separate lint step, cannot land one."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_ruff_finds_nothing_in_the_tree():
    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise", "."],
                          cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
