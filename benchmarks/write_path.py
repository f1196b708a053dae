"""The write path: notes edits from 1, 4 and 32 clients against a real server subprocess, beside a minimal
FastAPI app doing the same edit (check the version, update, answer the row) on the same SQLite file, in the
same run; the write lock's hold time as the server measures it (GET /health); then a burst of 1,000
concurrent writes (notes edits, manual trials, results) with /health probed throughout, and SIGTERM under it.

    python benchmarks/write_path.py [--seconds 8] [--burst 1000]
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import json
import multiprocessing as mp
import os
import signal
import sqlite3
import sys
import tempfile
import threading
import time
from contextlib import suppress
from pathlib import Path

import httpx
from api_speed import cpu_seconds, percentile, start_minimal_app
from dogbo.testing import free_port, start_server
from pydantic import BaseModel
from tqdm import tqdm

PARAMS = [0.15, 0.3, 0.0, -1000, -150]
CLIENT_COUNTS = (1, 4, 32)
PROCESSES = 4


# --- the minimal app: one sqlite3 connection a thread, the same edit -------------------------------------

class Notes(BaseModel):
    notes: str
    notes_version: int


def run_minimal_writer(db: str, port: int) -> None:
    import uvicorn
    from fastapi import FastAPI, HTTPException

    app = FastAPI()
    local = threading.local()
    lock = threading.Lock()

    def conn() -> sqlite3.Connection:
        c = getattr(local, "conn", None)
        if c is None:
            c = local.conn = sqlite3.connect(db, check_same_thread=False, isolation_level=None, timeout=10)
            c.execute("PRAGMA journal_mode=WAL")
            c.execute("PRAGMA synchronous=NORMAL")
            c.row_factory = sqlite3.Row
        return c

    @app.patch("/trials/{trial_id}/notes")
    def notes(trial_id: int, body: Notes) -> dict:
        c = conn()
        with lock:
            c.execute("BEGIN IMMEDIATE")
            try:
                row = c.execute("SELECT notes_version FROM trials WHERE id = ?", (trial_id,)).fetchone()
                if row is None or row[0] != body.notes_version:
                    raise HTTPException(409 if row else 404)
                c.execute("UPDATE trials SET notes = ?, notes_version = notes_version + 1 WHERE id = ?",
                          (body.notes, trial_id))
                out = dict(c.execute("SELECT * FROM trials WHERE id = ?", (trial_id,)).fetchone())
                c.execute("COMMIT")
            except BaseException:
                c.execute("ROLLBACK")
                raise
        for k in ("params", "proposal", "preview", "step_speeds", "grid_row"):
            out[k] = json.loads(out[k]) if out.get(k) is not None else None
        return out

    @app.get("/studies/{study_id}/revision")
    def revision(study_id: int) -> dict:
        return {"ok": True}

    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning")


# --- load: processes x connections, each connection editing its own trial's notes -------------------------

def _edit_process(port: int, prefix: str, headers: dict[str, str], trials: list[int], start_at: float,
                  seconds: float) -> tuple[list[float], int]:
    lat: list[float] = []
    errors = [0]
    stop_at = start_at + seconds

    def run(trial_id: int) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        version = 1
        if prefix:  # the server's trial: its notes version now
            conn.request("GET", f"{prefix}/trials/{trial_id}", headers=headers)
            version = json.loads(conn.getresponse().read())["notes_version"]
        while time.time() < start_at:
            time.sleep(0.001)
        i = 0
        while time.time() < stop_at:
            body = json.dumps({"notes": f"edit {i}", "notes_version": version})
            t0 = time.perf_counter()
            conn.request("PATCH", f"{prefix}/trials/{trial_id}/notes", body=body,
                         headers={**headers, "Content-Type": "application/json"})
            r = conn.getresponse()
            data = r.read()
            lat.append(time.perf_counter() - t0)
            if r.status == 200:
                version = json.loads(data)["notes_version"]
            else:
                errors[0] += 1
            i += 1
        conn.close()

    threads = [threading.Thread(target=run, args=(t,)) for t in trials]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return lat, errors[0]


def edit_run(port: int, pid: int, prefix: str, headers: dict[str, str], trials: list[int], seconds: float) -> dict:
    ctx = mp.get_context("spawn")
    procs = min(PROCESSES, len(trials))
    with ctx.Pool(procs) as pool:
        start_at = time.time() + 3.0
        jobs = [pool.apply_async(_edit_process, (port, prefix, headers, trials[i::procs], start_at, seconds))
                for i in range(procs)]
        time.sleep(max(0.0, start_at - time.time()))
        cpu0 = cpu_seconds(pid)
        time.sleep(seconds)
        cpu = cpu_seconds(pid) - cpu0
        results = [j.get() for j in jobs]
    lat = [v for r, _ in results for v in r]
    return {"n": len(lat), "errors": sum(e for _, e in results), "rate": len(lat) / seconds,
            "p50": percentile(lat, 0.5), "p99": percentile(lat, 0.99), "cpu_ms": 1000 * cpu / max(1, len(lat))}


# --- the burst ---------------------------------------------------------------------------------------------

def _probe_health(port: int, stop, out) -> None:  # type: ignore[no-untyped-def]
    """In a process of its own (the burst's clients cannot starve it): GET /health every 50 ms until ``stop``."""
    lat = []
    while not stop.is_set():
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        t0 = time.perf_counter()
        conn.request("GET", "/api/v1/health")
        conn.getresponse().read()
        lat.append(time.perf_counter() - t0)
        conn.close()
        time.sleep(0.05)
    out.put(lat)


def _burst_process(url: str, token: str, indices: list[int], study: int, proposed: list[int],
                   running: list[tuple[int, int]], start_at: float) -> tuple[dict[str, int], int]:
    return asyncio.run(_burst(url, token, indices, study, proposed, running, start_at))


async def _burst(url: str, token: str, indices: list[int], study: int, proposed: list[int],
                 running: list[tuple[int, int]], start_at: float) -> tuple[dict[str, int], int]:
    headers = {"Authorization": f"Bearer {token}"}
    limits = httpx.Limits(max_connections=len(indices) + 10, max_keepalive_connections=len(indices) + 10)
    statuses: dict[str, int] = {}
    retry_after_missing = 0
    async with httpx.AsyncClient(base_url=f"{url}/api/v1", headers=headers, limits=limits, timeout=60) as api:
        async def one(i: int) -> None:
            nonlocal retry_after_missing
            kind = i % 3
            try:
                if kind == 0:
                    r = await api.patch(f"/trials/{proposed[i % len(proposed)]}/notes",
                                        json={"notes": f"burst {i}", "notes_version": 1})
                elif kind == 1:
                    r = await api.post(f"/studies/{study}/trials", json={"params": PARAMS})
                else:
                    tid, version = running[i % len(running)]
                    r = await api.post(f"/trials/{tid}/result", json={"version": version, "fell": False,
                                                                      "step_speeds": [0.4] * 10})
                key = str(r.status_code)
                if r.status_code == 503 and "retry-after" not in r.headers:
                    retry_after_missing += 1
            except httpx.TimeoutException:
                key = "timeout"
            except httpx.HTTPError as exc:
                key = type(exc).__name__
            statuses[key] = statuses.get(key, 0) + 1

        await asyncio.sleep(max(0.0, start_at - time.time()))
        await asyncio.gather(*(one(i) for i in indices))
    return statuses, retry_after_missing


def burst(url: str, port: int, token: str, n: int, study: int, proposed: list[int],
          running: list[tuple[int, int]]) -> dict:
    """``n`` concurrent writes from ``PROCESSES`` processes, /health probed from another throughout and 1 s after."""
    ctx = mp.get_context("spawn")
    stop, out = ctx.Event(), ctx.Queue()
    prober = ctx.Process(target=_probe_health, args=(port, stop, out))
    prober.start()
    with ctx.Pool(PROCESSES) as pool:
        start_at = time.time() + 3.0
        jobs = [pool.apply_async(_burst_process, (url, token, list(range(k, n, PROCESSES)), study, proposed, running,
                                                  start_at)) for k in range(PROCESSES)]
        results = [j.get() for j in jobs]
        elapsed = time.time() - start_at
    time.sleep(1.0)
    stop.set()
    health = out.get()
    prober.join()
    statuses: dict[str, int] = {}
    for st, _ in results:
        for k, v in st.items():
            statuses[k] = statuses.get(k, 0) + v
    return {"statuses": statuses, "elapsed": elapsed, "health_max": max(health), "health_p50": percentile(health, .5),
            "health_n": len(health), "retry_after_missing": sum(m for _, m in results)}


async def make_rows(url: str, token: str, running_n: int) -> tuple[int, list[int], list[tuple[int, int]]]:
    headers = {"Authorization": f"Bearer {token}"}
    async with httpx.AsyncClient(base_url=f"{url}/api/v1", headers=headers, timeout=60) as api:
        study = (await api.post("/studies", json={"name": "writes", "space": "raibert5d", "profile": "0.4x10",
                                                  "seconds": 1, "trial_budget": 10_000})).json()["id"]
        proposed, running = [], []
        sem = asyncio.Semaphore(8)

        async def make(run: bool) -> None:
            async with sem:
                t = (await api.post(f"/studies/{study}/trials", json={"params": PARAMS})).json()
                if not run:
                    proposed.append(t["id"])
                    return
                t = (await api.post(f"/trials/{t['id']}/approve", json={"version": t["version"]})).json()
                t = (await api.post(f"/trials/{t['id']}/start", json={"version": t["version"]})).json()
                running.append((t["id"], t["version"]))

        await asyncio.gather(*(make(i % 2 == 1) for i in range(2 * running_n)))
        deadline = time.monotonic() + 900
        while time.monotonic() < deadline:  # the previews simulate on the worker: wait until it is idle
            items = (await api.get(f"/studies/{study}/trials", params={"limit": 10_000})).json()["items"]
            if all(t["preview_status"] in ("done", "failed") for t in items):
                return study, proposed, running
            await asyncio.sleep(1)
        raise RuntimeError("the previews did not finish")


async def sigterm_under_burst(srv, n: int, study: int) -> float:  # type: ignore[no-untyped-def]
    headers = {"Authorization": f"Bearer {srv.token}"}
    async with httpx.AsyncClient(base_url=f"{srv.url}/api/v1", headers=headers,
                                 limits=httpx.Limits(max_connections=n + 10), timeout=30) as api:
        async def one() -> None:
            with suppress(httpx.HTTPError):  # the server is going away
                await api.post(f"/studies/{study}/trials", json={"params": PARAMS})

        tasks = [asyncio.create_task(one()) for _ in range(n)]
        await asyncio.sleep(0.5)
        os.killpg(srv.proc.pid, signal.SIGTERM)
        t0 = time.monotonic()
        while srv.proc.poll() is None and time.monotonic() - t0 < 60:
            await asyncio.sleep(0.05)
        stopped = time.monotonic() - t0
        await asyncio.gather(*tasks)
        return stopped


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--burst", type=int, default=1000)
    parser.add_argument("--no-write", action="store_true")
    parser.add_argument("--minimal-app")
    parser.add_argument("--port", type=int)
    args = parser.parse_args()
    if args.minimal_app:
        run_minimal_writer(args.minimal_app, args.port)
        return

    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data", workers=1)
        db = Path(tmp) / "data" / "dogbo.sqlite"
        headers = {"Authorization": f"Bearer {srv.token}"}
        runs: dict[str, dict] = {}
        minimal = None
        try:
            study, proposed, running = asyncio.run(make_rows(srv.url, srv.token, 200))
            trials = proposed[:max(CLIENT_COUNTS)]
            held = {}
            for n in tqdm(CLIENT_COUNTS, desc="DoG-BO notes edits"):
                last = httpx.get(f"{srv.url}/api/v1/health").json()["write_lock_ms"]["last"]
                runs[f"dogbo {n}"] = edit_run(srv.port, srv.proc.pid, "/api/v1", headers, trials[:n], args.seconds)
                held[n] = httpx.get(f"{srv.url}/api/v1/health", params={"writes_since": last}).json()["write_lock_ms"]
            # The minimal app edits other rows of the same file (the server's edits moved these versions on).
            port = free_port()
            minimal_trials = proposed[max(CLIENT_COUNTS):2 * max(CLIENT_COUNTS)]
            minimal, minimal_pid = start_minimal_app(db, port, script=__file__)
            for n in tqdm(CLIENT_COUNTS, desc="minimal app notes edits"):
                conn = sqlite3.connect(db, timeout=30)
                with conn:
                    conn.executemany("UPDATE trials SET notes_version = 1 WHERE id = ?", [(t,) for t in minimal_trials])
                conn.close()
                runs[f"minimal {n}"] = edit_run(port, minimal_pid, "", {}, minimal_trials[:n], args.seconds)
            minimal.terminate()
            minimal.wait(10)
            minimal = None
            print(f"burst of {args.burst} writes ...", flush=True)
            burst_result = burst(srv.url, srv.port, srv.token, args.burst, study, proposed, running)
            after = httpx.get(f"{srv.url}/api/v1/health", timeout=5).json()
            stop_s = asyncio.run(sigterm_under_burst(srv, args.burst, study))
        finally:
            if minimal is not None:
                minimal.terminate()
            srv.stop()

    rows = []
    for n in CLIENT_COUNTS:
        for who, label in (("dogbo", "DoG-BO"), ("minimal", "minimal app")):
            r = runs[f"{who} {n}"]
            rows.append(f"| {label} | {n} | {r['rate']:.0f}/s | {1000 * r['p50']:.1f} ms | {1000 * r['p99']:.1f} ms | "
                        f"{r['cpu_ms']:.2f} ms | {r['errors']} |")
    held_rows = [f"| {n} | {int(h.get('count', 0)):,} | {h.get('p50', 0):.2f} ms | {h.get('p99', 0):.2f} ms | "
                 f"{h.get('max', 0):.2f} ms |" for n, h in held.items()]
    st = burst_result["statuses"]
    statuses = ", ".join(f"{k}: {v}" for k, v in sorted(st.items()))
    timeouts = st.get("timeout", 0)
    body = f"""## Write path: notes edits, a burst, SIGTERM

Command: `python benchmarks/write_path.py --seconds {args.seconds:g} --burst {args.burst}` (a real server
subprocess with one simulation worker, idle, SQLite in WAL mode, on loopback; the load from {PROCESSES} client
processes, keep-alive connections, each editing the notes of its own trial (version check, update, the trial
back); 2 shared cores, load generator included). The minimal app is FastAPI with one sqlite3 connection a thread,
the same edit (BEGIN IMMEDIATE, check the version, update, read the row back, commit) behind one lock, no auth, on
the same file, in the same run.

| app | clients | edits | p50 | p99 | server CPU an edit | errors |
|---|---|---|---|---|---|---|
{chr(10).join(rows)}

The write lock's hold time, measured inside the server over each run's write transactions (`GET
/api/v1/health?writes_since=N`: `write_lock_ms`; the server's own writes during the run included):

| run with clients | transactions | p50 | p99 | max |
|---|---|---|---|---|
{chr(10).join(held_rows)}

A burst of {args.burst:,} concurrent authenticated writes (a third each: notes edits, manual trials, results),
one connection each, from {PROCESSES} processes; `/health` probed every 50 ms from another process during it and
for 1 s after: answers {statuses}
(timeouts: **{timeouts}**; 503 without Retry-After: {burst_result['retry_after_missing']}); all answered in
{burst_result['elapsed']:.1f} s; `/health` p50 {1000 * burst_result['health_p50']:.1f} ms, max
**{1000 * burst_result['health_max']:.0f} ms** over {burst_result['health_n']} probes; after it
`writes_waiting` = {after['writes_waiting']}. SIGTERM during a second burst of {args.burst:,}: the server stopped
in **{stop_s:.1f} s**.
"""
    print(body)
    if not args.no_write:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _report import write_section

        write_section("write-path", body)


if __name__ == "__main__":
    main()
