from __future__ import annotations

from fastapi import APIRouter, Request

from dogbo.auth.deps import Viewer
from dogbo.deps import SessionDep

router = APIRouter(tags=["jobs"])


@router.get("/jobs")
def jobs(request: Request, session: SessionDep, _: Viewer) -> dict:
    """Workers and simulation jobs: what the jobs panel shows."""
    return request.app.state.jobs.summary(session)
