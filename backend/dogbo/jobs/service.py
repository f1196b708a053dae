"""The service's handle on simulation jobs: submission after commit, and what the jobs panel shows."""

from __future__ import annotations

from sqlalchemy import Select
from sqlalchemy.orm import Session

from dogbo.core.db import after_commit
from dogbo.jobs.dispatch import Dispatcher
from dogbo.jobs.kinds import Scope
from dogbo.jobs.models import SimJob
from dogbo.jobs.schemas import JobsSummary, PoolState
from dogbo.jobs.sim_jobs import SimJobs


class Jobs:
    """Work made in a request starts once the request has committed (and released the write lock)."""

    def __init__(self, dispatcher: Dispatcher) -> None:
        self.dispatcher = dispatcher

    def fill_after_commit(self, session: Session, kind: str, group: int) -> None:
        """Submit a windowed kind's group (a grid's chunks) in the background."""
        after_commit(session, lambda: self.dispatcher.fill(kind, group))

    def cancel_after_commit(self, session: Session, kind: str, group: int) -> None:
        after_commit(session, lambda: self.dispatcher.cancel(kind, group))

    def enqueue(self, session: Session, kind: str, trial_id: int, spec_json: str) -> SimJob:
        """A SimJob row of a registered ``kind`` for the trial, submitted with ``spec_json`` after commit."""
        sim_jobs = self.dispatcher.kinds[kind]
        assert isinstance(sim_jobs, SimJobs)
        job = SimJob(kind=kind, trial_id=trial_id)
        session.add(job)
        session.flush()
        after_commit(session, lambda: sim_jobs.submit(job.id, spec_json))
        return job

    def resume(self) -> int:
        return self.dispatcher.resume()

    def pool(self) -> PoolState:
        return self.dispatcher.pool_state()

    def summary(self, session: Session, study_id: int | None = None, trial_ids: Select | None = None,
                grid_id: int | None = None) -> JobsSummary:
        """The jobs by kind and status: every study's, or one study's (its trials' jobs, its grid's chunks; the
        caller says which rows are the study's). ``in_flight`` and the workers are the shared pool's."""
        scope = Scope(study_id, trial_ids, grid_id)
        panels = {k.panel: k.counts(session, scope) for k in self.dispatcher.kinds.values()}
        return JobsSummary.model_validate({"study_id": study_id, "in_flight": self.dispatcher.pending(), **panels,
                                           "workers": self.dispatcher.workers(), "pool": self.pool()})
