"""Grid bookkeeping over a real SQLite file: failed chunks, retry, exact assembly."""

from __future__ import annotations

import numpy as np
import pytest
from dogbo.core.errors import ServiceError
from dogbo.grids import chunks as grid_chunks
from dogbo.grids import service
from dogbo.grids import storage as grid_storage
from dogbo.grids.schemas import GridCreate
from dogbo_sim.grid_chunk import COLUMNS


def fake_arrays(n: int, offset: float) -> dict:
    return {c: np.arange(n, dtype=float) + offset for c in COLUMNS}


def test_chunk_past_retries_is_failed_with_reason_and_can_be_retried(db, tmp_path):
    with db.session() as s:
        grid = service.create_grid(s, tmp_path, GridCreate(space="raibert5d", size=25, variants=0), chunk_size=10)
        gid = grid.id
        ids = [c.id for c in grid.chunks]
    assert len(ids) == 3
    with db.session() as s:
        grid_chunks.store_chunk_result(s, tmp_path, ids[0], fake_arrays(10, 0))
        grid_chunks.mark_chunk_failed(s, tmp_path, ids[1], "KilledWorker: worker died 3 times")
        assert service.get_grid(s, gid).status == "building"  # chunk 2 still open
        grid_chunks.store_chunk_result(s, tmp_path, ids[2], fake_arrays(5, 20))
        grid = service.get_grid(s, gid)
        assert grid.status == "failed"
        assert service.grid_out(s, grid).failures == ["chunk 1: KilledWorker: worker died 3 times"]
    with db.session() as s:
        retried = grid_chunks.retry_failed(s, service.get_grid(s, gid))
        assert [c.index for c in retried] == [1]
        assert service.get_grid(s, gid).status == "building"
        assert [c.id for c in grid_chunks.chunks_to_run(s, gid)] == [ids[1]]
    with db.session() as s:
        done = grid_chunks.store_chunk_result(s, tmp_path, ids[1], fake_arrays(10, 10))
        assert done is not None and done.status == "complete"
        table = grid_storage.load_table(done)
    assert np.array_equal(table["phi"], np.arange(25, dtype=float))  # chunks joined in order, once each
    with db.session() as s, pytest.raises(ServiceError, match="no failed chunks"):
        grid_chunks.retry_failed(s, service.get_grid(s, gid))


def test_a_result_arriving_twice_is_written_once(db, tmp_path):
    with db.session() as s:
        grid = service.create_grid(s, tmp_path, GridCreate(space="raibert5d", size=10, variants=0), chunk_size=10)
        cid = grid.chunks[0].id
    with db.session() as s:
        assert grid_chunks.store_chunk_result(s, tmp_path, cid, fake_arrays(10, 0)) is not None
    with db.session() as s:
        assert grid_chunks.store_chunk_result(s, tmp_path, cid, fake_arrays(10, 99)) is None
        assert grid_storage.load_table(service.get_grid(s, grid.id))["phi"][0] == 0.0


def test_wrong_row_count_is_refused(db, tmp_path):
    with db.session() as s:
        grid = service.create_grid(s, tmp_path, GridCreate(space="raibert5d", size=10, variants=0), chunk_size=10)
        with pytest.raises(ValueError, match="wrong number of rows"):
            grid_chunks.store_chunk_result(s, tmp_path, grid.chunks[0].id, fake_arrays(9, 0))
