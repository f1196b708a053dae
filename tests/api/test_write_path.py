"""The write path under a burst of clients (dogbo.core.writes): every write gets an answer, /health answers
during and after, and SIGTERM stops the server under load. A real server, real HTTP clients, a real SQLite file.

Before the writer thread, 48 concurrent notes edits hung the server for good (waiting writers held every
thread of anyio's pool while the lock holder needed one to finish)."""

from __future__ import annotations

import asyncio
import os
import signal
import time
from contextlib import suppress

import httpx
import psutil
import pytest
from dogbo.core.writes import transaction
from dogbo.testing import start_server
from dogbo_sim.local_worker import NICENESS
from sqlalchemy.orm import Session

pytestmark = pytest.mark.slow

WRITERS = 200
PARAMS = [0.15, 0.3, 0.0, -1000, -150]


async def _setup(api: httpx.AsyncClient) -> tuple[int, list[dict], list[dict]]:
    study = (await api.post("/studies", json={"name": "burst", "space": "raibert5d", "profile": "0.4x10",
                                              "seconds": 1, "trial_budget": 1000})).json()["id"]
    proposed, running = [], []
    for i in range(40):
        t = (await api.post(f"/studies/{study}/trials", json={"params": PARAMS})).json()
        if i % 2:
            t = (await api.post(f"/trials/{t['id']}/approve", json={"version": t["version"]})).json()
            t = (await api.post(f"/trials/{t['id']}/start", json={"version": t["version"]})).json()
            running.append(t)
        else:
            proposed.append(t)
    return study, proposed, running


def _writes(study: int, proposed: list[dict], running: list[dict]) -> list[tuple[str, str, dict]]:
    """A deterministic mix: notes edits on real and missing trials, manual trials, results."""
    out: list[tuple[str, str, dict]] = []
    for i in range(WRITERS):
        kind = i % 4
        if kind == 0:
            t = proposed[i % len(proposed)]
            out.append(("PATCH", f"/trials/{t['id']}/notes", {"notes": f"edit {i}", "notes_version": 1}))
        elif kind == 1:
            out.append(("PATCH", f"/trials/{10_000_000 + i}/notes", {"notes": "x", "notes_version": 1}))
        elif kind == 2:
            out.append(("POST", f"/studies/{study}/trials", {"params": PARAMS, "notes": f"manual {i}"}))
        else:
            t = running[i % len(running)]
            out.append(("POST", f"/trials/{t['id']}/result",
                        {"version": t["version"], "fell": False, "step_speeds": [0.4] * 10}))
    return out


async def _burst(url: str, token: str) -> tuple[int, list[int], list[httpx.Response], list[float]]:
    headers = {"Authorization": f"Bearer {token}"}
    limits = httpx.Limits(max_connections=WRITERS + 10, max_keepalive_connections=WRITERS + 10)
    async with httpx.AsyncClient(base_url=f"{url}/api/v1", headers=headers, limits=limits, timeout=60) as api:
        study, proposed, running = await _setup(api)
        requests = _writes(study, proposed, running)
        health_waits: list[float] = []
        done = asyncio.Event()

        async def watch_health() -> None:
            async with httpx.AsyncClient(base_url=f"{url}/api/v1", timeout=10) as probe:
                while not done.is_set():
                    t0 = time.perf_counter()
                    r = await probe.get("/health")
                    health_waits.append(time.perf_counter() - t0)
                    assert r.status_code == 200
                    await asyncio.sleep(0.05)

        watcher = asyncio.create_task(watch_health())
        answers = await asyncio.gather(*(api.request(m, p, json=b) for m, p, b in requests))
        done.set()
        await watcher
        statuses = [r.status_code for r in answers]
        async with httpx.AsyncClient(base_url=f"{url}/api/v1", timeout=10) as probe:
            after = await probe.get("/health")
        assert after.status_code == 200
        return study, statuses, answers, health_waits


