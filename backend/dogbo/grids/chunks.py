"""A grid build's chunk rows: made in batches, claimed for simulation, their results stored, the grid settled
(complete once every chunk is done, failed when one failed) and failed chunks retried.

No write transaction here does work that grows with the grid: a request inserts at most ``INLINE_CHUNK_ROWS``
chunk rows; the rest (``ROW_BATCH`` per transaction), the points file and the assembled table are made by the
dispatcher outside any write transaction (``grids.storage``).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
from sqlalchemy import func, insert, select, update
from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.core.db import utcnow
from dogbo.core.errors import conflict
from dogbo.grids.models import Grid, GridChunk
from dogbo.grids.storage import (
    chunk_count,
    chunk_path,
    columns_of,
    remove_files_after_commit,
    table_path,
    write_chunk_file,
    write_table,
)
from dogbo.statuses import ChunkStatus, GridStatus

INLINE_CHUNK_ROWS = 500  # chunk rows the creating request inserts itself (a few ms)
ROW_BATCH = 1000  # chunk rows per write transaction when the dispatcher adds or claims them
OPEN = (ChunkStatus.PENDING, ChunkStatus.RUNNING)  # a chunk still to simulate
SETTLED = (ChunkStatus.DONE, ChunkStatus.CANCELLED)  # a chunk no result changes


def missing_chunk_rows(session: Session, grid: Grid) -> int:
    return chunk_count(grid) - (session.scalar(select(func.count()).where(GridChunk.grid_id == grid.id)) or 0)


def add_chunk_rows(session: Session, grid: Grid, limit: int) -> int:
    """Insert up to ``limit`` more of the grid's chunk rows (in index order, one executemany); returns how
    many are still missing. Rows are always made in order, so the next index is the count."""
    have = session.scalar(select(func.count()).where(GridChunk.grid_id == grid.id)) or 0
    total = chunk_count(grid)
    stop = min(total, have + limit)
    size, step = grid.size, grid.chunk_size
    rows = [{"grid_id": grid.id, "index": i, "start": i * step, "stop": min((i + 1) * step, size)}
            for i in range(have, stop)]
    if rows:
        session.execute(insert(GridChunk.__table__), rows)
    return total - stop


def status_counts(session: Session, grid_id: int) -> dict[str, tuple[int, int]]:
    rows = session.execute(
        select(GridChunk.status, func.count(), func.sum(GridChunk.stop - GridChunk.start))
        .where(GridChunk.grid_id == grid_id).group_by(GridChunk.status)
    ).all()
    return {status: (n, pts or 0) for status, n, pts in rows}


def store_chunk_result(session: Session, data_dir: Path, chunk_id: int, arrays: dict[str, np.ndarray]) -> Grid | None:
    """Write a finished chunk's arrays and mark it done (idempotent: a chunk done twice is written once; a
    cancelled one is ignored). Returns the grid when this chunk completed it. A chunk's file is a pure
    function of its points, so one already there (written before this transaction) is kept."""
    chunk = session.get(GridChunk, chunk_id)
    if chunk is not None and chunk.grid.status == GridStatus.CANCELLED:  # its file, written just before, goes too
        remove_files_after_commit(session, data_dir, chunk.grid_id)
    if chunk is None or chunk.status in SETTLED or chunk.grid.status == GridStatus.CANCELLED:
        return None
    path = chunk_path(data_dir, chunk.grid_id, chunk.index)
    if not path.exists():
        write_chunk_file(data_dir, chunk.grid_id, chunk.index, chunk.stop - chunk.start, arrays, columns_of(chunk.grid))
    chunk.status, chunk.path, chunk.error = ChunkStatus.DONE, files.stored(data_dir, path), None
    session.flush()
    return _settle(session, data_dir, chunk.grid)


def mark_chunk_failed(session: Session, data_dir: Path, chunk_id: int, reason: str) -> None:
    chunk = session.get(GridChunk, chunk_id)
    if chunk is None or chunk.status in SETTLED or chunk.grid.status == GridStatus.CANCELLED:
        return
    chunk.status, chunk.error = ChunkStatus.FAILED, reason
    session.flush()
    _settle(session, data_dir, chunk.grid)


def completes_grid(session: Session, chunk_id: int) -> Grid | None:
    """The chunk's grid if every other chunk of it is done (so storing this one completes it)."""
    chunk = session.get(GridChunk, chunk_id)
    if chunk is None or chunk.status not in OPEN or chunk.grid.status != GridStatus.BUILDING:
        return None
    counts = status_counts(session, chunk.grid_id)
    others_open = sum(n for status, (n, _) in counts.items() if status != ChunkStatus.DONE) - 1
    rows = sum(n for n, _ in counts.values())
    return chunk.grid if others_open == 0 and rows == chunk_count(chunk.grid) else None


