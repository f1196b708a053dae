"""Simulation jobs on Dask: the pool (``jobs.pool``), the submitter (``jobs.submitter``) and the result writer
(``jobs.writer``), and the kinds of job registered with them (``register``, where the app is wired).

The database is the record of what is done. Tasks are submitted from rows; their results come back through the
writer's one thread, which hands each to its kind to store, so after a crash or restart ``resume`` resubmits
exactly the rows that are not done, and a result that arrives twice is written once. After the watchdog restarted
the local pool, each kind resubmits what has no live task.
"""

from __future__ import annotations

import logging
from typing import Any

from dogbo.core.config import Settings
from dogbo.core.db import Database
from dogbo.jobs.kinds import JobKind, WindowedKind
from dogbo.jobs.pool import Pool, connect
from dogbo.jobs.schemas import PoolState
from dogbo.jobs.submitter import Submitter
from dogbo.jobs.writer import ResultWriter

log = logging.getLogger(__name__)

# A Dask future's own states (``distributed.Future.status``), not ours: what the writer thread does with a result.
DASK_CANCELLED, DASK_LOST, DASK_FINISHED = "cancelled", "lost", "finished"


class Dispatcher:
    def __init__(self, settings: Settings, db: Database, client: Any = None) -> None:
        """``client``: a stand-in for the Dask client (tests); by default ``pool.connect``'s, from ``settings``."""
        self.settings, self.db = settings, db
        client, cluster = (client, None) if client is not None else connect(settings)
        self.kinds: dict[str, JobKind] = {}  # by name, in the order registered (the jobs panel's)
        self._resumed = False  # nothing is resubmitted after a pool restart before ``resume`` has run
        self.writer = ResultWriter(db, self._settle)
        self.pool = Pool(settings, client, cluster, on_restart=self._resubmit_lost,
                         on_tick=self.writer.write_unrecorded)
        self.submitter = Submitter(client, lambda: self.pool.size, settings.task_retries, self.writer.put)
        self.pool.start()

    def register(self, kind: JobKind) -> None:
        """A kind of job, before ``resume``."""
        self.kinds[kind.name] = kind

    def fill(self, kind: str, group: int) -> None:
        """Submit a windowed kind's group in the background (a grid's chunks). Safe to call again."""
        windowed = self.kinds[kind]
        assert isinstance(windowed, WindowedKind)
        self.submitter.request_fill(windowed, group)

    def cancel(self, kind: str, group: int) -> int:
        """Cancel a group's tasks in flight (after its rows were marked cancelled); returns how many."""
        return self.submitter.cancel_group(kind, group)

    def resume(self) -> int:
        """Resubmit every task the database says is not done; returns how many."""
        self._resumed = True
        return sum(kind.resume() for kind in self.kinds.values())

    def _resubmit_lost(self) -> None:
        """After the local pool was restarted: what has no live task. A windowed kind's fill claims only what is open
        and not in flight, so it is safe before ``resume``; the others wait for it (it submits them all)."""
        for kind in self.kinds.values():
            if self._resumed or isinstance(kind, WindowedKind):
                kind.resubmit_lost()

    def _settle(self, kind_name: str, row: int, future: Any) -> None:
        """In the writer's thread: a done task's result to its kind; then its group's next tasks."""
        kind = self.kinds[kind_name]
        top_up = self.submitter.forget(kind_name, row, future)
        if future.status == DASK_CANCELLED:
            return
        if future.status == DASK_LOST:  # it finished, but its result died with its worker before it was fetched
            log.warning("%s %s: its result was lost with its worker; running it again", kind_name, row)
            kind.run_again(row)  # the database still has it open: not a failure, and it takes none of its retries
            return
        try:
            error = None if future.status == DASK_FINISHED else repr(future.exception())
            kind.store(row, future.result() if error is None else None, error)
        except Exception:  # a bad result must not stop the writer
            log.exception("storing the result of %s %s failed", kind_name, row)
        if top_up is not None:  # after storing, so the next fill sees this task done
            self.fill(kind_name, top_up)

    def pending(self) -> int:
        return self.submitter.pending()

    def workers(self) -> list[dict[str, Any]]:
        return self.pool.workers()

    def pool_state(self) -> PoolState:
        return self.pool.state()

    def close(self) -> None:
        self.pool.stop_watching()
        self.submitter.close()
        self.writer.close()
        self.pool.close()
