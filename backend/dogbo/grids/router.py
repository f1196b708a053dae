from __future__ import annotations

from fastapi import APIRouter, Query, Request

from dogbo.core.errors import invalid
from dogbo.deps import Operator, SessionDep, SettingsDep, Viewer
from dogbo.grids import service
from dogbo.grids.models import Grid
from dogbo.grids.schemas import GridCreate, GridOut, GridPoints

router = APIRouter(prefix="/grids", tags=["grids"])
MAX_POINTS_PER_REQUEST = 100_000


@router.post("", status_code=201)
def create_grid(body: GridCreate, session: SessionDep, settings: SettingsDep, _: Operator, request: Request) -> GridOut:
    grid = service.create_grid(session, settings.data_dir, body, settings.chunk_size)
    request.app.state.jobs.dispatch_grid_after_commit(session, grid.id)
    return service.grid_out(session, grid)


@router.get("")
def list_grids(session: SessionDep, _: Viewer) -> list[GridOut]:
    from sqlalchemy import select

    return [service.grid_out(session, g) for g in session.scalars(select(Grid).order_by(Grid.id))]


@router.get("/{grid_id}")
def get_grid(grid_id: int, session: SessionDep, _: Viewer) -> GridOut:
    return service.grid_out(session, service.get_grid(session, grid_id))


@router.post("/{grid_id}/retry")
def retry_grid(grid_id: int, session: SessionDep, _: Operator, request: Request) -> GridOut:
    grid = service.get_grid(session, grid_id)
    service.retry_failed(session, grid)
    request.app.state.jobs.dispatch_grid_after_commit(session, grid.id)
    return service.grid_out(session, grid)


@router.get("/{grid_id}/points")
def grid_points(grid_id: int, session: SessionDep, _: Viewer,
                indices: str | None = Query(None, description="comma-separated rows; default: all (sampled)"),
                limit: int = Query(5000, ge=1, le=MAX_POINTS_PER_REQUEST)) -> GridPoints:
    """Parameters, phi and cost of grid rows: the phi for any point, and the cloud for plots."""
    table = service.load_table(service.get_grid(session, grid_id))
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
