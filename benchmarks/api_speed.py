"""The read API's speed: the trial list (50 rows) and the study revision poll of a real server subprocess,
beside a minimal FastAPI app reading the same rows from the same SQLite file, in the same run.

- server CPU a request: the server process's CPU time (psutil) over a load run, divided by the requests
  answered in it (the Dask scheduler's idle ticks included);
- throughput and p50/p99 latency under load from several client processes (http.client, keep-alive);
- the revision poll's latency (one client, one request at a time) with a short audit history and after
  100,000 audit rows of the study's trials are inserted directly into SQLite.

    python benchmarks/api_speed.py [--processes 4] [--connections 4] [--seconds 10] [--no-write]
"""

from __future__ import annotations

import argparse
import http.client
import json
import multiprocessing as mp
import sqlite3
import sys
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path

import httpx
import psutil

TRIALS = 60
PAGE = 50
BIG_HISTORY = 100_000
PARAMS = [0.15, 0.3, 0.0, -1000, -150]  # integers on purpose: list[float] fields turn them into floats


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, round(q * (len(values) - 1)))] if values else float("nan")


# --- the minimal app: the floor a FastAPI app on the same SQLite file can reach -----------------------

def run_minimal_app(db: str, port: int) -> None:
    import uvicorn
    from fastapi import FastAPI

    app = FastAPI()
    local = threading.local()
    json_columns = ("params", "proposal", "preview", "step_speeds", "grid_row")

    def conn() -> sqlite3.Connection:
        c = getattr(local, "conn", None)
        if c is None:
            c = local.conn = sqlite3.connect(db, check_same_thread=False)
            c.row_factory = sqlite3.Row
        return c

    @app.get("/studies/{study_id}/trials")
    def trials(study_id: int, limit: int = 50, offset: int = 0) -> dict:
        c = conn()
        total = c.execute("SELECT count(*) FROM trials WHERE study_id = ?", (study_id,)).fetchone()[0]
        rows = c.execute("SELECT * FROM trials WHERE study_id = ? ORDER BY number LIMIT ? OFFSET ?",
                         (study_id, limit, offset)).fetchall()
        items = []
        for r in rows:
            item = dict(r)
            for k in json_columns:
                item[k] = json.loads(item[k]) if item[k] is not None else None
            items.append(item)
        return {"total": total, "items": items}

    @app.get("/studies/{study_id}/revision")
    def revision(study_id: int) -> dict:
        return {"revision": str(conn().execute("SELECT version FROM studies WHERE id = ?", (study_id,)).fetchone()[0])}

    uvicorn.run(app, host="127.0.0.1", port=port, log_level="warning")


def start_minimal_app(db: Path, port: int, script: str = __file__) -> tuple[psutil.Popen, int]:
    """``script --minimal-app DB --port PORT`` (this file's minimal app, or another benchmark's)."""
    proc = psutil.Popen([sys.executable, script, "--minimal-app", str(db), "--port", str(port)])
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            httpx.get(f"http://127.0.0.1:{port}/studies/1/revision", timeout=1)
            return proc, proc.pid
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError("the minimal app did not start")


# --- load generation: several processes, a few keep-alive connections (threads) each ----------------

