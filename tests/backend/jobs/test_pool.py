"""The pool watchdog's view of the workers, against a stand-in client: how long there have been none, what the
state says to do, and the round's hook (the local pool's restart is in tests/api/test_resilience.py)."""

from __future__ import annotations

import threading
import time
from typing import Any

from dogbo.core.config import Settings
from dogbo.jobs.pool import Pool


class Scheduler:
    """A client of an external scheduler whose workers come and go, or which does not answer."""

    def __init__(self) -> None:
        self.workers: dict[str, int] = {}
        self.down: Exception | None = None

    def nthreads(self) -> dict[str, int]:
        if self.down is not None:
            raise self.down
        return self.workers


def _pool(client: Any, **hooks: Any) -> Pool:
    settings = Settings(scheduler="tcp://10.0.0.5:8786", no_worker_timeout=0.2)
    return Pool(settings, client, None, on_restart=hooks.get("on_restart", lambda: None),
                on_tick=hooks.get("on_tick", lambda: None))


def test_no_workers_past_the_timeout_says_what_to_start_and_workers_back_clear_it() -> None:
    client = Scheduler()
    pool = _pool(client)
    pool.check()
    state = pool.state()
    assert (state.kind, state.workers, state.ok, state.message) == ("scheduler", 0, True, None)
    assert state.no_workers_for_s is not None and state.no_workers_for_s < 0.2
    time.sleep(0.25)
    client.down = ConnectionError("refused")
    pool.check()
    state = pool.state()
    assert not state.ok and state.no_workers_for_s >= 0.2
    assert state.message == (f"no simulation workers for {state.no_workers_for_s:.0f} s (the scheduler does not "
                             "answer: ConnectionError: refused); start workers for the scheduler "
                             "tcp://10.0.0.5:8786 ('dogbo worker --scheduler ...')")
    client.down, client.workers = None, {"tcp://10.0.0.7:4000": 1, "tcp://10.0.0.8:4000": 1}
    pool.check()
    state = pool.state()
    assert (state.workers, state.ok, state.no_workers_for_s, state.message, state.restarts) == (2, True, None,
                                                                                                 None, 0)
    assert pool.size == 2


def test_each_watchdog_round_runs_its_hook_and_a_failing_hook_does_not_stop_it() -> None:
    rounds: list[float] = []
    enough = threading.Event()

    def tick() -> None:
        rounds.append(time.monotonic())
        if len(rounds) == 3:
            enough.set()
        raise OSError("the disk is still full")

    pool = _pool(Scheduler(), on_tick=tick)
    pool.start()
    try:
        assert enough.wait(5)  # every 0.05 s (a quarter of the timeout): three rounds despite the errors
    finally:
        pool.stop_watching()
    assert pool.state().workers == 0
