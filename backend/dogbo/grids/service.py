"""Grid builds as the API offers them: create one (its first chunk rows in the request), read it with its progress,
time left and failures, cancel it. The build itself is ``grids.chunks`` (its rows) and ``grids.storage`` (its
files), driven by the dispatcher.
"""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.core.errors import conflict, not_found
from dogbo.grids.chunks import INLINE_CHUNK_ROWS, OPEN, add_chunk_rows, status_counts
from dogbo.grids.models import Grid, GridChunk
from dogbo.grids.schemas import GridCreate, GridOut, GridProgress
from dogbo.grids.storage import chunk_count, remove_files_after_commit
from dogbo.jobs.schemas import PoolState
from dogbo.statuses import ChunkStatus, GridStatus

MAX_FAILURES_SHOWN = 50
RATE_WINDOW = 32  # finished chunks the build rate (and so the ETA) is measured over


def create_grid(session: Session, data_dir: Path, spec: GridCreate, chunk_size: int) -> Grid:
    """The grid row and its first chunk rows; the dispatcher makes the rest after commit (``grids.chunk_jobs``)."""
    grid = Grid(space=spec.space, size=spec.size, seed=spec.seed, seconds=spec.seconds, profile=spec.profile,
                variant=spec.variant.model_dump(mode="json"), variants=spec.variants, chunk_size=chunk_size,
                status=GridStatus.BUILDING)
    session.add(grid)
    session.flush()
    add_chunk_rows(session, grid, INLINE_CHUNK_ROWS)
    return grid


def get_grid(session: Session, grid_id: int) -> Grid:
    grid = session.get(Grid, grid_id)
    if grid is None:
        raise not_found("grid", grid_id)
    return grid


def progress(session: Session, grid: Grid) -> GridProgress:
    counts = status_counts(session, grid.id)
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
