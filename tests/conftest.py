"""Checks for the whole suite: the compiled simulator is the one its sources describe."""

from __future__ import annotations

import importlib.machinery
from pathlib import Path

import dogbo_sim
import pytest


def pytest_sessionstart(session: pytest.Session) -> None:
    """Refuse to test a stale build: an extension older than its .py/.pyx or .pxd would run old code. The
    compiled modules are those with a .pxd (setup.py's rule)."""
    package = Path(dogbo_sim.__file__).parent
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    for name in sorted(p.stem for p in package.glob("*.pxd")):
        built = package / f"{name}{suffix}"
        if not built.exists():
            raise pytest.UsageError(f"{built.name} is not built: run `pip install -e .` (make setup)")
        sources = [p for p in (package / f"{name}.py", package / f"{name}.pyx", package / f"{name}.pxd") if p.exists()]
        stale = [p.name for p in sources if p.stat().st_mtime > built.stat().st_mtime]
        if stale:
            raise pytest.UsageError(f"{built.name} is older than {', '.join(stale)}: rebuild with `pip install -e .`"
                                    " (make setup)")
