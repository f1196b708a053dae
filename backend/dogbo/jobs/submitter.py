"""Submission: tasks of any kind to the pool, in batches, and the live futures by kind and row.

A kind whose work comes in groups (a grid's chunks) keeps at most a window of tasks in flight per group, so a
huge grid is not thousands of Dask tasks nor one long submission; the rest wait as rows. Its groups are filled in
one background thread (``request_fill``, deduplicated), which the kind's ``fill`` drives through ``room`` and
``submit``; a group is asked for more once half its window has come back (``forget``).
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from dogbo.jobs.kinds import Task, WindowedKind

log = logging.getLogger(__name__)

MIN_WINDOW = 32

Done = Callable[[str, int, Any], None]  # (kind, row, future): a task finished, failed, was lost or cancelled


class Submitter:
    """``client`` takes ``submit``/``map`` as a Dask client does; ``pool_size`` says how many workers there are
    now (the window); ``done`` gets every future once it is done."""

    def __init__(self, client: Any, pool_size: Callable[[], int], retries: int, done: Done) -> None:
        self.client, self._pool_size, self._retries, self._done = client, pool_size, retries, done
        self._lock = threading.Lock()
        self._live: dict[tuple[str, int], Any] = {}  # (kind, row) -> its live future
        self._group_of: dict[tuple[str, int], int] = {}  # (kind, row) -> its group, for a windowed kind's task
        self._cancelled: set[tuple[str, int]] = set()  # (kind, group) cancelled while this process runs
        self._queued: set[tuple[str, int]] = set()  # (kind, group) waiting for the fill thread
        self._fills: queue.Queue[tuple[WindowedKind, int] | None] = queue.Queue()
        self._thread = threading.Thread(target=self._fill_groups, name="dogbo-fill", daemon=True)
        self._thread.start()

    def window(self) -> int:
        """A group's tasks in flight at once: enough to keep every worker busy."""
        return max(MIN_WINDOW, 4 * self._pool_size())

    def in_flight(self, kind: str, group: int) -> set[int]:
        with self._lock:
            return {row for (k, row), g in self._group_of.items() if k == kind and g == group}

    def room(self, kind: str, group: int) -> tuple[int, set[int]]:
        """How many more of the group's tasks may start now, and the rows in flight (not to be claimed again)."""
        live = self.in_flight(kind, group)
        return self.window() - len(live), live

    def is_live(self, kind: str, row: int) -> bool:
        with self._lock:
            return (kind, row) in self._live

    def pending(self) -> int:
        with self._lock:
            return len(self._live)

    def submit(self, kind: str, tasks: list[Task], group: int | None = None) -> None:
        """One message to the scheduler per batch (all of one function); each task's future is tracked."""
        if not tasks:
            return
        keys = [t.key for t in tasks]
        if len(tasks) == 1:
            futures = [self.client.submit(tasks[0].fn, *tasks[0].args, key=keys[0], retries=self._retries,
                                          pure=False)]
        else:
            futures = self.client.map(tasks[0].fn, *zip(*(t.args for t in tasks), strict=True), key=keys,
                                      retries=self._retries, pure=False)
        for task, future in zip(tasks, futures, strict=True):
            self._track(kind, task.ident, future, group)

    def _track(self, kind: str, row: int, future: Any, group: int | None) -> None:
        with self._lock:
            doomed = group is not None and (kind, group) in self._cancelled
            if not doomed:
                self._live[(kind, row)] = future
                if group is not None:
                    self._group_of[(kind, row)] = group
        if doomed:  # the group was cancelled while this batch was being submitted
            future.cancel()
            return
        future.add_done_callback(lambda f: self._done(kind, row, f))

    def forget(self, kind: str, row: int, future: Any) -> int | None:
        """Drop a done future (a stale one, of an earlier try, changes nothing). Returns its group when the
        group's window is half empty and it was not cancelled: it is ready for more."""
        with self._lock:
            if getattr(self._live.get((kind, row)), "key", None) != future.key:
                return None
            del self._live[(kind, row)]
            group = self._group_of.pop((kind, row), None)
            if group is None or (kind, group) in self._cancelled:
                return None
            left = sum(1 for (k, _), g in self._group_of.items() if k == kind and g == group)
        return group if left <= self.window() // 2 else None

    def cancel_group(self, kind: str, group: int) -> int:
        """Cancel a group's tasks (after its rows were marked cancelled): the scheduler drops them, so the workers
        take the next work; later submissions of the group are cancelled as they are made. Returns how many were in
        flight."""
        with self._lock:
            self._cancelled.add((kind, group))
            doomed = [self._live[key] for key, g in self._group_of.items() if key[0] == kind and g == group]
        if doomed:
            self.client.cancel(doomed)
        return len(doomed)

    def request_fill(self, kind: WindowedKind, group: int) -> None:
        """Fill the group in the background (``kind.fill``). Safe to call again: a request already waiting is not
        queued twice."""
        with self._lock:
            if (kind.name, group) in self._queued:
                return
            self._queued.add((kind.name, group))
        self._fills.put((kind, group))

    def _fill_groups(self) -> None:
        while True:
            item = self._fills.get()
            if item is None:
                return
            kind, group = item
            with self._lock:
                self._queued.discard((kind.name, group))
            try:
                kind.fill(group)
            except Exception:  # one bad group must not stop the others
                log.exception("submitting %s group %s failed", kind.name, group)

    def close(self) -> None:
        self._fills.put(None)
        self._thread.join(timeout=5)
