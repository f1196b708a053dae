"""Grid builds against a real server, real SQLite file and real worker processes: a huge grid never holds
the write lock, a build can be cancelled for good, and a pool that lost its workers is noticed and
brought back."""

from __future__ import annotations

import contextlib
import re
import signal
import sqlite3
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
from dogbo.client import ApiError, DogboClient
from dogbo.testing import RunningServer, start_server

pytestmark = pytest.mark.slow


def chunk_statuses(data_dir: Path, grid_id: int) -> dict[str, int]:
    with sqlite3.connect(f"file:{data_dir / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        return dict(db.execute("SELECT status, count(*) FROM grid_chunks WHERE grid_id = ? GROUP BY status",
                               (grid_id,)).fetchall())


def chunk_attempts(data_dir: Path, grid_id: int) -> list[tuple[int, str, int]]:
    with sqlite3.connect(f"file:{data_dir / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        return db.execute('SELECT "index", status, attempts FROM grid_chunks WHERE grid_id = ? ORDER BY "index"',
                          (grid_id,)).fetchall()


def wait_until(what: str, check, timeout: float, poll: float = 0.1):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while True:
        value = check()
        if value:
            return value
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        time.sleep(poll)


def worker_pids(server: RunningServer) -> set[int]:
    """The Dask worker processes (spawned by the nannies in the server process), not the resource tracker."""
    pids = set()
    for p in psutil.Process(server.proc.pid).children(recursive=True):
        with contextlib.suppress(psutil.Error):
            if p.status() != psutil.STATUS_ZOMBIE and "spawn_main" in " ".join(p.cmdline()):
                pids.add(p.pid)
    return pids


def resumed_count(server: RunningServer) -> int:
    log = (server.data_dir.parent / f"server-{server.port}.log").read_text()
    return int(re.search(r"resumed (\d+) unfinished", log).group(1))


def test_a_100k_point_grid_never_holds_up_a_note_edit(tmp_path):
    srv = start_server(tmp_path / "data", workers=1, chunk_size=50)
    try:
        with srv.client() as api, srv.client() as editor:
            spaces = api._call("GET", "/spaces")["spaces"]
            study = api.create_study({"name": "notes beside a big grid", "space": "raibert5d", "profile": "0.5",
                                      "seconds": 1.0})
            trial = api.add_manual_trial(study.id, spaces["raibert5d"]["defaults"], notes="start")
            waits: list[float] = []
            stop = threading.Event()

            def edit_notes() -> None:
                version = trial.notes_version
                while not stop.is_set():
                    t0 = time.perf_counter()
                    version = editor.update_notes(trial.id, f"edit {len(waits)}", version).notes_version
                    waits.append(time.perf_counter() - t0)

            thread = threading.Thread(target=edit_notes)
            thread.start()
            try:
                time.sleep(1.0)
                before = len(waits)
                t0 = time.perf_counter()
                grid = api.create_grid({"space": "raibert5d", "size": 100_000, "seconds": 1.0})
                create_s = time.perf_counter() - t0
                # Meanwhile the dispatcher writes the points, makes the remaining chunk rows and submits a
                # window of chunks, topped up as results come in.
                wait_until("all 2000 chunk rows", lambda: sum(chunk_statuses(srv.data_dir, grid.id).values()) == 2000,
                           timeout=30, poll=0.2)
                in_flight = wait_until("chunks in flight", lambda: api._call("GET", "/jobs")["in_flight"], timeout=30)
                wait_until("results stored", lambda: api.grid(grid.id).progress.chunks_done >= 2, timeout=60)
            finally:
                stop.set()
                thread.join(timeout=30)
            during = waits[before:]
            print(f"\nPOST /grids (100,000 points) answered in {create_s:.3f} s; {len(during)} note edits meanwhile, "
                  f"max {max(during):.3f} s, median {float(np.median(during)):.3f} s")
            assert len(during) >= 20, "the note editor barely ran"
            assert max(during) < 0.5, f"a note edit waited {max(during):.3f} s"
            assert create_s < 1.0
            g = api.grid(grid.id)
            assert g.status == "building" and g.progress.chunks_total == 2000
            assert 0 < in_flight <= 64  # a window of Dask tasks, not 2000
            assert np.load(srv.data_dir / "grids" / str(grid.id) / "points.npy").shape == (100_000, 5)
            # Cancelling it frees the pool for the next test of this server's life.
            assert api._call("POST", f"/grids/{grid.id}/cancel")["status"] == "cancelled"
            wait_until("the cancelled grid's jobs dropped", lambda: api._call("GET", "/jobs")["in_flight"] == 0,
                       timeout=30)
    finally:
        srv.stop()


