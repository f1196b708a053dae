"""``SimJob`` rows as a job kind: one task per row, run by its ``JobHandler`` (previews, neighbourhood searches)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from dogbo.core.db import utcnow
from dogbo.jobs.handlers import JobHandler
from dogbo.jobs.kinds import Scope, Task
from dogbo.jobs.models import SimJob
from dogbo.statuses import JobStatus

if TYPE_CHECKING:
    from dogbo.jobs.dispatch import Dispatcher


class SimJobs:
    """The rows of ``SimJob.kind == name``."""

    def __init__(self, name: str, handler: JobHandler, dispatcher: Dispatcher) -> None:
        self.name, self.handler, self.panel = name, handler, handler.panel
        self._dispatcher = dispatcher

    def submit(self, job_id: int, spec_json: str) -> None:
        """Submit a row with its spec JSON (one attempt more)."""
        d = self._dispatcher
        with d.db.session() as s:
            job = s.get(SimJob, job_id)
            if job is None or job.status == JobStatus.DONE:
                return
            job.attempts += 1
            key = f"{self.name}-job{job_id}-try{job.attempts}"
        d.submitter.submit(self.name, [Task(job_id, key, self.handler.run, (spec_json,))])

    def _spec_json(self, job_id: int) -> str:
        with self._dispatcher.db.session(write=False) as s:
            return self.handler.spec(s, s.get(SimJob, job_id))

    def _pending(self) -> list[int]:
        with self._dispatcher.db.session(write=False) as s:
            return list(s.scalars(select(SimJob.id).where(SimJob.kind == self.name,
                                                          SimJob.status == JobStatus.PENDING)))

    def resume(self) -> int:
        job_ids = self._pending()
        for job_id in job_ids:
            self.submit(job_id, self._spec_json(job_id))
        return len(job_ids)

    def resubmit_lost(self) -> None:
        for job_id in self._pending():
            if not self._dispatcher.submitter.is_live(self.name, job_id):
                self.submit(job_id, self._spec_json(job_id))

    def run_again(self, job_id: int) -> None:
        self.submit(job_id, self._spec_json(job_id))

    def store(self, job_id: int, value: Any, error: str | None) -> None:
        """One short transaction: the handler stores the result (or leaves the failure on its rows) and the job
        is marked done (or failed); then the handler's ``after``. On a full disk it waits, in memory, until there
        is room (``ResultWriter.write``)."""
        d, handler = self._dispatcher, self.handler
        with d.db.session(write=False) as s:
            if s.get(SimJob, job_id) is None:
                return

        def unit(s: Session) -> None:
            job = s.get(SimJob, job_id)
            if job is None or job.status == JobStatus.DONE:
                return
            if error is None:
                handler.store(s, d.settings.data_dir, job, value)
                job.status, job.finished_at = JobStatus.DONE, utcnow()
            else:
                job.status, job.error, job.finished_at = JobStatus.FAILED, error, utcnow()
                handler.failed(s, job, error)

        after = handler.after
        d.writer.write(unit, f"the result of {handler.panel} job {job_id}",
                       then=(lambda: after(job_id)) if after is not None else None)

    def counts(self, session: Session, scope: Scope) -> dict[str, int]:
        q = select(SimJob.status, func.count()).where(SimJob.kind == self.name).group_by(SimJob.status)
        if scope.trial_ids is not None:
            q = q.where(SimJob.trial_id.in_(scope.trial_ids))
        return {str(k): n for k, n in session.execute(q).all()}