def _settle(session: Session, data_dir: Path, grid: Grid) -> Grid | None:
    """Once every chunk row exists and none is open: complete if all are done, else failed. Returns the grid
    when it just completed."""
    if grid.status == GridStatus.FAILED and grid.error:  # its files could not be written: it waits for a retry
        return None
    counts = {status: n for status, (n, _) in status_counts(session, grid.id).items()}
    if any(counts.get(status, 0) for status in OPEN) or sum(counts.values()) < chunk_count(grid):
        return None
    if counts.get(ChunkStatus.FAILED, 0):
        grid.status = GridStatus.FAILED
        return None
    assemble(data_dir, grid)
    return grid


def assemble(data_dir: Path, grid: Grid) -> None:
    """Mark the grid complete with its table; the dispatcher writes the table before this transaction
    (``write_table``), so here it is only written when missing (a direct call, a small grid)."""
    path = table_path(data_dir, grid.id)
    if not path.exists():
        write_table(data_dir, grid)
    grid.path, grid.status, grid.completed_at = files.stored(data_dir, path), GridStatus.COMPLETE, utcnow()


def fail_grid(session: Session, grid_id: int, reason: str) -> None:
    """A building grid whose own files (its points, its table) could not be written: failed with the reason,
    its chunks as they are (what is done stays done); a retry builds the rest."""
    grid = session.get(Grid, grid_id)
    if grid is not None and grid.status == GridStatus.BUILDING:
        grid.status, grid.error = GridStatus.FAILED, reason


def settle_grid(session: Session, data_dir: Path, grid_id: int) -> Grid | None:
    """Settle a building grid none of whose chunks is open (a crash after its last result); see ``_settle``."""
    grid = session.get(Grid, grid_id)
    return _settle(session, data_dir, grid) if grid is not None and grid.status == GridStatus.BUILDING else None


class Claimed(NamedTuple):
    id: int
    index: int
    start: int
    stop: int
    attempts: int


def building_grids(session: Session) -> list[Grid]:
    return list(session.scalars(select(Grid).where(Grid.status == GridStatus.BUILDING).order_by(Grid.id)))


def chunks_to_run(session: Session, grid_id: int | None = None) -> list[GridChunk]:
    q = select(GridChunk).join(Grid).where(Grid.status == GridStatus.BUILDING, GridChunk.status.in_(OPEN))
    if grid_id is not None:
        q = q.where(GridChunk.grid_id == grid_id)
    return list(session.scalars(q.order_by(GridChunk.grid_id, GridChunk.index)))


def claim_chunks(session: Session, grid_id: int, after_index: int, skip: set[int], limit: int = ROW_BATCH
                 ) -> tuple[list[Claimed], int | None]:
    """Mark the next open chunks of a building grid (index > ``after_index``, id not in ``skip``: in
    flight) running, one attempt more. Returns them and the last index claimed (None when none was left)."""
    q = (select(GridChunk.id, GridChunk.index, GridChunk.start, GridChunk.stop, GridChunk.attempts).join(Grid)
         .where(GridChunk.grid_id == grid_id, Grid.status == GridStatus.BUILDING, GridChunk.status.in_(OPEN),
                GridChunk.index > after_index))
    if skip:
        q = q.where(GridChunk.id.not_in(skip))
    # Row.index is tuple.index, so the columns are read by position.
    claimed = [Claimed(r[0], r[1], r[2], r[3], r[4] + 1) for r in session.execute(q.order_by(GridChunk.index)
                                                                                   .limit(limit))]
    if not claimed:
        return [], None
    session.execute(update(GridChunk).where(GridChunk.id.in_([c.id for c in claimed]))
                    .values(status=ChunkStatus.RUNNING, attempts=GridChunk.attempts + 1)
                    .execution_options(synchronize_session=False))
    return claimed, claimed[-1].index


def open_chunk_count(session: Session) -> int:
    """Chunks still to simulate in every building grid (rows not done, and rows not made yet)."""
    open_rows = session.scalar(select(func.count()).select_from(GridChunk).join(Grid).where(
        Grid.status == GridStatus.BUILDING, GridChunk.status.in_(OPEN))) or 0
    return open_rows + sum(missing_chunk_rows(session, g) for g in building_grids(session))


def retry_failed(session: Session, grid: Grid) -> list[GridChunk]:
    if grid.status == GridStatus.CANCELLED:
        raise conflict(f"grid {grid.id} was cancelled and is never built again; create a new grid instead",
                       status=grid.status)
    failed = list(session.scalars(select(GridChunk).where(GridChunk.grid_id == grid.id,
                                                          GridChunk.status == ChunkStatus.FAILED)
                                  .order_by(GridChunk.index)))
    if not failed and not (grid.status == GridStatus.FAILED and grid.error):
        raise conflict(f"grid {grid.id} has no failed chunks to retry (status {grid.status})", status=grid.status)
    for c in failed:
        c.status, c.error = ChunkStatus.PENDING, None
    grid.status, grid.error = GridStatus.BUILDING, None
    session.flush()
    return failed