def test_cancel_frees_the_pool_and_a_restart_does_not_resume_it(tmp_path):
    data = tmp_path / "data"
    srv = start_server(data, workers=2, chunk_size=5)
    try:
        with srv.client() as api:
            small = api.create_grid({"space": "raibert5d", "size": 10, "seconds": 0.5})
            assert api.wait_for_grid(small.id, timeout=120).status == "complete"
            with pytest.raises(ApiError, match="is complete: there is no build to cancel") as refused:
                api._call("POST", f"/grids/{small.id}/cancel")
            assert refused.value.status == 409

            grid = api.create_grid({"space": "raibert5d", "size": 400, "seconds": 3.0})
            study = api.create_study({"name": "on a grid that gets cancelled", "space": "raibert5d",
                                      "grid_id": grid.id, "seconds": 2.0})
            wait_until("two chunks done", lambda: api.grid(grid.id).progress.chunks_done >= 2, timeout=120)
            folder = data / "grids" / str(grid.id)
            assert (folder / "points.npy").is_file() and len(list(folder.glob("chunk_*.npz"))) >= 2
            out = api._call("POST", f"/grids/{grid.id}/cancel")
            assert out["status"] == "cancelled"
            # Idempotent: the same answer again, nothing changes.
            again = api._call("POST", f"/grids/{grid.id}/cancel")
            assert again["status"] == "cancelled" and again["progress"] == out["progress"]

            def pool_idle() -> bool:
                jobs = api._call("GET", "/jobs")
                return jobs["in_flight"] == 0 and all(w["tasks"] == 0 for w in jobs["workers"])

            wait_until("the workers freed", pool_idle, timeout=15)
            statuses = chunk_statuses(data, grid.id)
            assert set(statuses) <= {"done", "cancelled"} and statuses["cancelled"] >= 1
            assert sum(statuses.values()) == 80
            time.sleep(3.0)  # no chunk of it still runs: nothing more is stored
            assert chunk_statuses(data, grid.id) == statuses
            # Its files are gone (points, the chunks that were done); the complete grid keeps its own.
            assert not folder.exists()
            assert (data / "grids" / str(small.id) / "grid.npz").is_file()
            assert api.grid_points(small.id, [0, 9]).indices == [0, 9]
            assert api.grid(grid.id).progress.chunks_cancelled == statuses["cancelled"]

            with pytest.raises(ApiError, match="cancelled") as no_grid:
                api.propose(study.id)
            assert no_grid.value.status == 409 and "create a study with a new grid" in no_grid.value.message
            with pytest.raises(ApiError, match="never built again"):
                api._call("POST", f"/grids/{grid.id}/retry")
            with pytest.raises(ApiError, match="was cancelled before it was complete; choose another grid") as reuse:
                api.create_study({"name": "reuses a cancelled grid", "space": "raibert5d", "grid_id": grid.id})
            assert reuse.value.status == 422
            audit = api._call("GET", "/audit", params={"entity": "grid", "entity_id": grid.id})
            assert [a["action"] for a in audit] == ["cancel"]
        rows = chunk_attempts(data, grid.id)
    finally:
        srv.stop()

    srv2 = start_server(data, workers=2, chunk_size=5)
    try:
        assert resumed_count(srv2) == 0
        with srv2.client() as api:
            time.sleep(2.0)
            assert api.grid(grid.id).status == "cancelled"
            assert api._call("GET", "/jobs")["in_flight"] == 0
        assert chunk_attempts(data, grid.id) == rows
    finally:
        srv2.stop()


