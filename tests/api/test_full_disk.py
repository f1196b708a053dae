"""A full disk: every write answers a JSON 507 that says what to do, nothing half-written stays behind, a grid
whose files cannot be written fails with the reason and can be retried, and the server works again once
space is freed. On a real 40 MB tmpfs (root only) and, everywhere, with the disk's errors raised by hand."""

from __future__ import annotations

import contextlib
import errno
import os
import sqlite3
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import numpy as np
import pytest
from dogbo.core import files
from dogbo.core.config import Settings
from dogbo.core.db import Database, upgrade
from dogbo.core.errors import install_handlers
from dogbo.grids import chunks as grid_chunks
from dogbo.grids import service as grids
from dogbo.grids.chunk_jobs import GridChunkJobs
from dogbo.grids.models import Grid, GridChunk
from dogbo.grids.schemas import GridCreate
from dogbo.jobs.writer import ResultWriter
from dogbo.testing import start_server
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy.exc import OperationalError

FULL_MESSAGE = "the disk of the data directory is full"


def enospc(path: object = "x") -> OSError:
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


def sqlite_full() -> OperationalError:
    return OperationalError("COMMIT", {}, sqlite3.OperationalError("database or disk is full"))


def temporaries(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and files.is_temporary(p))


# -- the logic, everywhere ---------------------------------------------------------------------------------
def test_what_counts_as_a_full_disk() -> None:
    assert files.is_disk_full(enospc())
    assert files.is_disk_full(OSError(errno.EDQUOT, "Disk quota exceeded"))
    assert files.is_disk_full(sqlite_full())  # SQLAlchemy's wrapper of SQLite's SQLITE_FULL
    assert files.is_disk_full(sqlite3.OperationalError("database or disk is full"))
    try:
        try:
            raise enospc()
        except OSError:
            raise ValueError("closing the half-written file failed") from None
    except ValueError as exc:
        assert not files.is_disk_full(exc)  # "from None": not a consequence
    try:
        try:
            raise enospc()
        except OSError:
            raise RuntimeError("while handling it")  # noqa: B904 - the context is the point
    except RuntimeError as exc:
        assert files.is_disk_full(exc)
    assert not files.is_disk_full(OSError(errno.EACCES, "Permission denied"))
    assert not files.is_disk_full(OperationalError("SELECT", {}, sqlite3.OperationalError("database is locked")))
    assert not files.is_disk_full(FileNotFoundError(errno.ENOENT, "No such file"))


def test_a_full_disk_answers_507_and_any_other_os_error_stays_a_500(tmp_path: Path) -> None:
    app = FastAPI()
    app.state.settings = Settings(data_dir=tmp_path)
    install_handlers(app)

    @app.post("/file")
    def file() -> None:
        raise enospc(tmp_path / "grids" / "points.npy")

    @app.post("/database")
    def database() -> None:
        raise sqlite_full()

    @app.post("/denied")
    def denied() -> None:
        raise PermissionError(errno.EACCES, "Permission denied")

    with TestClient(app, raise_server_exceptions=False) as client:
        for path in ("/file", "/database"):
            r = client.post(path)
            assert r.status_code == 507 and r.headers["content-type"] == "application/json"
            error = r.json()["error"]
            assert error.startswith(f"{FULL_MESSAGE} ({tmp_path.resolve()}: ") and "MB free" in error
            assert "nothing of this request was stored" in error and "then send it again" in error
        assert client.post("/denied").status_code == 500


def test_a_file_is_written_whole_or_not_at_all(tmp_path: Path) -> None:
    target = tmp_path / "grids" / "1" / "points.npy"
    with files.written_whole(target) as tmp:
        np.save(tmp, np.arange(3))
    assert np.array_equal(np.load(target), np.arange(3)) and temporaries(tmp_path) == []
    with pytest.raises(OSError) as exc, files.written_whole(target) as tmp:
        tmp.write_bytes(b"half")
        raise enospc(tmp)
    assert files.is_disk_full(exc.value)
    assert np.array_equal(np.load(target), np.arange(3)) and temporaries(tmp_path) == []  # the old file stays