def _load_process(port: int, headers: dict[str, str], paths: list[str], connections: int, start_at: float,
                  seconds: float) -> tuple[list[float], int]:
    lat: list[float] = []
    errors = [0]
    stop_at = start_at + seconds

    def run(k: int) -> None:
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        while time.time() < start_at:
            time.sleep(0.001)
        while time.time() < stop_at:
            path = paths[k % len(paths)]
            k += connections
            t0 = time.perf_counter()
            conn.request("GET", path, headers=headers)
            response = conn.getresponse()
            response.read()
            lat.append(time.perf_counter() - t0)
            if response.status != 200:
                errors[0] += 1
        conn.close()

    threads = [threading.Thread(target=run, args=(i,)) for i in range(connections)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return lat, errors[0]


def cpu_seconds(pid: int) -> float:
    t = psutil.Process(pid).cpu_times()
    return t.user + t.system


def load_run(port: int, pid: int, headers: dict[str, str], paths: list[str], processes: int, connections: int,
             seconds: float) -> dict:
    """Requests from ``processes`` x ``connections`` clients for ``seconds``; the server's CPU over it."""
    ctx = mp.get_context("spawn")
    with ctx.Pool(processes) as pool:
        start_at = time.time() + 3.0  # every process is up and connected before the clock starts
        jobs = [pool.apply_async(_load_process, (port, headers, paths[i::processes] or paths, connections, start_at,
                                                 seconds)) for i in range(processes)]
        time.sleep(max(0.0, start_at - time.time()))
        cpu0 = cpu_seconds(pid)
        time.sleep(seconds)
        cpu = cpu_seconds(pid) - cpu0
        results = [j.get() for j in jobs]
    lat = [v for r, _ in results for v in r]
    return {"n": len(lat), "errors": sum(e for _, e in results), "rate": len(lat) / seconds,
            "p50": percentile(lat, 0.5), "p99": percentile(lat, 0.99), "cpu_ms": 1000 * cpu / max(1, len(lat)),
            "cpu_util": cpu / seconds}


def sequential(port: int, pid: int, headers: dict[str, str], path: str, n: int) -> dict:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    for _ in range(50):  # warm the connection and the server's caches
        conn.request("GET", path, headers=headers)
        conn.getresponse().read()
    lat = []
    cpu0 = cpu_seconds(pid)
    for _ in range(n):
        t0 = time.perf_counter()
        conn.request("GET", path, headers=headers)
        r = conn.getresponse()
        r.read()
        lat.append(time.perf_counter() - t0)
        assert r.status == 200, r.status
    cpu = cpu_seconds(pid) - cpu0
    conn.close()
    return {"p50": percentile(lat, 0.5), "p99": percentile(lat, 0.99), "cpu_ms": 1000 * cpu / n}


# --- the study ------------------------------------------------------------------------------------------

def make_study(client: httpx.Client) -> int:
    """A study with varied trials: proposed, approved, running, completed (with results), rejected; notes."""
    study = client.post("/studies", json={"name": "api speed", "space": "raibert5d", "profile": "0.4x10",
                                          "seconds": 1, "trial_budget": TRIALS + 10}).json()["id"]
    for i in range(TRIALS):
        t = client.post(f"/studies/{study}/trials", json={"params": PARAMS, "notes": f"note {i}" * (i % 3)}).json()
        kind = i % 5
        if kind == 4:
            client.post(f"/trials/{t['id']}/reject", json={"version": t["version"], "reason": "too stiff"})
            continue
        if kind >= 1:
            t = client.post(f"/trials/{t['id']}/approve", json={"version": t["version"]}).json()
        if kind >= 2:
            t = client.post(f"/trials/{t['id']}/start", json={"version": t["version"]}).json()
        if kind == 3:
            body = {"version": t["version"], "fell": i % 2 == 0, "x_fall": 1.25 if i % 2 == 0 else None,
                    "step_speeds": [0.4, 0.38, 0.41]}
            r = client.post(f"/trials/{t['id']}/result", json=body)
            assert r.status_code == 200, r.text
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:  # the previews simulate on the worker: wait so that it is idle
        items = client.get(f"/studies/{study}/trials", params={"limit": 1000}).json()["items"]
        if all(t["preview_status"] in ("done", "failed") for t in items):
            return study
        time.sleep(1)
    raise RuntimeError("previews did not finish")


def grow_history(db: Path, study: int, rows: int) -> None:
    """Audit rows of the study's trials, written straight into SQLite (as years of edits would leave)."""
    conn = sqlite3.connect(db, timeout=30)
    trial_ids = [r[0] for r in conn.execute("SELECT id FROM trials WHERE study_id = ?", (study,))]
    columns = [r[1] for r in conn.execute("PRAGMA table_info(audit_log)")]
    has_study = "study_id" in columns  # the column that migration 0007 adds
    at = datetime(2024, 1, 1).isoformat(sep=" ")
    sql = ("INSERT INTO audit_log (at, actor, entity, entity_id, action, before, after"
           + (", study_id) VALUES (?, ?, ?, ?, ?, ?, ?, ?)" if has_study else ") VALUES (?, ?, ?, ?, ?, ?, ?)"))
    values = []
    for i in range(rows):
        tid = trial_ids[i % len(trial_ids)]
        row = (at, "bench", "trial", tid, "notes", json.dumps({"notes": "x"}), json.dumps({"notes": "y"}))
        values.append((*row, study) if has_study else row)
    with conn:
        conn.executemany(sql, values)
    conn.close()


def audit_rows(db: Path, study: int) -> int:
    conn = sqlite3.connect(db)
    n = conn.execute("SELECT count(*) FROM audit_log WHERE (entity = 'study' AND entity_id = ?) OR (entity = 'trial' "
                     "AND entity_id IN (SELECT id FROM trials WHERE study_id = ?))", (study, study)).fetchone()[0]
    conn.close()
    return n


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--processes", type=int, default=4)
    parser.add_argument("--connections", type=int, default=4, help="keep-alive connections per process")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--no-write", action="store_true", help="print only (e.g. to measure an older commit)")
    parser.add_argument("--minimal-app")
    parser.add_argument("--port", type=int)
    args = parser.parse_args()
    if args.minimal_app:
        run_minimal_app(args.minimal_app, args.port)
        return
    from dogbo.testing import free_port, start_server

    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data", workers=1)
        db = Path(tmp) / "data" / "dogbo.sqlite"
        minimal = None
        try:
            headers = {"Authorization": f"Bearer {srv.token}"}
            with httpx.Client(base_url=f"{srv.url}/api/v1", headers=headers, timeout=60) as client:
                study = make_study(client)
            if not db.exists():
                db = next((Path(tmp) / "data").glob("*.sqlite*"))
            poll = f"/api/v1/studies/{study}/revision"
            small_rows = audit_rows(db, study)
            small = sequential(srv.port, srv.proc.pid, headers, poll, 2000)
            grow_history(db, study, BIG_HISTORY - small_rows)
            big_rows = audit_rows(db, study)
            big = sequential(srv.port, srv.proc.pid, headers, poll, 2000)

            idle0 = cpu_seconds(srv.proc.pid)
            time.sleep(3)
            idle = (cpu_seconds(srv.proc.pid) - idle0) / 3
            list_paths = [f"/api/v1/studies/{study}/trials?limit={PAGE}&offset={o}" for o in range(TRIALS - PAGE + 1)]
            port = free_port()
            minimal, minimal_pid = start_minimal_app(db, port)
            runs = {}
            load = (args.processes, args.connections, args.seconds)
            runs["dogbo list"] = load_run(srv.port, srv.proc.pid, headers, list_paths, *load)
            runs["minimal list"] = load_run(port, minimal_pid, {}, [p.removeprefix("/api/v1") for p in list_paths],
                                            *load)
            runs["dogbo poll"] = load_run(srv.port, srv.proc.pid, headers, [poll], *load)
            runs["minimal poll"] = load_run(port, minimal_pid, {}, [poll.removeprefix("/api/v1")], *load)
        finally:
            if minimal is not None:
                minimal.terminate()
                minimal.wait(10)
            srv.stop()

    clients = args.processes * args.connections
    rows = []
    for name, label in (("dogbo list", "DoG-BO trial list (50 rows)"), ("minimal list", "minimal app, same rows"),
                        ("dogbo poll", "DoG-BO revision poll"), ("minimal poll", "minimal app, one row")):
        r = runs[name]
        rows.append(f"| {label} | {r['cpu_ms']:.2f} ms | {r['rate']:.0f}/s | {1000 * r['p50']:.1f} ms | "
                    f"{1000 * r['p99']:.1f} ms | {r['cpu_util']:.0%} | {r['errors']} |")
    rev = [f"| {n:,} | {1000 * r['p50']:.2f} ms | {1000 * r['p99']:.2f} ms | {r['cpu_ms']:.2f} ms |"
           for n, r in ((small_rows, small), (big_rows, big))]
    body = f"""## API speed: trial list and revision poll

Command: `python benchmarks/api_speed.py --processes {args.processes} --connections {args.connections} --seconds \
{args.seconds:g}` (a real server subprocess on loopback with one simulation worker, idle; SQLite in WAL mode;
a study of {TRIALS} trials: proposed, approved, running, completed with results, rejected, with notes and
previews; the load from {args.processes} client processes with {args.connections} keep-alive connections each,
{clients} clients, for {args.seconds:g} s a row; 2 shared cores, load generator included). The minimal app is
FastAPI with one sqlite3 connection a thread, no auth, the same rows from the same file, in the same run.

| request | server CPU a request | throughput | p50 | p99 | server CPU use | errors |
|---|---|---|---|---|---|---|
{chr(10).join(rows)}

The server's CPU while idle (Dask scheduler ticks): {1000 * idle:.1f} ms a second, included above.

Revision poll, one client, one request at a time (2,000 requests), with the study's audit history short
and after {BIG_HISTORY - small_rows:,} audit rows of its trials were inserted directly into SQLite:

| audit rows of the study | p50 | p99 | server CPU a request |
|---|---|---|---|
{chr(10).join(rev)}

Latency at {big_rows:,} rows / at {small_rows:,}: {big['p50'] / small['p50']:.2f}x (p50).
"""
    print(body)
    if not args.no_write:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _report import write_section

        write_section("api-speed", body)


if __name__ == "__main__":
    main()