def test_a_pool_without_workers_is_reported_and_restarted(tmp_path):
    """Two kills in quick succession and restarts that hang in start-up (a LocalCluster left with no
    worker): reported within the timeout, the workers restarted, the grid complete and exact."""
    srv = start_server(tmp_path / "data", workers=2, chunk_size=5, extra_env={"DOGBO_NO_WORKER_TIMEOUT": "2"})
    hung: list[psutil.Process] = []
    try:
        with srv.client() as api:
            assert api._call("GET", "/jobs")["pool"] == {"kind": "local", "workers": 2, "ok": True,
                                                         "no_workers_for_s": None, "restarts": 0, "message": None}
            grid = api.create_grid({"space": "raibert5d", "size": 60, "seconds": 1.0})
            wait_until("a chunk done", lambda: api.grid(grid.id).progress.chunks_done >= 1, timeout=120)

            first = worker_pids(srv)
            assert len(first) == 2
            seen = set(first)
            for pid in first:
                psutil.Process(pid).send_signal(signal.SIGKILL)
            emptied = time.monotonic()
            # Second kill: each nanny's replacement as it starts; then the next ones hang (SIGSTOP) before
            # they ever connect.
            for action in (signal.SIGKILL, signal.SIGSTOP):
                hit = 0
                deadline = time.monotonic() + 20
                while hit < 2:
                    assert time.monotonic() < deadline, "the nannies did not start new workers"
                    for pid in worker_pids(srv) - seen:
                        seen.add(pid)
                        p = psutil.Process(pid)
                        p.send_signal(action)
                        if action == signal.SIGSTOP:
                            hung.append(p)
                        hit += 1
                    time.sleep(0.01)

            reported = wait_until("the lost pool reported on the grid",
                                  lambda: (g := api.grid(grid.id)).pool and not g.pool.ok and g.pool, timeout=6)
            assert time.monotonic() - emptied < 2 + 4
            assert reported.workers == 0 and reported.no_workers_for_s >= 2
            assert "no simulation workers for" in reported.message and "restarting" in reported.message

            pool = wait_until("the pool back", lambda: (p := api._call("GET", "/jobs")["pool"])["workers"] == 2
                              and p, timeout=60)
            assert pool["ok"] and pool["restarts"] >= 1 and pool["message"] is None
            done = api.wait_for_grid(grid.id, timeout=180)
        assert done.status == "complete", done.failures
        assert done.progress.points_done == 60 and done.progress.chunks_done == 12
        table = np.load(srv.data_dir / "grids" / str(grid.id) / "grid.npz")
        assert len(table["phi"]) == 60 and len(table["points"]) == 60 and np.all(np.isfinite(table["phi"]))
        assert all(not p.is_running() or p.status() == psutil.STATUS_ZOMBIE for p in hung)
    finally:
        for p in hung:
            with contextlib.suppress(psutil.Error):
                p.kill()
        srv.stop()


def test_a_build_whose_chunk_rows_were_not_all_made_resumes_them_exactly(tmp_path):
    """A grid with more chunks than its request inserts, the server gone before the dispatcher added the
    rest (nor wrote its points): the next server makes them; killed again mid-build, the one after runs
    exactly the chunks not done, and the grid is the simulator's, row for row."""
    from dogbo.core.db import Database, upgrade
    from dogbo.grids import chunks as grid_chunks
    from dogbo.grids import service
    from dogbo.grids.schemas import GridCreate
    from dogbo_sim.grid_chunk import run_grid_chunk
    from dogbo_sim.landscape import sobol_points

    data = tmp_path / "data"
    data.mkdir()
    url = f"sqlite:///{data / 'dogbo.sqlite'}"
    upgrade(url)
    db = Database(url)
    with db.session() as s:
        grid_id = service.create_grid(s, data, GridCreate(space="raibert5d", size=700, seconds=0.3), chunk_size=1).id
    db.dispose()
    assert sum(chunk_statuses(data, grid_id).values()) == grid_chunks.INLINE_CHUNK_ROWS < 700
    assert not (data / "grids" / str(grid_id) / "points.npy").exists()

    srv = start_server(data, workers=2, chunk_size=1)
    with srv.client() as api:
        wait_until("some chunks done", lambda: api.grid(grid_id).progress.chunks_done >= 5, timeout=120)
        assert api.grid(grid_id).progress.chunks_total == 700
    srv.kill()
    before = {i: (st, a) for i, st, a in chunk_attempts(data, grid_id)}
    finished = {i for i, (st, _) in before.items() if st == "done"}
    assert 5 <= len(finished) < 700

    srv2 = start_server(data, workers=2, chunk_size=1)
    try:
        with DogboClient(srv2.url, srv2.token) as api:
            done = api.wait_for_grid(grid_id, timeout=300)
        assert done.status == "complete", done.failures
        assert done.progress.points_done == 700 and done.progress.chunks_done == 700
        after = {i: (st, a) for i, st, a in chunk_attempts(data, grid_id)}
        assert sorted(after) == list(range(700)) and all(st == "done" for st, _ in after.values())
        assert all(after[i][1] == before[i][1] for i in finished)  # not run again
        table = np.load(data / "grids" / str(grid_id) / "grid.npz")
        points = sobol_points("raibert5d", 700, 0)
        assert np.array_equal(table["points"], points)
        rows = [0, 350, 699]
        assert np.allclose(table["phi"][rows], run_grid_chunk("raibert5d", points[rows], "0.5", 0.3)["phi"])
    finally:
        srv2.stop()
