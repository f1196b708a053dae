"""The result writer: every finished task comes back through one thread, which hands it to its kind to store, and
the short write transactions of those outcomes (``write``), kept and written again while the disk is full.

The database is the record of what is done: after a crash or restart the kinds resubmit exactly the rows that
are not done, and a result that arrives twice is written once (the kinds' stores check their rows).
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.core.db import Database

log = logging.getLogger(__name__)

Unit = Callable[[Session], None]
Then = Callable[[], None] | None
Settle = Callable[[str, int, Any], None]  # (kind, row, future): what the writer thread does with a done task


class ResultWriter:
    def __init__(self, db: Database, settle: Settle) -> None:
        self.db, self._settle = db, settle
        self._lock = threading.Lock()
        # Outcomes a full disk kept from the database: written again each watchdog round until they are.
        self._unrecorded: list[tuple[Unit, str, Then]] = []
        self._results: queue.Queue[tuple[str, int, Any] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._drain, name="dogbo-results", daemon=True)
        self._thread.start()

    def put(self, kind: str, row: int, future: Any) -> None:
        """A done task, from its future's callback (any thread)."""
        self._results.put((kind, row, future))

    def _drain(self) -> None:
        while True:
            item = self._results.get()
            if item is None:
                return
            try:
                self._settle(*item)
            except Exception:  # a bad result must not stop the writer
                log.exception("storing the result of %s %s failed", item[0], item[1])

    def write(self, unit: Unit, what: str, then: Then = None) -> None:
        """One short write transaction of a job's outcome, then ``then``. On a full disk (the database cannot
        grow) it is kept and written again each watchdog round until it is: once space is freed, what happened
        shows; were the server stopped first, the database still has the work open and the kinds resume it."""
        try:
            with self.db.session() as s:
                unit(s)
        except Exception as exc:
            if not files.is_disk_full(exc):
                raise
            log.error("%s could not be recorded (the disk of the data directory is full); trying again", what)
            with self._lock:
                self._unrecorded.append((unit, what, then))
            return
        if then is not None:
            then()

    def unrecorded(self) -> int:
        """Outcomes waiting for room on the disk."""
        with self._lock:
            return len(self._unrecorded)

    def write_unrecorded(self) -> None:
        """Write the outcomes a full disk kept back, in their order; those that still do not fit wait again,
        before any that came since."""
        with self._lock:
            waiting, self._unrecorded = self._unrecorded, []
        for i, (unit, what, then) in enumerate(waiting):
            try:
                with self.db.session() as s:
                    unit(s)
            except Exception as exc:
                if not files.is_disk_full(exc):
                    log.exception("%s could not be recorded", what)
                    continue
                with self._lock:
                    self._unrecorded[:0] = waiting[i:]
                return
            log.warning("%s recorded once the disk had room again", what)
            if then is not None:
                try:
                    then()
                except Exception:  # what follows a recorded outcome must not lose the outcomes after it
                    log.exception("after %s", what)

    def close(self) -> None:
        self._results.put(None)
        self._thread.join(timeout=5)