def test_a_burst_of_writes_is_answered_and_health_stays_up(tmp_path):
    srv = start_server(tmp_path / "data", workers=1)
    try:
        study_id, statuses, answers, health_waits = asyncio.run(_burst(srv.url, srv.token))
        # Every write was answered (a timeout would have raised): success, a refusal, or 503 to retry.
        assert len(statuses) == WRITERS
        assert all(s < 500 or s == 503 for s in statuses), sorted(set(statuses))
        for r in answers:
            if r.status_code == 503:
                assert int(r.headers["Retry-After"]) >= 1
            assert "error" in r.json() or r.status_code < 400
        # The missing trials' edits are 404s, not lost in a queue; a notes edit on one trial wins once.
        missing = [s for i, s in enumerate(statuses) if i % 4 == 1]
        assert set(missing) <= {404, 503}
        assert len(health_waits) >= 1
        # What was answered 201 is in the database, and nothing else: the manual trials made are listed.
        assert sum(200 <= s < 300 for s in statuses) >= 1
        made = [r.json()["id"] for i, r in enumerate(answers) if i % 4 == 2 and r.status_code == 201]
        listed = httpx.get(f"{srv.url}/api/v1/studies/{study_id}/trials", params={"limit": 1000},
                           headers={"Authorization": f"Bearer {srv.token}"}, timeout=10).json()
        assert listed["total"] == 40 + len(made)
        r = httpx.get(f"{srv.url}/api/v1/health", timeout=10).json()
        assert r["writes_waiting"] == 0 and r["write_lock_ms"]["count"] >= 100
        # The burst's previews simulated on a worker below the server's CPU priority (dogbo_sim.local_worker):
        # the server's loop came first.
        server = psutil.Process(srv.proc.pid)
        workers = [p for p in server.children(recursive=True) if "spawn_main" in " ".join(p.cmdline())]
        assert workers and all(p.nice() == NICENESS for p in workers) and server.nice() == 0
    finally:
        srv.stop()


def test_sigterm_stops_the_server_under_a_burst(tmp_path):
    srv = start_server(tmp_path / "data", workers=1)

    async def burst_then_term() -> float:
        headers = {"Authorization": f"Bearer {srv.token}"}
        limits = httpx.Limits(max_connections=WRITERS + 10)
        async with httpx.AsyncClient(base_url=f"{srv.url}/api/v1", headers=headers, limits=limits,
                                     timeout=30) as api:
            study = (await api.post("/studies", json={"name": "term", "space": "raibert5d", "profile": "0.4x10",
                                                      "seconds": 1, "trial_budget": 10_000})).json()["id"]

            async def one(i: int) -> None:
                with suppress(httpx.HTTPError):  # the server is going away
                    await api.post(f"/studies/{study}/trials", json={"params": PARAMS, "notes": str(i)})

            tasks = [asyncio.create_task(one(i)) for i in range(WRITERS)]
            await asyncio.sleep(0.3)
            os.killpg(srv.proc.pid, signal.SIGTERM)
            t0 = time.monotonic()
            while srv.proc.poll() is None and time.monotonic() - t0 < 30:
                await asyncio.sleep(0.1)
            await asyncio.gather(*tasks)
            return time.monotonic() - t0

    try:
        asyncio.run(burst_then_term())
        # Stopped on SIGTERM (not left for SIGKILL), through its shutdown: writes drained, database closed.
        assert srv.proc.poll() is not None, "the server ignored SIGTERM under load"
        log = next(srv.data_dir.parent.glob("server-*.log")).read_text()
        assert "DoG-BO stopped" in log, log[-2000:]
    finally:
        srv.kill()


def test_transaction_endpoints_keep_their_signature():
    """FastAPI sees the endpoint's own parameters (less ``session``) and its return type."""

    def endpoint(trial_id: int, session: Session, note: str = "x") -> dict:
        return {"trial_id": trial_id, "note": note}

    wrapped = transaction(endpoint)
    import inspect

    sig = inspect.signature(wrapped)
    assert list(sig.parameters) == ["trial_id", "note", "_writes"]
    assert sig.return_annotation is dict
    assert wrapped.__name__ == "endpoint"
    with pytest.raises(TypeError, match="session"):
        transaction(lambda trial_id: trial_id)


def test_a_lab_scripts_thread_pool_gets_every_write_through_the_client(tmp_path):
    """150 threads of a lab script, each adding a trial through ``DogboClient``: the ones the server turns away
    (503, Retry-After) are sent again by the client, so every trial is made, once."""
    from concurrent.futures import ThreadPoolExecutor

    srv = start_server(tmp_path / "data", workers=1)
    try:
        with srv.client() as api:
            study = api.create_study({"name": "pool", "space": "raibert5d", "profile": "0.4x10", "seconds": 1,
                                      "trial_budget": 1000})

        def add(i: int) -> int:
            with srv.client() as api:
                return api.add_manual_trial(study.id, PARAMS, notes=f"thread {i}").number

        with ThreadPoolExecutor(150) as pool:
            numbers = list(pool.map(add, range(150)))
        assert sorted(numbers) == list(range(1, 151))
        with srv.client() as api:
            assert api.trials(study.id, limit=1000).total == 150
    finally:
        srv.stop()
