"""Measure the simulator of another commit beside this tree's: a worktree of it, and a probe script run on a
source tree in a fresh interpreter (its own ``sim_workers`` first on the path, one BLAS thread)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def checkout(rev: str) -> Path:
    """A detached worktree of ``rev`` (kept for later runs)."""
    path = Path(tempfile.gettempdir()) / f"dogbo-sim-baseline-{rev}"
    if not path.exists():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(path), rev], check=True,
                       capture_output=True)
    return path


def run_probe(tree: Path, code: str) -> dict:
    """The JSON object ``code`` prints last, run on ``tree``'s simulator."""
    env = {"PYTHONPATH": str(tree / "sim_workers"), "PATH": "/usr/bin:/bin", "HOME": str(Path.home()),
           "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])
