"""The database, not Dask, is the record of what is done: lost workers and server crashes lose nothing
and duplicate nothing."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest
from dogbo.testing import free_port, start_server

pytestmark = pytest.mark.slow

GRID = {"space": "raibert5d", "size": 160, "seconds": 2.0}


def chunk_rows(data_dir) -> list[tuple]:
    with sqlite3.connect(f"file:{data_dir / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        return db.execute("SELECT grid_id, idx, status, attempts FROM (SELECT grid_id, \"index\" AS idx, status, "
                          "attempts FROM grid_chunks) ORDER BY grid_id, idx").fetchall()


def wait_done_chunks(api, grid_id: int, n: int, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while api.grid(grid_id).progress.chunks_done < n:
        assert time.monotonic() < deadline, "grid made no progress"
        time.sleep(0.1)


def assert_exact_grid(data_dir, grid_id: int, size: int) -> None:
    table = np.load(data_dir / "grids" / str(grid_id) / "grid.npz")
    assert len(table["phi"]) == size and len(table["points"]) == size
    assert np.all(np.isfinite(table["phi"]))


def worker_processes(server) -> list[psutil.Process]:
    procs = psutil.Process(server.proc.pid).children(recursive=True)
    return [p for p in procs if "multiprocessing" in " ".join(p.cmdline()) or "spawn" in " ".join(p.cmdline())]


def test_killed_worker_mid_build_still_completes_exactly(tmp_path):
    srv = start_server(tmp_path / "data", workers=2, chunk_size=10)
    try:
        with srv.client() as api:
            grid = api.create_grid(GRID)
            wait_done_chunks(api, grid.id, 2)
            victims = worker_processes(srv)
            assert victims, "no worker processes found"
            victims[0].kill()
            done = api.wait_for_grid(grid.id, timeout=300)
        assert done.status == "complete", done.failures
        assert done.progress.points_done == 160 and done.progress.chunks_done == 16
        assert_exact_grid(srv.data_dir, grid.id, 160)
    finally:
        srv.stop()


def test_server_crash_mid_build_resumes_without_duplicates(tmp_path):
    data = tmp_path / "data"
    srv = start_server(data, workers=2, chunk_size=10)
    with srv.client() as api:
        grid = api.create_grid(GRID)
        wait_done_chunks(api, grid.id, 3)
    srv.kill()
    before = {(g, i): (s, a) for g, i, s, a in chunk_rows(data)}
    finished_before = {k for k, (s, _) in before.items() if s == "done"}
    assert 3 <= len(finished_before) < 16

    srv2 = start_server(data, workers=2, chunk_size=10)
    try:
        with srv2.client() as api:
            done = api.wait_for_grid(grid.id, timeout=300)
        assert done.status == "complete"
        after = {(g, i): (s, a) for g, i, s, a in chunk_rows(data)}
        assert len(after) == 16 and all(s == "done" for s, _ in after.values())
        # Chunks finished before the crash were not run again.
        assert all(after[k][1] == before[k][1] for k in finished_before)
        assert_exact_grid(data, grid.id, 160)
        # And the rows are the simulator's, in order: a resumed grid equals one built in one go.
        from dogbo_sim.grid_chunk import run_grid_chunk
        from dogbo_sim.landscape import sobol_points

        table = np.load(data / "grids" / str(grid.id) / "grid.npz")
        rows = [0, 35, 159]
        fresh = run_grid_chunk("raibert5d", sobol_points("raibert5d", 160, 0)[rows], "0.5", 2.0)
        assert np.allclose(table["phi"][rows], fresh["phi"])
    finally:
        srv2.stop()


def test_server_crash_mid_neighbourhood_search_resumes_it(tmp_path):
    """A baseline's search in flight when the server dies is run again after the restart, and its rows
    are the search's own (a pure function of its job)."""
    import json

    from dogbo_sim.contract import JobSpec
    from dogbo_sim.neighbourhood import NeighbourhoodJob, search

    data = tmp_path / "data"
    srv = start_server(data, workers=2, chunk_size=10)
    with srv.client() as api:
        study = api.create_study({"name": "search across a crash", "space": "raibert5d", "profile": "0.4x10",
                                  "seconds": 4, "grid": {"space": "raibert5d", "size": 20, "seconds": 1.0},
                                  "baselines": ["default"], "neighbourhood": 12,
                                  "robot": {"kind": "stand-in", "perturbed_seed": 1}})
        (base,) = api.trials(study.id).items
    srv.kill()
    with sqlite3.connect(f"file:{data / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        assert db.execute("SELECT status FROM sim_jobs WHERE kind = 'neighbourhood'").fetchall() == [("pending",)]
    srv2 = start_server(data, workers=2, chunk_size=10)
    try:
        with srv2.client() as api:
            deadline = time.monotonic() + 120
            while api.trial(base.id).proposal["neighbourhood"]["status"] == "pending":
                assert time.monotonic() < deadline, "the search was not resumed"
                time.sleep(0.3)
            assert api.trial(base.id).proposal["neighbourhood"]["status"] == "done"
            s = api.study(study.id)
        rows = json.loads((data / "neighbourhoods" / f"trial_{base.id}.json").read_text())
        fresh = search(NeighbourhoodJob(
            centre=base.params, trial=JobSpec(space="raibert5d", profile="0.4x10", seconds=4),
            grid_window=JobSpec(space="raibert5d", profile="0.5", seconds=1.0), lower=s.safe_lower,
            upper=s.safe_upper, evaluations=12, seed=s.seed + base.number, cost_kind=s.cost_kind))
        assert [r["params"] for r in rows] == [r.params for r in fresh]
        assert [r["sim_cost"] for r in rows] == [r.sim_cost for r in fresh]
    finally:
        srv2.stop()


def test_server_on_an_external_scheduler_with_dogbo_workers(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--dashboard-address", ":0"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    worker = subprocess.Popen([sys.executable, "-m", "dogbo.cli", "worker", "--scheduler", address, "--nworkers", "2"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        srv = start_server(tmp_path / "data", chunk_size=20, extra_env={"DOGBO_SCHEDULER": address})
        try:
            with srv.client() as api:
                grid = api.create_grid({"space": "raibert5d", "size": 60, "seconds": 1.0})
                assert api.wait_for_grid(grid.id, timeout=300).status == "complete"
                workers = api.jobs()["workers"]
            assert len(workers) == 2
        finally:
            srv.stop()
    finally:
        for p in (worker, scheduler):
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=20)