def test_a_robot_log_staged_on_a_full_disk_leaves_nothing(tmp_path: Path) -> None:
    """Staged under a temporary name: a copy that meets a full disk is removed, and so is a staged file whose
    write never ran (dropped unplaced)."""
    import gc

    from dogbo.trials.log_results import ScoredLog

    logs = tmp_path / "robot_logs"

    def copy_until_full(out: object) -> None:
        out.write(b"t,com_x\n" * 1000)  # type: ignore[attr-defined]
        raise enospc(out)

    scored = ScoredLog(1, 3, {})
    scored.stage(logs / "trial_1_v3.csv", lambda out: out.write(b"whole"))
    with pytest.raises(OSError):
        try:
            scored.stage(logs / "trial_1_v3_replay.json", copy_until_full)
        except BaseException:
            scored.discard()  # what score_upload does
            raise
    assert list(logs.iterdir()) == []
    dropped = ScoredLog(1, 3, {})
    dropped.stage(logs / "trial_1_v3.csv", lambda out: out.write(b"whole"))
    assert len(temporaries(tmp_path)) == 1
    del dropped
    gc.collect()
    assert list(logs.iterdir()) == []
    placed = ScoredLog(1, 3, {})
    placed.stage(logs / "trial_1_v3.csv", lambda out: out.write(b"whole"))
    placed.place()
    del placed
    gc.collect()
    assert [p.name for p in logs.iterdir()] == ["trial_1_v3.csv"]


def test_the_start_removes_what_earlier_versions_left_half_written(tmp_path: Path) -> None:
    logs, grid = tmp_path / "robot_logs", tmp_path / "grids" / "3"
    logs.mkdir(parents=True)
    grid.mkdir(parents=True)
    left = [logs / ".trial_4_v3.0123abcd.part", grid / "points.11.22.tmp.npy", grid / ".grid.ab.part.npz",
            tmp_path / "previews" / "trial_4.tmp"]
    kept = [logs / "trial_4_v3.csv", grid / "points.npy", tmp_path / "dogbo.sqlite"]
    for p in left + kept:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"x" * 10)
    assert files.remove_temporaries(tmp_path) == 4
    assert [p.exists() for p in left] == [False] * 4 and all(p.exists() for p in kept)


@dataclass
class Offline:
    """What a grid's chunk jobs need of the dispatcher, without Dask: the database, the settings and the result
    writer (its drain thread idle: the tests store results themselves)."""

    settings: Settings
    db: Database
    writer: ResultWriter
    chunks: GridChunkJobs | None = None


@pytest.fixture
def offline(tmp_path: Path) -> Iterator[tuple[Offline, Database, Path]]:
    """The chunk kind's result path without Dask: a migrated database, a real result writer, no pool."""
    data = tmp_path / "data"
    data.mkdir()
    url = f"sqlite:///{data / 'dogbo.sqlite'}"
    upgrade(url)
    db = Database(url)
    writer = ResultWriter(db, settle=lambda *_: None)
    jobs = Offline(Settings(data_dir=data, task_retries=2), db, writer)
    jobs.chunks = GridChunkJobs(jobs)  # type: ignore[arg-type]
    yield jobs, db, data
    writer.close()
    db.dispose()


def _two_chunk_grid(db: Database, data: Path) -> tuple[int, list[int]]:
    with db.session() as s:
        grid = grids.create_grid(s, data, GridCreate(space="raibert5d", size=4, seconds=0.5, variants=0), chunk_size=2)
        ids = [c.id for c in s.query(GridChunk).filter_by(grid_id=grid.id).order_by(GridChunk.index)]
        gid = grid.id
    with db.session() as s:
        grid_chunks.claim_chunks(s, gid, -1, set())
    return gid, ids


def _result(rows: int) -> dict[str, np.ndarray]:
    from dogbo_sim.grid_chunk import COLUMNS

    return {c: np.zeros(rows) for c in COLUMNS}


def _grid(db: Database, gid: int) -> tuple[str, str | None, list[str], list[str]]:
    with db.session(write=False) as s:
        grid = s.get(Grid, gid)
        return (grid.status, grid.error, [c.status for c in grid.chunks], grids.failures(s, grid))


def test_a_chunk_whose_file_cannot_be_written_fails_with_the_reason_and_is_retried(offline, monkeypatch) -> None:
    jobs, db, data = offline
    gid, (first, second) = _two_chunk_grid(db, data)
    real_savez = np.savez

    def savez_on_a_full_disk(file: object, **arrays: object) -> None:
        Path(str(file)).write_bytes(b"PK half a zip")
        raise enospc(file)

    monkeypatch.setattr(np, "savez", savez_on_a_full_disk)
    jobs.chunks.store(first, _result(2), None)
    monkeypatch.setattr(np, "savez", real_savez)
    jobs.chunks.store(second, _result(2), None)
    status, error, chunks, failures = _grid(db, gid)
    assert (status, error, chunks) == ("failed", None, ["failed", "done"])
    assert failures[0].startswith(f"chunk 0: its results could not be written: {FULL_MESSAGE}")
    assert temporaries(data) == []
    with db.session() as s:
        grid_chunks.retry_failed(s, s.get(Grid, gid))
        grid_chunks.claim_chunks(s, gid, -1, set())
    jobs.chunks.store(first, _result(2), None)
    assert _grid(db, gid)[:3] == ("complete", None, ["done", "done"])
    assert np.load(data / "grids" / str(gid) / "grid.npz")["phi"].shape == (4,)


