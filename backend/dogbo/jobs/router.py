from __future__ import annotations

from fastapi import APIRouter

from dogbo.auth.deps import Viewer
from dogbo.deps import ReadSessionDep
from dogbo.jobs.deps import JobsDep
from dogbo.jobs.schemas import JobsSummary

router = APIRouter(tags=["jobs"])


@router.get("/jobs")
def jobs(session: ReadSessionDep, _: Viewer, sim_jobs: JobsDep) -> JobsSummary:
    """Workers and every study's simulation jobs (a study page shows its own: GET /studies/{id}/jobs)."""
    return sim_jobs.summary(session)
