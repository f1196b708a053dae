"""Checks for the whole suite: the compiled simulator is the one its sources describe; and the fixtures the
service's tests share (one real server per session, a study on it, a migrated database without a server)."""

from __future__ import annotations

import importlib.machinery
from collections.abc import Iterator
from pathlib import Path

import dogbo_sim
import pytest
from dogbo.core.db import Database, upgrade
from dogbo.testing import RunningServer, start_server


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


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> RunningServer:
    """One real server for the tests that do not restart it."""
    data = tmp_path_factory.mktemp("service") / "data"
    srv = start_server(data, workers=2, chunk_size=25)
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def ready_study(server: RunningServer) -> dict:
    """A stand-in-robot study with a small finished grid; no search around its first walker (its tests propose
    from the grid; the search: tests/api/test_service_loop.py)."""
    with server.client() as api:
        study = api.create_study({
            "name": "shared: 5-D stand-in", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
            "grid": {"space": "raibert5d", "size": 96, "seconds": 2.0},
            "robot": {"kind": "stand-in", "perturbed_seed": 7}, "trial_budget": 200, "neighbourhood": 0,
        })
        grid = api.wait_for_grid(study.grid_id, timeout=300)
        assert grid.status == "complete", grid
    return {"study_id": study.id, "grid_id": study.grid_id}


@pytest.fixture
def db(tmp_path: Path) -> Iterator[Database]:
    """A fresh, migrated SQLite file of the service's schema, without a server."""
    url = f"sqlite:///{tmp_path / 'g.sqlite'}"
    upgrade(url)
    database = Database(url)
    yield database
    database.dispose()