def test_a_grid_whose_table_cannot_be_written_fails_and_a_retry_writes_it(offline, monkeypatch) -> None:
    jobs, db, data = offline
    gid, (first, second) = _two_chunk_grid(db, data)
    jobs.chunks.store(first, _result(2), None)
    real_savez = np.savez

    def savez(file: object, **arrays: object) -> None:
        if "grid" in Path(str(file)).name:
            raise enospc(file)
        real_savez(file, **arrays)

    monkeypatch.setattr(np, "savez", savez)
    jobs.chunks.store(second, _result(2), None)
    status, error, chunks, failures = _grid(db, gid)
    assert (status, chunks) == ("failed", ["done", "done"])  # what is done stays done
    assert error.startswith(f"grid {gid}'s table could not be written: {FULL_MESSAGE}") and failures == [error]
    assert temporaries(data) == []
    monkeypatch.setattr(np, "savez", real_savez)
    with db.session() as s:
        assert grid_chunks.retry_failed(s, s.get(Grid, gid)) == []  # no chunk to run again: the grid's own file
    assert _grid(db, gid)[:2] == ("building", None)
    with db.session(write=False) as s:
        grid = s.get(Grid, gid)
    jobs.chunks._settle_if_idle(grid)  # what the builder does for a grid with no chunk left to run
    assert _grid(db, gid)[:3] == ("complete", None, ["done", "done"])


def test_an_outcome_the_database_cannot_take_is_recorded_once_it_can(offline, monkeypatch) -> None:
    jobs, db, data = offline
    gid, (first, _) = _two_chunk_grid(db, data)
    real_session = db.session
    full = [True]

    @contextlib.contextmanager
    def session(write: bool = True) -> Iterator:
        if write and full[0]:
            raise sqlite_full()
        with real_session(write) as s:
            yield s

    monkeypatch.setattr(db, "session", session)
    jobs.chunks.store(first, _result(2), None)
    assert jobs.writer.unrecorded() == 1 and _grid(db, gid)[2] == ["running", "running"]
    jobs.writer.write_unrecorded()  # still full: it waits
    assert jobs.writer.unrecorded() == 1
    full[0] = False
    jobs.writer.write_unrecorded()
    assert jobs.writer.unrecorded() == 0 and _grid(db, gid)[2] == ["done", "running"]


