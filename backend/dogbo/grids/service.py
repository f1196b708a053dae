"""Grid builds: Sobol points -> chunk rows -> simulation jobs; results land in files as they arrive.

No write transaction here does work that grows with the grid: a request inserts the grid row and at most
``INLINE_CHUNK_ROWS`` chunk rows; the points file, the remaining chunk rows (``ROW_BATCH`` per transaction)
and the assembled table are made by the dispatcher outside any write transaction (files go to a temporary
name and are moved into place, so a crash leaves either the whole file or none).
"""

from __future__ import annotations

import shutil
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np
from dogbo_sim.grid_chunk import COLUMNS, ROBUST_COLUMNS
from dogbo_sim.landscape import sobol_points
from sqlalchemy import func, insert, select, update
from sqlalchemy.orm import Session, object_session

from dogbo.audit.service import record
from dogbo.core import files
from dogbo.core.db import after_commit, utcnow
from dogbo.core.errors import conflict, not_found
from dogbo.grids.models import Grid, GridChunk
from dogbo.grids.schemas import GridCreate, GridOut, GridProgress, PoolState
from dogbo.statuses import ChunkStatus, GridStatus

INLINE_CHUNK_ROWS = 500  # chunk rows the creating request inserts itself (a few ms)
ROW_BATCH = 1000  # chunk rows per write transaction when the dispatcher adds or claims them
MAX_FAILURES_SHOWN = 50
RATE_WINDOW = 32  # finished chunks the build rate (and so the ETA) is measured over
OPEN = (ChunkStatus.PENDING, ChunkStatus.RUNNING)  # a chunk still to simulate
SETTLED = (ChunkStatus.DONE, ChunkStatus.CANCELLED)  # a chunk no result changes


def grid_dir(data_dir: Path, grid_id: int) -> Path:
    return data_dir / "grids" / str(grid_id)


