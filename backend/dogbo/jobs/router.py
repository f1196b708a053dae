from __future__ import annotations

from fastapi import APIRouter

from dogbo.auth.deps import Viewer
from dogbo.deps import ReadSessionDep
from dogbo.jobs.deps import JobsDep

router = APIRouter(tags=["jobs"])


@router.get("/jobs")
def jobs(session: ReadSessionDep, _: Viewer, sim_jobs: JobsDep) -> dict:
    """Workers and simulation jobs: what the jobs panel shows."""
    return sim_jobs.summary(session)