# -- on a real full disk -----------------------------------------------------------------------------------
@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 40 MB tmpfs mounted for the test (root only), unmounted after."""
    disk = tmp_path / "data"
    disk.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a 40 MB tmpfs needs root; the full-disk logic is tested above with raised errors")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=40m", "tmpfs", str(disk)], capture_output=True,
                          text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip()}); the full-disk logic is tested above with "
                    "raised errors")
    try:
        yield disk
    finally:
        if subprocess.run(["umount", str(disk)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(disk)], check=False)


def fill(disk: Path) -> Path:
    """A filler file that takes every free byte of ``disk`` (checked: not one byte more fits)."""
    filler = disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    try:
        for _ in range(10):
            for block in (1 << 20, 1 << 12, 1):
                with contextlib.suppress(OSError):
                    while os.write(fd, b"\0" * block) == block:
                        pass
            try:
                (disk / "probe").write_bytes(b"x")
            except OSError as exc:
                assert exc.errno == errno.ENOSPC
                (disk / "probe").unlink(missing_ok=True)
                return filler
            (disk / "probe").unlink()
    finally:
        os.close(fd)
    raise AssertionError(f"could not fill {disk}")


def checkpoint(database: Path, mode: str) -> None:
    """A WAL checkpoint from outside the server: TRUNCATE leaves no WAL (a write must grow it), RESTART keeps
    its size for the next writes to reuse."""
    with contextlib.closing(sqlite3.connect(database, timeout=10)) as conn:
        for _ in range(100):
            if conn.execute(f"PRAGMA wal_checkpoint({mode})").fetchone()[0] == 0:
                return
            time.sleep(0.1)
    raise AssertionError(f"the server's readers kept a {mode} checkpoint from finishing")


def listing(disk: Path) -> set[str]:
    return {p.relative_to(disk).as_posix() for p in disk.rglob("*") if p.is_file()}


@pytest.mark.slow
def test_a_full_disk_on_a_real_filesystem(small_disk: Path) -> None:
    from dogbo.trials.robot_logs import write_robot_log
    from dogbo.trials.specs import REPLAY_HZ, trial_spec
    from dogbo_sim.contract import evaluate

    disk = small_disk
    database = disk / "dogbo.sqlite"
    srv = start_server(disk, workers=2, chunk_size=25)
    try:
        h = {"Authorization": f"Bearer {srv.token}"}
        api_url = f"{srv.url}/api/v1"
        with srv.client() as api:
            study = api.create_study({"name": "on a small disk", "space": "raibert5d", "profile": "0.4x10",
                                      "seconds": 6, "grid": {"space": "raibert5d", "size": 48, "seconds": 1.0},
                                      "robot": {"kind": "stand-in"}})
            assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
            (trial,) = api.propose(study.id)
            trial = api.wait_for_preview(trial.id)
            trial = api.start(trial.id, api.approve(trial.id, trial.version).version)
            run = evaluate(trial_spec(api.study(study.id), trial.params, keep_log=True, trajectory_hz=REPLAY_HZ))
            log_csv, replay = write_robot_log(run.log), run.trajectory.model_dump_json()

            def post_log() -> httpx.Response:
                return httpx.post(f"{api_url}/trials/{trial.id}/result/log", headers=h, timeout=60,
                                  data={"version": str(trial.version), "fell": str(run.record.fell).lower()},
                                  files={"file": ("run.csv", log_csv), "replay": ("replay.json", replay.encode())})

            def edit_notes(text: str) -> httpx.Response:
                version = api.trial(trial.id).notes_version
                return httpx.patch(f"{api_url}/trials/{trial.id}/notes", headers=h, timeout=30,
                                   json={"notes": text, "notes_version": version})

            def post_grid(seed: int) -> httpx.Response:
                return httpx.post(f"{api_url}/grids", headers=h, timeout=30,
                                  json={"space": "raibert5d", "size": 48, "seconds": 1.0, "seed": seed})

            # Full to the last byte, the database's WAL emptied: every write needs space it cannot have.
            checkpoint(database, "TRUNCATE")
            before = listing(disk)
            filler = fill(disk)
            for r in (post_log(), edit_notes("written on a full disk"), post_grid(1)):
                assert r.status_code == 507, r.text
                assert r.headers["content-type"] == "application/json"
                assert r.json()["error"].startswith(f"{FULL_MESSAGE} ({disk.resolve()}: 0.0 MB free)")
            assert listing(disk) - {"filler"} == before and temporaries(disk) == []  # no leftovers
            t = api.trial(trial.id)  # reads go on; nothing was written
            assert (t.status, t.version, t.notes) == ("running", trial.version, "")
            assert [g.id for g in api.studies()] == [study.id]

            # Room for the database (its WAL's size, reused) but not one byte for a file: the grid is created, and
            # its build fails on its points file, with the reason.
            filler.unlink()
            for i in range(12):
                assert edit_notes(f"{i}: " + "n" * 9_000).status_code == 200
            checkpoint(database, "RESTART")
            filler = fill(disk)
            r = post_grid(2)
            assert r.status_code == 201, r.text
            grid_id = r.json()["id"]
            failed = api.wait_for_grid(grid_id, timeout=60)
            assert failed.status == "failed"
            assert failed.failures[0].startswith(f"grid {grid_id}'s points file could not be written: {FULL_MESSAGE}")
            assert "No space left on device" in failed.failures[0] and temporaries(disk) == []

            # Space again: the same requests succeed, and the failed grid's retry completes.
            filler.unlink()
            retried = httpx.post(f"{api_url}/grids/{grid_id}/retry", headers=h, timeout=30)
            assert retried.status_code == 200 and retried.json()["status"] == "building", retried.text
            assert api.wait_for_grid(grid_id, timeout=300).status == "complete"
            assert len(api.grid_points(grid_id).phi) == 48
            r = post_log()
            assert r.status_code == 200, r.text
            assert r.json()["status"] == "completed" and r.json()["has_replay"]
            assert edit_notes("written once there was room").status_code == 200
            r = post_grid(3)
            assert r.status_code == 201 and api.wait_for_grid(r.json()["id"], timeout=300).status == "complete"
            assert temporaries(disk) == []
            stem = f"trial_{trial.id}_v{trial.version}"
            assert sorted(p.name for p in (disk / "robot_logs").iterdir()) == [f"{stem}.csv", f"{stem}_replay.json"]
    finally:
        srv.stop()
