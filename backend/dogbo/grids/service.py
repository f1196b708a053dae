"""Grid builds: Sobol points -> chunk rows -> simulation jobs; results land in files as they arrive."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from dogbo_sim.grid_chunk import COLUMNS
from dogbo_sim.landscape import sobol_points
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from dogbo.core.db import utcnow
from dogbo.core.errors import conflict, not_found
from dogbo.grids.models import Grid, GridChunk
from dogbo.grids.schemas import GridCreate, GridOut, GridProgress


def grid_dir(data_dir: Path, grid_id: int) -> Path:
    return data_dir / "grids" / str(grid_id)


def create_grid(session: Session, data_dir: Path, spec: GridCreate, chunk_size: int) -> Grid:
    grid = Grid(space=spec.space, size=spec.size, seed=spec.seed, seconds=spec.seconds, profile=spec.profile,
                variant=spec.variant.model_dump(mode="json"), chunk_size=chunk_size, status="building")
    session.add(grid)
    session.flush()
    folder = grid_dir(data_dir, grid.id)
    folder.mkdir(parents=True, exist_ok=True)
    np.save(folder / "points.npy", sobol_points(spec.space, spec.size, spec.seed))
    for index, start in enumerate(range(0, spec.size, chunk_size)):
        session.add(GridChunk(grid_id=grid.id, index=index, start=start, stop=min(start + chunk_size, spec.size)))
    session.flush()
    return grid


def get_grid(session: Session, grid_id: int) -> Grid:
    grid = session.get(Grid, grid_id)
    if grid is None:
        raise not_found("grid", grid_id)
    return grid


def progress(session: Session, grid: Grid) -> GridProgress:
    rows = session.execute(
        select(GridChunk.status, func.count(), func.sum(GridChunk.stop - GridChunk.start))
        .where(GridChunk.grid_id == grid.id).group_by(GridChunk.status)
    ).all()
    counts = {status: (n, pts or 0) for status, n, pts in rows}
    total = sum(n for n, _ in counts.values())
    done, pts_done = counts.get("done", (0, 0))
    return GridProgress(chunks_total=total, chunks_done=done, chunks_failed=counts.get("failed", (0, 0))[0],
                        points_done=pts_done, fraction=pts_done / grid.size if grid.size else 1.0)


def grid_out(session: Session, grid: Grid) -> GridOut:
    failures = [f"chunk {c.index}: {c.error}" for c in grid.chunks if c.status == "failed"]
    return GridOut.model_validate({**{k: getattr(grid, k) for k in GridOut.model_fields if hasattr(grid, k)},
                                   "progress": progress(session, grid), "failures": failures})


def chunk_points(data_dir: Path, chunk: GridChunk) -> np.ndarray:
    return np.load(grid_dir(data_dir, chunk.grid_id) / "points.npy")[chunk.start:chunk.stop]


def store_chunk_result(session: Session, data_dir: Path, chunk_id: int, arrays: dict[str, np.ndarray]) -> Grid | None:
    """Write a finished chunk's arrays and mark it done (idempotent: a chunk done twice is written once).
    Returns the grid when this chunk completed it."""
    chunk = session.get(GridChunk, chunk_id)
    if chunk is None or chunk.status == "done":
        return None
    n = chunk.stop - chunk.start
    if any(len(arrays[c]) != n for c in COLUMNS):
        raise ValueError(f"chunk {chunk.index} returned the wrong number of rows")
    path = grid_dir(data_dir, chunk.grid_id) / f"chunk_{chunk.index:06d}.npz"
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **{c: arrays[c] for c in COLUMNS})
    tmp.replace(path)
    chunk.status, chunk.path, chunk.error = "done", str(path), None
    session.flush()
    return _settle(session, data_dir, chunk.grid)


def mark_chunk_failed(session: Session, data_dir: Path, chunk_id: int, reason: str) -> None:
    chunk = session.get(GridChunk, chunk_id)
    if chunk is None or chunk.status == "done":
        return
    chunk.status, chunk.error = "failed", reason
    session.flush()
    _settle(session, data_dir, chunk.grid)


def _settle(session: Session, data_dir: Path, grid: Grid) -> Grid | None:
    """Once no chunk is open: complete (assembled) if all are done, else failed. Returns the grid when it
    just completed."""
    counts = dict(session.execute(select(GridChunk.status, func.count()).where(GridChunk.grid_id == grid.id)
                                  .group_by(GridChunk.status)).all())
    if counts.get("pending", 0) or counts.get("running", 0):
        return None
    if counts.get("failed", 0):
        grid.status = "failed"
        return None
    assemble(data_dir, grid)
    return grid


def assemble(data_dir: Path, grid: Grid) -> None:
    """Join the chunk files, in order, into the grid's table: exactly ``size`` rows."""
    folder = grid_dir(data_dir, grid.id)
    parts = [np.load(c.path) for c in sorted(grid.chunks, key=lambda c: c.index)]
    table = {c: np.concatenate([p[c] for p in parts]) for c in COLUMNS}
    points = np.load(folder / "points.npy")
    if any(len(v) != grid.size for v in table.values()) or len(points) != grid.size:
        raise ValueError(f"grid {grid.id} assembled with the wrong number of rows")
    path = folder / "grid.npz"
    tmp = folder / "grid.tmp.npz"
    np.savez(tmp, points=points, **table)
    tmp.replace(path)
    grid.path, grid.status, grid.completed_at = str(path), "complete", utcnow()


def chunks_to_run(session: Session, grid_id: int | None = None) -> list[GridChunk]:
    q = select(GridChunk).join(Grid).where(Grid.status == "building", GridChunk.status.in_(("pending", "running")))
    if grid_id is not None:
        q = q.where(GridChunk.grid_id == grid_id)
    return list(session.scalars(q.order_by(GridChunk.grid_id, GridChunk.index)))


def retry_failed(session: Session, grid: Grid) -> list[GridChunk]:
    failed = [c for c in grid.chunks if c.status == "failed"]
    if not failed:
        raise conflict(f"grid {grid.id} has no failed chunks to retry (status {grid.status})", status=grid.status)
    for c in failed:
        c.status, c.error = "pending", None
    grid.status = "building"
    session.flush()
    return failed


@lru_cache(maxsize=8)
def _load_table(path: str) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def load_table(grid: Grid) -> dict[str, np.ndarray]:
    """The complete grid's arrays (points, phi, m1..m4, costs, ...), cached per file."""
    if grid.status != "complete" or not grid.path:
        raise conflict(f"grid {grid.id} is not complete yet (status {grid.status})", status=grid.status)
    return _load_table(grid.path)
