"""A grid's files: its Sobol points, each chunk's results and the assembled table, under ``grids/<id>/`` of the data
directory. Every file goes to a temporary name and is moved into place (``core.files.written_whole``), so a crash
leaves either the whole file or none; the finished table is read once per file (``load_table``)."""

from __future__ import annotations

import shutil
from functools import lru_cache
from pathlib import Path

import numpy as np
from dogbo_sim.grid_chunk import COLUMNS, ROBUST_COLUMNS
from dogbo_sim.landscape import sobol_points
from sqlalchemy.orm import Session, object_session

from dogbo.core import files
from dogbo.core.db import after_commit
from dogbo.core.errors import conflict
from dogbo.grids.models import Grid
from dogbo.statuses import GridStatus


def grid_dir(data_dir: Path, grid_id: int) -> Path:
    return data_dir / "grids" / str(grid_id)


def chunk_count(grid: Grid) -> int:
    return -(-grid.size // grid.chunk_size)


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


def remove_files(data_dir: Path, grid_id: int) -> None:
    """Delete a grid's folder (its points, chunk results and any table). Only for a cancelled grid: nothing
    reads one's files again (no study proposes from it, a copy refuses it, it is never built again)."""
    shutil.rmtree(grid_dir(data_dir, grid_id), ignore_errors=True)


def remove_files_after_commit(session: Session, data_dir: Path, grid_id: int) -> None:
    after_commit(session, lambda: remove_files(data_dir, grid_id))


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
