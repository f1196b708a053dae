"""The service's handle on simulation jobs: dispatch after commit, and what the jobs panel shows."""

from __future__ import annotations

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from dogbo.core.db import after_commit
from dogbo.grids.models import GridChunk
from dogbo.grids.schemas import PoolState
from dogbo.jobs.dispatch import Dispatcher
from dogbo.jobs.models import SimJob
from dogbo.trials.previews import spec_json_for_job


class Jobs:
    def __init__(self, dispatcher: Dispatcher) -> None:
        self.dispatcher = dispatcher

    def dispatch_grid_after_commit(self, session: Session, grid_id: int) -> None:
        """Once the request has committed (and released the write lock), build the grid in the background."""
        after_commit(session, lambda: self.dispatcher.submit_grid(grid_id))

    def cancel_grid_after_commit(self, session: Session, grid_id: int) -> None:
        after_commit(session, lambda: self.dispatcher.cancel_grid(grid_id))

    def submit_job(self, job_id: int, spec_json: str) -> None:
        self.dispatcher.submit_job(job_id, spec_json)

    def resume(self) -> int:
        def spec(job_id: int) -> str:
            with self.dispatcher.db.session(write=False) as s:
                return spec_json_for_job(s, job_id)

        return self.dispatcher.resume(spec)

    def pool(self) -> PoolState:
        return self.dispatcher.pool_state()

    def summary(self, session: Session) -> dict:
        chunks = dict(session.execute(select(GridChunk.status, func.count()).group_by(GridChunk.status)).all())

        def by_status(kind: str) -> dict:
            return dict(session.execute(select(SimJob.status, func.count()).where(SimJob.kind == kind)
                                        .group_by(SimJob.status)).all())

        return {"in_flight": self.dispatcher.pending(), "grid_chunks": chunks, "previews": by_status("preview"),
                "neighbourhood_searches": by_status("neighbourhood"),
                "workers": self.dispatcher.workers(), "pool": self.pool().model_dump()}
