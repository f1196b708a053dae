"""A building grid's rate and ETA come from its chunks' completion times (grids/service.py build_rate)."""

from __future__ import annotations

from datetime import timedelta

import numpy as np
import pytest
from dogbo.grids import chunks as grid_chunks
from dogbo.grids import service
from dogbo.grids.models import GridChunk
from dogbo.grids.schemas import GridCreate
from dogbo_sim.grid_chunk import COLUMNS
from sqlalchemy import update


def test_eta_is_the_points_left_at_the_rate_of_the_last_chunks(db, tmp_path):
    with db.session() as s:
        grid = service.create_grid(s, tmp_path, GridCreate(space="raibert5d", size=100, variants=0), chunk_size=10)
        gid, ids = grid.id, [c.id for c in grid.chunks]
    with db.session() as s:
        progress = service.progress(s, service.get_grid(s, gid))
        assert progress.points_per_s is None and progress.eta_s is None  # nothing finished: no rate yet
    with db.session() as s:
        for cid in ids[:4]:
            grid_chunks.store_chunk_result(s, tmp_path, cid, {c: np.zeros(10) for c in COLUMNS})
    # The four finished 0, 2, 4 and 6 s after the first: 30 points in the 6 s after it, 5 points a second.
    with db.session() as s:
        start = service.get_grid(s, gid).created_at
        for k, cid in enumerate(ids[:4]):
            s.execute(update(GridChunk).where(GridChunk.id == cid).values(updated_at=start + timedelta(seconds=2 * k)))
    with db.session() as s:
        progress = service.progress(s, service.get_grid(s, gid))
        assert progress.points_done == 40
        assert progress.points_per_s == pytest.approx(5.0)
        assert progress.eta_s == pytest.approx(60 / 5.0)
    with db.session() as s:  # a grid no longer building has no ETA
        service.cancel_grid(s, tmp_path, service.get_grid(s, gid), "test")
    with db.session() as s:
        assert service.progress(s, service.get_grid(s, gid)).eta_s is None
