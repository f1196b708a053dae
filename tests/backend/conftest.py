from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from dogbo.core.db import Database, upgrade
from dogbo.testing import RunningServer, start_server


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> RunningServer:
    """One real server for the tests that do not restart it."""
    data = tmp_path_factory.mktemp("service") / "data"
    srv = start_server(data, workers=2, chunk_size=25)
    yield srv
    srv.stop()


@pytest.fixture(scope="session")
def ready_study(server: RunningServer) -> dict:
    """A stand-in-robot study with a small finished grid."""
    with server.client() as api:
        study = api.create_study({
            "name": "shared: 5-D stand-in", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
            "grid": {"space": "raibert5d", "size": 96, "seconds": 2.0},
            "robot": {"kind": "stand-in", "perturbed_seed": 7}, "trial_budget": 200,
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
