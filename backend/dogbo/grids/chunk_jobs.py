"""A grid's chunks as a job kind: submitted a window at a time per grid, their results stored as chunk files
and rows, the grid settled once the last is in.

A grid's fill (``fill``, in the submitter's thread) makes its points file, the chunk rows the creating request
did not make and the claims (rows marked running, a batch per short write transaction); the Dask submissions
happen outside any transaction.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

import numpy as np
from dogbo_sim.grid_chunk import run_grid_chunk
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.grids import chunks as grid_chunks
from dogbo.grids import service as grids
from dogbo.grids import storage as grid_storage
from dogbo.grids.models import Grid, GridChunk
from dogbo.jobs.kinds import Scope, Task
from dogbo.statuses import GridStatus

if TYPE_CHECKING:
    from dogbo.jobs.dispatch import Dispatcher

log = logging.getLogger(__name__)

KIND = "chunk"


class GridChunkJobs:
    name, panel = KIND, "grid_chunks"

    def __init__(self, dispatcher: Dispatcher) -> None:
        self._dispatcher = dispatcher
        self._data = dispatcher.settings.data_dir
        self._retries = dispatcher.settings.task_retries
        self._rows_complete: set[int] = set()  # grids whose chunk rows all exist

    # -- submission ---------------------------------------------------------------------------------
    def fill(self, grid_id: int) -> None:
        """The grid's points file, its missing chunk rows, and tasks for its open chunks that have none in flight,
        while the window has room. Safe to call again (a retry, a resume, a pool restart)."""
        db, submitter = self._dispatcher.db, self._dispatcher.submitter
        with db.session(write=False) as s:
            grid = s.get(Grid, grid_id)
            if grid is None or grid.status != GridStatus.BUILDING:
                return
            spec = (grid.space, grid.profile, grid.seconds, grid.variant, grid.variants, grid.seed)
            rows_missing = grid_id not in self._rows_complete and grid_chunks.missing_chunk_rows(s, grid) > 0
        try:
            points = np.load(grid_storage.ensure_points(self._data, grid), mmap_mode="r")
        except OSError as exc:  # a full disk: the grid fails with the reason, and a retry builds it
            self._fail_grid(grid_id, files.failure_reason(exc, f"grid {grid_id}'s points file"))
            return
        while rows_missing:  # the chunk rows the creating request left to us, a batch per transaction
            with db.session() as s:
                current = s.get(Grid, grid_id)
                if current.status != GridStatus.BUILDING:
                    return
                rows_missing = grid_chunks.add_chunk_rows(s, current, grid_chunks.ROW_BATCH) > 0
        self._rows_complete.add(grid_id)
        after: int | None = -1
        while after is not None:
            room, in_flight = submitter.room(KIND, grid_id)
            if room <= 0:
                return
            with db.session() as s:
                claimed, after = grid_chunks.claim_chunks(s, grid_id, after, in_flight, limit=room)
            submitter.submit(KIND, [self._task(grid_id, c, spec, points) for c in claimed], group=grid_id)
        self._settle_if_idle(grid)

    @staticmethod
    def _task(grid_id: int, c: grid_chunks.Claimed, spec: tuple, points: np.ndarray) -> Task:
        space, profile, seconds, variant, variants, seed = spec
        return Task(c.id, f"grid{grid_id}-chunk{c.index}-try{c.attempts}", run_grid_chunk,
                    (space, points[c.start:c.stop].tolist(), profile, seconds, variant, None, variants, seed))

    def _settle_if_idle(self, grid: Grid) -> None:
        """A building grid with no open chunk left (the server died after its last result, before it was
        marked complete): write its table, then settle it."""
        with self._dispatcher.db.session(write=False) as s:
            current = s.get(Grid, grid.id)
            if current is None or current.status != GridStatus.BUILDING:
                return
            p = grids.progress(s, current)
        if p.chunks_done + p.chunks_failed + p.chunks_cancelled < p.chunks_total:
            return
        if p.chunks_done == p.chunks_total:
            try:
                grid_storage.write_table(self._data, grid)
            except OSError as exc:
                self._fail_grid(grid.id, files.failure_reason(exc, f"grid {grid.id}'s table"))
                return
        self._dispatcher.writer.write(lambda s: grid_chunks.settle_grid(s, self._data, grid.id),
                                      f"grid {grid.id}'s end")

    def _fail_grid(self, grid_id: int, reason: str) -> None:
        log.error("grid %s failed: %s", grid_id, reason)
        self._dispatcher.writer.write(lambda s: grid_chunks.fail_grid(s, grid_id, reason),
                                      f"grid {grid_id}'s failure")

    def _building(self) -> list[int]:
        with self._dispatcher.db.session(write=False) as s:
            return [g.id for g in grid_chunks.building_grids(s)]

    def resume(self) -> int:
        with self._dispatcher.db.session(write=False) as s:
            open_chunks = grid_chunks.open_chunk_count(s)
        self.resubmit_lost()
        return open_chunks

    def resubmit_lost(self) -> None:
        for grid_id in self._building():  # a fill claims only the open chunks that have no live task
            self._dispatcher.fill(KIND, grid_id)

    def run_again(self, chunk_id: int) -> None:
        with self._dispatcher.db.session(write=False) as s:
            chunk = s.get(GridChunk, chunk_id)
            grid_id = chunk.grid_id if chunk is not None and chunk.status in grid_chunks.OPEN else None
        if grid_id is not None:
            self._dispatcher.fill(KIND, grid_id)  # claims the open chunks that have no live task, this one among them

    # -- results ------------------------------------------------------------------------------------
    def store(self, chunk_id: int, value: Any, error: str | None) -> None:
        """Files first, outside any write transaction (the chunk's, and the grid's table if this chunk is its
        last), then one short transaction marks the chunk done (and the grid complete)."""
        data, write = self._data, self._dispatcher.writer.write
        reason = f"failed after {self._retries} retries: {error}"
        if error is None:
            with self._dispatcher.db.session(write=False) as s:
                chunk = s.get(GridChunk, chunk_id)
                if chunk is None or chunk.status not in grid_chunks.OPEN:
                    return
                grid_id, index, rows = chunk.grid_id, chunk.index, chunk.stop - chunk.start
                columns = grid_storage.columns_of(chunk.grid)
                last = grid_chunks.completes_grid(s, chunk_id)
            try:
                grid_storage.write_chunk_file(data, grid_id, index, rows, value, columns)
            except ValueError as exc:
                reason = f"a result that cannot be stored: {exc}"
            except OSError as exc:  # a full disk: the chunk fails with the reason, and a retry runs it again
                reason = files.failure_reason(exc, "its results")
            else:
                table_error = None
                if last is not None:
                    try:
                        grid_storage.write_table(data, last)
                    except OSError as exc:
                        table_error = files.failure_reason(exc, f"grid {grid_id}'s table")
                        log.error("grid %s failed: %s", grid_id, table_error)

                def done(s: Session) -> None:
                    if table_error is not None:  # the chunk is done; the grid waits for a retry to write its table
                        grid_chunks.fail_grid(s, grid_id, table_error)
                    grid_chunks.store_chunk_result(s, data, chunk_id, value)

                write(done, f"chunk {chunk_id}'s result")
                return
        write(lambda s: grid_chunks.mark_chunk_failed(s, data, chunk_id, reason), f"chunk {chunk_id}'s failure")

    def counts(self, session: Session, scope: Scope) -> dict[str, int]:
        q = select(GridChunk.status, func.count()).group_by(GridChunk.status)
        if scope.study_id is not None:
            q = q.where(GridChunk.grid_id == scope.grid_id)
        return {str(k): n for k, n in session.execute(q).all()}
