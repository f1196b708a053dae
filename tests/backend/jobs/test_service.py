"""GET /studies/{id}/jobs: a study page's jobs panel counts that study's jobs, not every study's."""

from __future__ import annotations

import math

import pytest
from dogbo.client import ApiError

from tests.api.test_grid_hardening import wait_until


def total(counts: dict[str, int]) -> int:
    return sum(counts.values())


def test_each_study_counts_its_own_jobs_and_the_pool_is_shared(server, ready_study):
    with server.client() as api:
        own = api.create_study({"name": "jobs: own grid", "space": "raibert5d", "profile": "0.4x10", "seconds": 3,
                                "grid": {"space": "raibert5d", "size": 24, "seconds": 1.0},
                                "neighbourhood": 0})
        grid = api.wait_for_grid(own.grid_id, timeout=300)
        shared = api.create_study({"name": "jobs: shared grid", "space": "raibert5d", "profile": "0.4x10",
                                   "seconds": 3, "grid_id": ready_study["grid_id"], "neighbourhood": 0})
        for params in ([0.5, 0.3, 0.0, -1000, -150], [0.4, 0.3, 0.02, -900, -140], [0.6, 0.35, 0.0, -800, -120]):
            api.add_manual_trial(own.id, params)
        api.add_manual_trial(shared.id, [0.5, 0.3, 0.0, -1000, -150])
        wait_until("the previews done", lambda: all(
            t.preview_status != "pending" for s in (own.id, shared.id) for t in api.trials(s).items), timeout=120)
        mine, theirs, every = api.jobs(own.id), api.jobs(shared.id), api.jobs()
    assert mine["study_id"] == own.id and every["study_id"] is None
    assert mine["grid_chunks"] == {"done": math.ceil(24 / grid.chunk_size)}  # its own grid's chunks only
    assert total(mine["previews"]) == 3 and total(theirs["previews"]) == 1
    assert total(every["previews"]) >= 4 and total(every["grid_chunks"]) > total(mine["grid_chunks"])
    assert len(mine["workers"]) == len(every["workers"]) >= 1 and mine["pool"] == every["pool"]
    with server.client() as api, pytest.raises(ApiError, match="study 999999"):
        api.jobs(999_999)
