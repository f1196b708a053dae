from __future__ import annotations

from dogbo_sim.fields import SpaceName
from fastapi import APIRouter, Query
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.auth.deps import Operator, Viewer
from dogbo.core.bounds import IdPath
from dogbo.core.errors import invalid
from dogbo.core.writes import transaction
from dogbo.deps import ReadSessionDep, SettingsDep
from dogbo.grids import chunk_jobs, service
from dogbo.grids import chunks as grid_chunks
from dogbo.grids import storage as grid_storage
from dogbo.grids.estimate import GridEstimate, estimate
from dogbo.grids.models import Grid
from dogbo.grids.schemas import DEFAULT_VARIANTS, MAX_GRID_SIZE, MAX_VARIANTS, GridCreate, GridOut, GridPoints
from dogbo.jobs.deps import JobsDep

router = APIRouter(prefix="/grids", tags=["grids"])
MAX_POINTS_PER_REQUEST = 100_000


@router.post("", status_code=201)
@transaction
def create_grid(body: GridCreate, session: Session, settings: SettingsDep, _: Operator, jobs: JobsDep) -> GridOut:
    """Start a build: the answer comes at once, whatever the size (points and jobs are made after commit)."""
    grid = service.create_grid(session, settings.data_dir, body, settings.chunk_size)
    jobs.fill_after_commit(session, chunk_jobs.KIND, grid.id)
    return service.grid_out(session, grid, jobs.pool())


@router.get("")
def list_grids(session: ReadSessionDep, _: Viewer, jobs: JobsDep) -> list[GridOut]:
    pool = jobs.pool()
    return [service.grid_out(session, g, pool) for g in session.scalars(select(Grid).order_by(Grid.id))]


@router.get("/estimate")
def estimate_grid(session: ReadSessionDep, _: Viewer, jobs: JobsDep, space: SpaceName,
                  size: int = Query(ge=1, le=MAX_GRID_SIZE), seconds: float = Query(gt=0, le=60),
                  variants: int = Query(DEFAULT_VARIANTS, ge=0, le=MAX_VARIANTS)) -> GridEstimate:
    """How long a grid of this size would take to build here (the study form shows it)."""
    return estimate(session, space, size, seconds, variants, jobs.pool().workers)


@router.get("/{grid_id}")
def get_grid(grid_id: IdPath, session: ReadSessionDep, _: Viewer, jobs: JobsDep) -> GridOut:
    return service.grid_out(session, service.get_grid(session, grid_id), jobs.pool())


@router.post("/{grid_id}/retry")
@transaction
def retry_grid(grid_id: IdPath, session: Session, _: Operator, jobs: JobsDep) -> GridOut:
    grid = service.get_grid(session, grid_id)
    grid_chunks.retry_failed(session, grid)
    jobs.fill_after_commit(session, chunk_jobs.KIND, grid.id)
    return service.grid_out(session, grid, jobs.pool())


@router.post("/{grid_id}/cancel")
@transaction
def cancel_grid(grid_id: IdPath, session: Session, settings: SettingsDep, who: Operator, jobs: JobsDep) -> GridOut:
    """Stop a build for good: the grid and its open chunks become cancelled and their jobs are dropped from
    the workers; it is never resumed, and its files are deleted. Cancelling a cancelled grid changes nothing;
    a complete one is a 409."""
    grid = service.cancel_grid(session, settings.data_dir, service.get_grid(session, grid_id), who.name)
    jobs.cancel_after_commit(session, chunk_jobs.KIND, grid.id)
    return service.grid_out(session, grid)


@router.get("/{grid_id}/points")
def grid_points(grid_id: IdPath, session: ReadSessionDep, _: Viewer,
                indices: str | None = Query(None, description="comma-separated rows; default: all (sampled)"),
                limit: int = Query(5000, ge=1, le=MAX_POINTS_PER_REQUEST)) -> GridPoints:
    """Parameters, phi and cost of grid rows: the phi for any point, and the cloud for plots."""
    table = grid_storage.load_table(service.get_grid(session, grid_id))
    n = len(table["phi"])
    if indices:
        try:
            rows = [int(v) for v in indices.split(",")]
        except ValueError:
            raise invalid("indices must be comma-separated integers") from None
        bad = [r for r in rows if r < 0 or r >= n]
        if bad:
            raise invalid(f"indices {bad[:5]} are outside the grid's rows 0..{n - 1}")
    else:
        step = max(1, n // limit)
        rows = list(range(0, n, step))[:limit]
    return GridPoints(indices=rows, params=table["points"][rows].tolist(), phi=table["phi"][rows].tolist(),
                      cost=table["cost_sim"][rows].tolist(), fell=[bool(v) for v in table["fell"][rows]])
