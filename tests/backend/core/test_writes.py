"""The write queue (dogbo.core.writes.WriteQueue) on a real SQLite file: request units run on the event loop in the
order they came; one that finds a background thread's write waits for it without blocking the loop; one that
meets another process's lock waits on the writer thread; past the bound, 503 with Retry-After."""

from __future__ import annotations

import asyncio
import sqlite3
import threading
import time

import pytest
from dogbo.core.db import Database
from dogbo.core.errors import ServiceError
from dogbo.core.writes import WriteQueue
from sqlalchemy import text


@pytest.fixture()
def db(tmp_path):
    database = Database(f"sqlite:///{tmp_path / 'q.sqlite'}")
    with database.session() as s:
        s.execute(text("CREATE TABLE log (n INTEGER, thread TEXT)"))
    yield database
    database.dispose()


def _append(n: int):
    def unit(session) -> str:
        session.execute(text("INSERT INTO log VALUES (:n, :t)"), {"n": n, "t": threading.current_thread().name})
        return threading.current_thread().name
    return unit


def _rows(db: Database) -> list[tuple[int, str]]:
    with db.session(write=False) as s:
        return [tuple(r) for r in s.execute(text("SELECT n, thread FROM log ORDER BY rowid"))]


async def _ticks_while(work) -> tuple[object, int]:  # type: ignore[no-untyped-def]
    """Run ``work`` while a coroutine ticks every ms: how often the loop was free meanwhile."""
    ticks = 0
    done = asyncio.Event()

    async def tick() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            await asyncio.sleep(0.001)

    ticker = asyncio.create_task(tick())
    try:
        return await work, ticks
    finally:
        done.set()
        await ticker


def test_units_run_on_the_loop_in_the_order_they_came(db):
    async def main() -> list[str]:
        writes = WriteQueue(db)
        try:
            return await asyncio.gather(*(writes.run(_append(i)) for i in range(50)))
        finally:
            writes.close()

    threads = asyncio.run(main())
    assert set(threads) == {"MainThread"}
    assert [n for n, _ in _rows(db)] == list(range(50))
    assert db.held_ms()["count"] == 51  # the table's creation and the 50 units


def test_a_unit_waits_for_a_background_write_without_blocking_the_loop(db):
    holding, release = threading.Event(), threading.Event()

    def background() -> None:
        with db.session() as s:  # the dispatcher's kind of write: on its own thread, holding the lock a while
            s.execute(text("INSERT INTO log VALUES (-1, 'background')"))
            holding.set()
            release.wait(5)

    async def main() -> tuple[object, int]:
        writes = WriteQueue(db)
        worker = threading.Thread(target=background)
        worker.start()
        holding.wait(5)
        asyncio.get_running_loop().call_later(0.1, release.set)
        try:
            return await _ticks_while(writes.run(_append(1)))
        finally:
            worker.join()
            writes.close()

    thread, ticks = asyncio.run(main())
    assert thread == "MainThread" and [n for n, _ in _rows(db)] == [-1, 1]
    assert ticks >= 5  # the loop went on while the lock was held (blocked, it would not have ticked)


def test_a_unit_that_meets_another_process_lock_waits_on_the_writer_thread(db):
    other = sqlite3.connect(db.url.removeprefix("sqlite:///"), isolation_level=None)
    other.execute("BEGIN IMMEDIATE")  # e.g. 'dogbo token' beside the live server
    other.execute("INSERT INTO log VALUES (-2, 'other process')")

    async def main() -> tuple[object, int]:
        writes = WriteQueue(db)
        asyncio.get_running_loop().call_later(0.3, other.execute, "COMMIT")
        try:
            t0 = time.perf_counter()
            result = await _ticks_while(writes.run(_append(2)))
            assert time.perf_counter() - t0 >= 0.25
            return result
        finally:
            writes.close()

    try:
        thread, ticks = asyncio.run(main())
    finally:
        other.close()
    assert str(thread).startswith("dogbo-writer")
    assert [n for n, _ in _rows(db)] == [-2, 2]
    assert ticks >= 10  # the loop never waited on SQLite's busy timeout


def test_past_the_bound_a_write_is_answered_503_with_retry_after(db):
    async def main() -> list[object]:
        writes = WriteQueue(db, max_pending=3)
        holding, release = threading.Event(), threading.Event()

        def background() -> None:
            with db.session():
                holding.set()
                release.wait(5)

        worker = threading.Thread(target=background)
        worker.start()
        holding.wait(5)
        asyncio.get_running_loop().call_later(0.1, release.set)
        try:
            return await asyncio.gather(*(writes.run(_append(i)) for i in range(5)), return_exceptions=True)
        finally:
            worker.join()
            writes.close()

    results = asyncio.run(main())
    assert results[:3] == ["MainThread"] * 3
    for refused in results[3:]:
        assert isinstance(refused, ServiceError) and refused.http_status == 503
        assert refused.headers == {"Retry-After": "1"} and "retry" in refused.message
    assert [n for n, _ in _rows(db)] == [0, 1, 2]