def chunk_count(grid: Grid) -> int:
    return -(-grid.size // grid.chunk_size)


def create_grid(session: Session, data_dir: Path, spec: GridCreate, chunk_size: int) -> Grid:
    """The grid row and its first chunk rows; the dispatcher makes the rest after commit (``submit_grid``)."""
    grid = Grid(space=spec.space, size=spec.size, seed=spec.seed, seconds=spec.seconds, profile=spec.profile,
                variant=spec.variant.model_dump(mode="json"), variants=spec.variants, chunk_size=chunk_size,
                status=GridStatus.BUILDING)
    session.add(grid)
    session.flush()
    add_chunk_rows(session, grid, INLINE_CHUNK_ROWS)
    return grid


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


def get_grid(session: Session, grid_id: int) -> Grid:
    grid = session.get(Grid, grid_id)
    if grid is None:
        raise not_found("grid", grid_id)
    return grid


def _status_counts(session: Session, grid_id: int) -> dict[str, tuple[int, int]]:
    rows = session.execute(
        select(GridChunk.status, func.count(), func.sum(GridChunk.stop - GridChunk.start))
        .where(GridChunk.grid_id == grid_id).group_by(GridChunk.status)
    ).all()
    return {status: (n, pts or 0) for status, n, pts in rows}


def progress(session: Session, grid: Grid) -> GridProgress:
    counts = _status_counts(session, grid.id)
    done, pts_done = counts.get(ChunkStatus.DONE, (0, 0))
    rate = build_rate(session, grid.id) if grid.status == GridStatus.BUILDING else None
    left = max(0, grid.size - pts_done)
    return GridProgress(chunks_total=chunk_count(grid), chunks_done=done,
                        chunks_failed=counts.get(ChunkStatus.FAILED, (0, 0))[0],
                        chunks_cancelled=counts.get(ChunkStatus.CANCELLED, (0, 0))[0], points_done=pts_done,
                        fraction=pts_done / grid.size if grid.size else 1.0, points_per_s=rate,
                        eta_s=left / rate if rate else None)


def build_rate(session: Session, grid_id: int) -> float | None:
    """Points simulated per second over the last ``RATE_WINDOW`` chunks to finish: the points of all but the
    first of them over the time from the first to the last (a recent rate: workers join and leave)."""
    rows = session.execute(select(GridChunk.updated_at, GridChunk.stop - GridChunk.start).where(
        GridChunk.grid_id == grid_id, GridChunk.status == ChunkStatus.DONE).order_by(GridChunk.updated_at.desc())
        .limit(RATE_WINDOW)).all()
    if len(rows) < 2:
        return None
    seconds = (rows[0][0] - rows[-1][0]).total_seconds()
    return sum(n for _, n in rows[:-1]) / seconds if seconds > 0 else None


def failures(session: Session, grid: Grid) -> list[str]:
    """Why the build failed: the grid's own reason (a file of it that could not be written), then its chunks'."""
    own = [grid.error] if grid.error else []
    rows = session.execute(select(GridChunk.index, GridChunk.error).where(
        GridChunk.grid_id == grid.id, GridChunk.status == ChunkStatus.FAILED).order_by(GridChunk.index)
        .limit(MAX_FAILURES_SHOWN + 1)).all()
    shown = [f"chunk {index}: {error}" for index, error in rows[:MAX_FAILURES_SHOWN]]
    if len(rows) > MAX_FAILURES_SHOWN:
        more = (session.scalar(select(func.count()).where(GridChunk.grid_id == grid.id,
                                                          GridChunk.status == ChunkStatus.FAILED))
                or 0) - MAX_FAILURES_SHOWN
        shown.append(f"... and {more} more failed chunks")
    return own + shown


def grid_out(session: Session, grid: Grid, pool: PoolState | None = None) -> GridOut:
    """The grid as the API shows it; ``pool`` (the simulation workers' state) only while it builds."""
    return GridOut.model_validate({**{k: getattr(grid, k) for k in GridOut.model_fields if hasattr(grid, k)},
                                   "progress": progress(session, grid), "failures": failures(session, grid),
                                   "pool": pool if grid.status == GridStatus.BUILDING else None})


# -- files (written outside any write transaction) -------------------------------------------------------
def points_path(data_dir: Path, grid_id: int) -> Path:
    return grid_dir(data_dir, grid_id) / "points.npy"


def chunk_path(data_dir: Path, grid_id: int, index: int) -> Path:
    return grid_dir(data_dir, grid_id) / f"chunk_{index:06d}.npz"


def table_path(data_dir: Path, grid_id: int) -> Path:
    return grid_dir(data_dir, grid_id) / "grid.npz"


def ensure_points(data_dir: Path, grid: Grid) -> Path:
    """The grid's Sobol points file, made once: a pure function of (space, size, seed)."""
    path = points_path(data_dir, grid.id)
    if not path.exists():
        with files.written_whole(path) as tmp:
            np.save(tmp, sobol_points(grid.space, grid.size, grid.seed))
    return path


def columns_of(grid: Grid) -> tuple[str, ...]:
    """A grid file's columns: a robust table (``Grid.variants`` > 0) adds its variants' (``ROBUST_COLUMNS``)."""
    return COLUMNS + (ROBUST_COLUMNS if grid.variants else ())


def write_chunk_file(data_dir: Path, grid_id: int, index: int, rows: int, arrays: dict[str, np.ndarray],
                     columns: tuple[str, ...] = COLUMNS) -> Path:
    missing = [c for c in columns if c not in arrays]
    if missing:
        raise ValueError(f"chunk {index} returned no {', '.join(missing)} (a worker older than the server?)")
    if any(len(arrays[c]) != rows for c in columns):
        raise ValueError(f"chunk {index} returned the wrong number of rows")
    path = chunk_path(data_dir, grid_id, index)
    with files.written_whole(path) as tmp:
        np.savez(tmp, **{c: arrays[c] for c in columns})
    return path


def write_table(data_dir: Path, grid: Grid) -> Path:
    """Join the chunk files, in order, into the grid's table: exactly ``size`` rows."""
    parts = []
    columns = columns_of(grid)
    for index in range(chunk_count(grid)):
        with np.load(chunk_path(data_dir, grid.id, index)) as part:
            parts.append({c: part[c] for c in columns})
    table = {c: np.concatenate([p[c] for p in parts]) for c in columns}
    points = np.load(ensure_points(data_dir, grid))
    if any(len(v) != grid.size for v in table.values()) or len(points) != grid.size:
        raise ValueError(f"grid {grid.id} assembled with the wrong number of rows")
    path = table_path(data_dir, grid.id)
    with files.written_whole(path) as tmp:
        np.savez(tmp, points=points, **table)
    return path


# -- results -------------------------------------------------------------------------------------------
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
    counts = _status_counts(session, chunk.grid_id)
    others_open = sum(n for status, (n, _) in counts.items() if status != ChunkStatus.DONE) - 1
    rows = sum(n for n, _ in counts.values())
    return chunk.grid if others_open == 0 and rows == chunk_count(chunk.grid) else None


def _settle(session: Session, data_dir: Path, grid: Grid) -> Grid | None:
    """Once every chunk row exists and none is open: complete if all are done, else failed. Returns the grid
    when it just completed."""
    if grid.status == GridStatus.FAILED and grid.error:  # its files could not be written: it waits for a retry
        return None
    counts = {status: n for status, (n, _) in _status_counts(session, grid.id).items()}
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


# -- what to run -----------------------------------------------------------------------------------------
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


# -- operator actions ------------------------------------------------------------------------------------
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


def remove_files(data_dir: Path, grid_id: int) -> None:
    """Delete a grid's folder (its points, chunk results and any table). Only for a cancelled grid: nothing
    reads one's files again (no study proposes from it, a copy refuses it, it is never built again)."""
    shutil.rmtree(grid_dir(data_dir, grid_id), ignore_errors=True)


def remove_files_after_commit(session: Session, data_dir: Path, grid_id: int) -> None:
    after_commit(session, lambda: remove_files(data_dir, grid_id))


def cancel_grid(session: Session, data_dir: Path, grid: Grid, actor: str) -> Grid:
    """Stop a build for good: the grid and its open chunks become cancelled (idempotent). The dispatcher
    cancels their jobs after commit; a cancelled grid is never resumed, so its files are deleted after commit
    (again on a repeated cancel, and whenever a result that was under way when it was cancelled comes in)."""
    if grid.status == GridStatus.COMPLETE:
        raise conflict(f"grid {grid.id} is complete: there is no build to cancel", status=grid.status)
    remove_files_after_commit(session, data_dir, grid.id)
    if grid.status == GridStatus.CANCELLED:
        return grid
    before = grid.status
    session.execute(update(GridChunk).where(GridChunk.grid_id == grid.id, GridChunk.status.in_(OPEN))
                    .values(status=ChunkStatus.CANCELLED, error=f"cancelled by {actor}")
                    .execution_options(synchronize_session=False))
    grid.status = GridStatus.CANCELLED
    session.flush()
    record(session, actor, "grid", grid.id, "cancel", before={"status": before}, after={"status": GridStatus.CANCELLED})
    return grid


# -- the finished table ----------------------------------------------------------------------------------
@lru_cache(maxsize=8)
def _load_table(path: str) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def load_table(grid: Grid) -> dict[str, np.ndarray]:
    """The complete grid's arrays (points, phi, m1..m4, costs, ...), cached per file."""
    if grid.status == GridStatus.CANCELLED:
        raise conflict(f"grid {grid.id} was cancelled before it was complete, so there is nothing to propose from; "
                       "create a study with a new grid (or an existing complete one)", status=grid.status)
    if grid.status != GridStatus.COMPLETE or not grid.path:
        raise conflict(f"grid {grid.id} is not complete yet (status {grid.status})", status=grid.status)
    return _load_table(str(files.resolve_in(object_session(grid), grid.path)))
