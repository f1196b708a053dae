"""The dispatcher puts the pool, the submitter and the writer together: which kinds a pool restart resubmits, and
a done task settled by its kind (against a stand-in client)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from dogbo.core.config import Settings
from dogbo.core.db import Database
from dogbo.jobs.dispatch import Dispatcher
from dogbo.jobs.kinds import Scope
from sqlalchemy.orm import Session

from tests.backend.jobs.fakes import FakeClient, FakeFuture


class Kind:
    """A kind that records what the dispatcher asks of it."""

    def __init__(self, name: str) -> None:
        self.name, self.panel = name, name
        self.calls: list[tuple[str, Any]] = []

    def store(self, ident: int, value: Any, error: str | None) -> None:
        self.calls.append(("store", (ident, value, error)))

    def run_again(self, ident: int) -> None:
        self.calls.append(("run_again", ident))

    def resume(self) -> int:
        self.calls.append(("resume", None))
        return 2

    def resubmit_lost(self) -> None:
        self.calls.append(("resubmit_lost", None))

    def counts(self, session: Session, scope: Scope) -> dict[str, int]:
        return {}


class Windowed(Kind):
    def fill(self, group: int) -> None:
        self.calls.append(("fill", group))


def _dispatcher(tmp_path: Path) -> Dispatcher:
    return Dispatcher(Settings(data_dir=tmp_path, n_workers=2), Database(f"sqlite:///{tmp_path / 'db.sqlite'}"),
                      client=FakeClient())


def test_a_pool_restart_before_resume_refills_only_the_windowed_kinds(tmp_path: Path) -> None:
    d = _dispatcher(tmp_path)
    try:
        chunks, previews = Windowed("chunk"), Kind("preview")
        d.register(chunks)
        d.register(previews)
        d._resubmit_lost()  # what the watchdog runs after restarting the local pool
        assert chunks.calls == [("resubmit_lost", None)] and previews.calls == []
        assert d.resume() == 4
        d._resubmit_lost()
        assert previews.calls == [("resume", None), ("resubmit_lost", None)]
    finally:
        d.close()


def test_a_done_task_is_stored_by_its_kind_and_a_lost_one_run_again(tmp_path: Path) -> None:
    d = _dispatcher(tmp_path)
    try:
        previews = Kind("preview")
        d.register(previews)
        done, lost, failed = FakeFuture("a"), FakeFuture("b"), FakeFuture("c")
        done.status, lost.status, failed.status = "finished", "lost", "error"
        done.result = lambda: "{}"  # type: ignore[attr-defined]
        failed.exception = lambda: ValueError("no such profile")  # type: ignore[attr-defined]
        for row, future in ((1, done), (2, lost), (3, failed)):
            d._settle("preview", row, future)
        assert previews.calls == [("store", (1, "{}", None)), ("run_again", 2),
                                  ("store", (3, None, "ValueError('no such profile')"))]
    finally:
        d.close()
