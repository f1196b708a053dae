"""The service's handle on simulation jobs: submission after commit, and what the jobs panel shows."""

from __future__ import annotations

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session

from dogbo.core.db import after_commit
from dogbo.grids.models import GridChunk
from dogbo.grids.schemas import PoolState
from dogbo.jobs.dispatch import Dispatcher
from dogbo.jobs.models import SimJob
from dogbo.jobs.schemas import JobsSummary


class Jobs:
    """Work made in a request starts once the request has committed (and released the write lock)."""

    def __init__(self, dispatcher: Dispatcher) -> None:
        self.dispatcher = dispatcher

    def dispatch_grid_after_commit(self, session: Session, grid_id: int) -> None:
        """Build the grid in the background."""
        after_commit(session, lambda: self.dispatcher.submit_grid(grid_id))

    def cancel_grid_after_commit(self, session: Session, grid_id: int) -> None:
        after_commit(session, lambda: self.dispatcher.cancel_grid(grid_id))

    def enqueue(self, session: Session, kind: str, trial_id: int, spec_json: str) -> SimJob:
        """A SimJob row of a registered ``kind`` for the trial, submitted with ``spec_json`` after commit."""
        job = SimJob(kind=kind, trial_id=trial_id)
        session.add(job)
        session.flush()
        after_commit(session, lambda: self.dispatcher.submit_job(job.id, spec_json))
        return job

    def resume(self) -> int:
        return self.dispatcher.resume()

    def pool(self) -> PoolState:
        return self.dispatcher.pool_state()

    def summary(self, session: Session, study_id: int | None = None, trial_ids: Select | None = None,
                grid_id: int | None = None) -> JobsSummary:
        """The jobs by kind and status: every study's, or one study's (its trials' jobs, its grid's chunks; the
        caller says which rows are the study's). ``in_flight`` and the workers are the shared pool's."""
        chunks = select(GridChunk.status, func.count()).group_by(GridChunk.status)
        if study_id is not None:
            chunks = chunks.where(GridChunk.grid_id == grid_id)

        def by_status(kind: str) -> dict[str, int]:
            q = select(SimJob.status, func.count()).where(SimJob.kind == kind).group_by(SimJob.status)
            if trial_ids is not None:
                q = q.where(SimJob.trial_id.in_(trial_ids))
            return {str(k): n for k, n in session.execute(q).all()}

        panels = {h.panel: by_status(kind) for kind, h in self.dispatcher.handlers.items()}
        return JobsSummary.model_validate({
            "study_id": study_id, "in_flight": self.dispatcher.pending(),
            "grid_chunks": {str(k): n for k, n in session.execute(chunks).all()}, **panels,
            "workers": self.dispatcher.workers(), "pool": self.pool()})
