"""The submitter's windows, batches and cancellations, against a stand-in client (the real Dask pool is in the
integration tests: tests/api)."""

from __future__ import annotations

import threading
from typing import Any

import pytest
from dogbo.jobs.kinds import Task
from dogbo.jobs.submitter import MIN_WINDOW, Submitter

from tests.backend.jobs.fakes import FakeClient


def run(*args: Any) -> None:  # what a worker would run
    return None


class Rows:
    """A windowed kind of ``total`` open rows per group, claimed in order as the window has room."""

    name, panel = "rows", "rows"

    def __init__(self, submitter: Submitter, total: int) -> None:
        self.submitter, self.total = submitter, total
        self.claimed: dict[int, int] = {}  # group -> rows claimed so far
        self.fills: list[int] = []

    def fill(self, group: int) -> None:
        self.fills.append(group)
        room, _ = self.submitter.room(self.name, group)
        start = self.claimed.get(group, 0)
        stop = min(self.total, start + max(room, 0))
        self.claimed[group] = stop
        self.submitter.submit(self.name, [Task(group * 1000 + i, f"g{group}-row{i}", run, (group, i))
                                          for i in range(start, stop)], group=group)


@pytest.fixture
def pool() -> tuple[Submitter, FakeClient, list[tuple[str, int, Any]]]:
    client, done = FakeClient(), []
    submitter = Submitter(client, pool_size=lambda: 2, retries=3, done=lambda *item: done.append(item))
    yield submitter, client, done
    submitter.close()


def test_a_group_fills_its_window_in_one_message_and_asks_for_more_once_half_is_back(pool) -> None:
    submitter, client, done = pool
    assert submitter.window() == MIN_WINDOW == 32  # 2 workers: 4 each is under the floor
    kind = Rows(submitter, total=100)
    kind.fill(7)
    assert len(client.messages) == 1 and len(client.messages[0]) == 32  # one map for the batch
    assert client.messages[0][0] == ("g7-row0", (7, 0))  # each task's own arguments, in order
    assert submitter.pending() == 32 and submitter.room("rows", 7) == (0, {7000 + i for i in range(32)})
    kind.fill(7)  # a full window claims nothing more
    assert len(client.messages) == 1
    futures = [client.futures[f"g7-row{i}"] for i in range(32)]
    ready = []
    for f in futures[:16]:
        f.finish()
        ready.append(submitter.forget(*done[-1]))
    assert ready == [None] * 15 + [7]  # 16 left in flight: half the window
    assert [d[:2] for d in done[:2]] == [("rows", 7000), ("rows", 7001)]
    kind.fill(7)
    assert len(client.messages[-1]) == 16 and submitter.pending() == 32


def test_a_single_task_is_one_submit_and_a_stale_future_changes_nothing(pool) -> None:
    submitter, client, done = pool
    submitter.submit("preview", [Task(5, "preview-job5-try1", run, ("{}",))])
    old = client.futures["preview-job5-try1"]
    submitter.submit("preview", [Task(5, "preview-job5-try2", run, ("{}",))])  # run again: the live one is try 2
    assert client.messages == [[("preview-job5-try1", ("{}",))], [("preview-job5-try2", ("{}",))]]
    old.finish("lost")
    assert submitter.forget(*done[-1]) is None and submitter.is_live("preview", 5)
    client.futures["preview-job5-try2"].finish()
    assert submitter.forget(*done[-1]) is None and not submitter.is_live("preview", 5)
    assert submitter.pending() == 0


def test_a_cancelled_group_is_dropped_and_what_it_submits_later_is_cancelled(pool) -> None:
    submitter, client, done = pool
    kind = Rows(submitter, total=40)
    kind.fill(1)
    kind.fill(2)
    assert submitter.cancel_group("rows", 1) == 32
    assert len(client.cancels) == 1 and sorted(client.cancels[0]) == sorted(f"g1-row{i}" for i in range(32))
    assert submitter.room("rows", 2)[0] == 0  # the other group keeps its window
    submitter.submit("rows", [Task(1999, "g1-late", run, (1, 999))], group=1)  # a batch being made as it was
    assert client.futures["g1-late"].cancelled and not submitter.is_live("rows", 1999)
    client.futures["g1-row0"].finish("cancelled")
    assert submitter.forget(*done[-1]) is None  # a cancelled group asks for nothing more


def test_fill_requests_run_in_one_thread_and_a_waiting_one_is_not_queued_twice(pool) -> None:
    submitter, _, _ = pool
    started, release = threading.Event(), threading.Event()
    kind = Rows(submitter, total=0)
    real_fill = kind.fill

    def slow_fill(group: int) -> None:
        started.set()
        release.wait(10)
        real_fill(group)

    kind.fill = slow_fill  # type: ignore[method-assign]
    submitter.request_fill(kind, 1)
    assert started.wait(10)  # group 1 is being filled: the requests below wait behind it
    for group in (2, 2, 3, 2):
        submitter.request_fill(kind, group)  # type: ignore[arg-type]
    release.set()
    submitter.close()  # runs what is queued, then stops
    assert kind.fills == [1, 2, 3]
