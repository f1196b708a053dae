"""The result writer: outcomes a full disk kept back are written, in their order, once there is room; every done
task reaches ``settle`` through one thread, whatever one of them raised."""

from __future__ import annotations

import contextlib
import sqlite3
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from dogbo.core.db import Database, upgrade
from dogbo.jobs.writer import ResultWriter
from sqlalchemy import text
from sqlalchemy.exc import OperationalError


@pytest.fixture
def db(tmp_path: Path) -> Iterator[Database]:
    url = f"sqlite:///{tmp_path / 'dogbo.sqlite'}"
    upgrade(url)
    database = Database(url)
    with database.session() as s:
        s.execute(text("CREATE TABLE outcomes (what TEXT)"))
    yield database
    database.dispose()


def _outcomes(db: Database) -> list[str]:
    with db.session(write=False) as s:
        return [r[0] for r in s.execute(text("SELECT what FROM outcomes ORDER BY rowid"))]


def _record(what: str):  # type: ignore[no-untyped-def]
    return lambda s: s.execute(text("INSERT INTO outcomes VALUES (:w)"), {"w": what})


def test_outcomes_a_full_disk_kept_back_are_written_in_order_once_there_is_room(db, monkeypatch) -> None:
    writer = ResultWriter(db, settle=lambda *_: None)
    real_session, full, then = db.session, [True], []

    @contextlib.contextmanager
    def session(write: bool = True) -> Iterator:
        if write and full[0]:
            raise OperationalError("COMMIT", {}, sqlite3.OperationalError("database or disk is full"))
        with real_session(write) as s:
            yield s

    monkeypatch.setattr(db, "session", session)
    try:
        def after(what: str) -> None:
            then.append(what)
            if what == "chunk 1":  # a follow-up that fails loses none of the outcomes after it
                raise RuntimeError("the study's next proposal failed")

        for what in ("chunk 1", "chunk 2", "preview 3"):
            writer.write(_record(what), what, then=lambda w=what: after(w))
        assert writer.unrecorded() == 3 and then == [] and _outcomes(db) == []
        writer.write_unrecorded()  # still full: all three wait
        assert writer.unrecorded() == 3
        full[0] = False
        writer.write(_record("chunk 4"), "chunk 4")  # room again: a new outcome is written at once
        writer.write_unrecorded()
        assert writer.unrecorded() == 0
        assert _outcomes(db) == ["chunk 4", "chunk 1", "chunk 2", "preview 3"] and then == ["chunk 1", "chunk 2",
                                                                                             "preview 3"]
        with pytest.raises(ValueError):  # any other error is the caller's, not kept
            writer.write(lambda s: (_ for _ in ()).throw(ValueError("a bad result")), "chunk 5")
        assert writer.unrecorded() == 0
    finally:
        writer.close()


def test_every_done_task_is_settled_in_one_thread_even_after_one_raised(db) -> None:
    settled, threads, last = [], set(), threading.Event()

    def settle(kind: str, row: int, future: object) -> None:
        threads.add(threading.current_thread().name)
        settled.append((kind, row))
        if row == 2:
            raise RuntimeError("a result that cannot be stored")
        if row == 3:
            last.set()

    writer = ResultWriter(db, settle)
    try:
        for row in (1, 2, 3):
            writer.put("chunk", row, None)
        assert last.wait(5)
    finally:
        writer.close()
    assert settled == [("chunk", 1), ("chunk", 2), ("chunk", 3)] and threads == {"dogbo-results"}
