"""A data directory is self-contained: rows name their files relative to it, so it serves the same moved,
copied, restored from a backup, or from another working folder; old rows are migrated (0009)."""

from __future__ import annotations

import shutil
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from dogbo.core.db import downgrade, upgrade
from dogbo.robot.stand_in import run_one
from dogbo.testing import RunningServer, start_server

FILE_COLUMNS = (("grids", "path"), ("grid_chunks", "path"), ("trials", "preview_path"), ("trials", "log_path"),
                ("trials", "replay_path"))


def stored_paths(database: Path) -> list[str]:
    with sqlite3.connect(f"file:{database}?mode=ro", uri=True) as db:
        return [row[0] for table, column in FILE_COLUMNS
                for row in db.execute(f"SELECT {column} FROM {table} WHERE {column} IS NOT NULL ORDER BY id")]


def answers(srv: RunningServer, study_id: int, grid_id: int, trial_id: int) -> dict:
    """What the reads that name files answer: the grid's points, a preview, the model, a robot run's replay."""
    h = {"Authorization": f"Bearer {srv.token}"}
    api = f"{srv.url}/api/v1"
    got = {}
    for name, path in (("points", f"/grids/{grid_id}/points"), ("preview", f"/trials/{trial_id}/preview"),
                       ("model", f"/studies/{study_id}/model")):
        r = httpx.get(api + path, headers=h, timeout=120)
        assert r.status_code == 200, (name, r.text)
        got[name] = r.json()
    r = httpx.post(f"{api}/trials/{trial_id}/viewer", params={"source": "robot"}, headers=h, timeout=30)
    assert r.status_code == 200, r.text
    return got


def propose_one(srv: RunningServer, study_id: int) -> dict:
    r = httpx.post(f"{srv.url}/api/v1/studies/{study_id}/proposals", json={"count": 1}, timeout=120,
                   headers={"Authorization": f"Bearer {srv.token}"})
    assert r.status_code == 201, r.text
    return r.json()[0]


def same_model(a: dict, b: dict) -> None:
    assert (a["observations"], a["parameters"], a["points"]) == (b["observations"], b["parameters"], b["points"])
    assert [i["parameter"] for i in a["importance"]] == [i["parameter"] for i in b["importance"]]


def proposed(api, study_id: int, timeout: float = 120.0):  # type: ignore[no-untyped-def]
    """The study's one proposed trial (a completed trial proposes the next by itself, just after it commits)."""
    deadline = time.monotonic() + timeout
    while not (found := [t for t in api.trials(study_id).items if t.status == "proposed"]):
        assert time.monotonic() < deadline, "no proposal came"
        time.sleep(0.2)
    (trial,) = found
    return trial


def dogbo(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dogbo.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.slow
def test_a_data_directory_serves_the_same_moved_and_restored(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    lab, elsewhere, restored = tmp_path / "lab", tmp_path / "elsewhere", tmp_path / "restored"
    for folder in (lab, elsewhere, restored):
        folder.mkdir()
    monkeypatch.chdir(lab)
    srv = start_server(Path("data"), workers=2, chunk_size=25)  # relative, as 'make serve' gives ./data
    try:
        with srv.client() as api:
            study = api.create_study({"name": "moves house", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
                                      "grid": {"space": "raibert5d", "size": 48, "seconds": 1.0},
                                      "robot": {"kind": "stand-in", "perturbed_seed": 2}, "neighbourhood": 0})
            assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
            (first,) = api.propose(study.id)
            api.approve(first.id, api.wait_for_preview(first.id).version)
            assert run_one(api, study.id) == first.id  # the stand-in's log and replay frames
            second = api.wait_for_preview(proposed(api, study.id).id)
            second = api.start(second.id, api.approve(second.id, second.version).version)
            api.post_result(second.id, second.version, fell=True, x_fall=1.2)
            api.wait_for_preview(proposed(api, study.id).id)
        before = answers(srv, study.id, study.grid_id, first.id)
    finally:
        srv.stop()
    paths = stored_paths(lab / "data" / "dogbo.sqlite")
    assert len(paths) >= 1 + 2 + 3 + 1 + 1  # the grid, its chunks, three previews, a log, a replay
    assert all(not p.startswith(("/", "data/")) for p in paths), paths  # relative to the data directory
    assert {p.split("/")[0] for p in paths} == {"grids", "previews", "robot_logs"}

    # Moved, and served from another folder by a relative path: the same answers.
    shutil.move(lab / "data", elsewhere / "moved")
    monkeypatch.chdir(restored)
    srv = start_server(Path("../elsewhere/moved"), workers=2, chunk_size=25)
    try:
        moved = answers(srv, study.id, study.grid_id, first.id)
        assert moved["points"] == before["points"] and moved["preview"] == before["preview"]
        same_model(moved["model"], before["model"])
        # A backup while it serves, through the command line, from yet another folder.
        done = dogbo("backup", str(tmp_path / "lab.tar.gz"), "--data-dir", str(elsewhere / "moved"), cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        assert "wrote" in done.stdout and "backup" in done.stderr  # the summary, and the progress bar
        assert propose_one(srv, study.id)["status"] == "proposed"  # proposals read the grid's table
    finally:
        srv.stop()

    # Restored into a new folder and served from there: the same answers again.
    target = restored / "data"
    done = dogbo("restore", str(tmp_path / "lab.tar.gz"), "--data-dir", str(target), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    refused = dogbo("restore", str(tmp_path / "lab.tar.gz"), "--data-dir", str(target), cwd=tmp_path)
    assert refused.returncode == 2 and "is not empty" in refused.stderr and "--force" in refused.stderr
    assert sorted(p.name for p in target.iterdir()) == ["dogbo.sqlite", "grids", "previews", "robot_logs"]
    srv = start_server(target, workers=2, chunk_size=25)
    try:
        back = answers(srv, study.id, study.grid_id, first.id)
        assert back["points"] == before["points"] and back["preview"] == before["preview"]
        same_model(back["model"], before["model"])
        assert propose_one(srv, study.id)["status"] == "proposed"
    finally:
        srv.stop()


def test_old_rows_are_migrated_to_paths_relative_to_the_data_directory(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    """Absolute paths inside the data directory, paths relative to the folder the server ran from, and paths of a
    data directory since moved, all become relative to it; a downgrade makes them absolute again."""
    work = tmp_path / "lab"
    data = work / "data"
    data.mkdir(parents=True)
    monkeypatch.chdir(work)
    url = "sqlite:///data/dogbo.sqlite"  # as 'make serve' names it: relative to the folder it runs from
    upgrade(url, "0008")
    with sqlite3.connect(data / "dogbo.sqlite") as conn:
        conn.execute("INSERT INTO studies (id, name, space, safe_lower, safe_upper, profile, seconds, cost_kind, "
                     "kernel, acquisition, hyper_policy, hyper_threshold, initial_random, neighbourhood, seed, "
                     "robot, trial_budget, status, created_at, version) VALUES (1, 's', 'raibert5d', '[]', '[]', "
                     "'p', 1, 'hardware', 'se', 'log_ei', 'fixed', 50, 0, 0, 0, '{}', 5, 'active', "
                     "'2024-01-01 00:00:00', 1)")
        conn.execute("INSERT INTO grids (id, space, size, seed, seconds, profile, variant, chunk_size, status, path, "
                     "created_at) VALUES (1, 'raibert5d', 2, 0, 1, 'p', '{}', 1, 'complete', ?, '2024-01-01')",
                     (str(data / "grids" / "1" / "grid.npz"),))
        for i, path in enumerate(["data/grids/1/chunk_000000.npz", "/old/disk/data/grids/1/chunk_000001.npz"]):
            conn.execute('INSERT INTO grid_chunks (grid_id, "index", start, stop, status, attempts, path, updated_at) '
                         "VALUES (1, ?, ?, ?, 'done', 1, ?, '2024-01-01')", (i, i, i + 1, path))
        conn.execute("INSERT INTO trials (id, study_id, number, params, origin, status, proposal, preview_status, "
                     "preview_path, log_path, replay_path, notes, notes_version, created_at, version) VALUES "
                     "(1, 1, 1, '[]', 'manual', 'completed', '{}', 'done', ?, 'data/robot_logs/trial_1_v4.csv', "
                     "NULL, '', 1, '2024-01-01', 5)", (str(data / "previews" / "trial_1.json"),))
    upgrade(url)
    assert stored_paths(data / "dogbo.sqlite") == ["grids/1/grid.npz", "grids/1/chunk_000000.npz",
                                                   "grids/1/chunk_000001.npz", "previews/trial_1.json",
                                                   "robot_logs/trial_1_v4.csv"]
    downgrade(url, "0008")
    absolute = str(data.resolve())
    assert stored_paths(data / "dogbo.sqlite") == [f"{absolute}/{p}" for p in (
        "grids/1/grid.npz", "grids/1/chunk_000000.npz", "grids/1/chunk_000001.npz", "previews/trial_1.json",
        "robot_logs/trial_1_v4.csv")]
    upgrade(url)
    assert stored_paths(data / "dogbo.sqlite")[0] == "grids/1/grid.npz"


def test_a_restore_refuses_what_is_no_backup_and_keeps_the_folder_as_it_was(tmp_path: Path) -> None:
    from dogbo.backup import BackupError, backup, restore

    data = tmp_path / "data"
    data.mkdir()
    upgrade(f"sqlite:///{data / 'dogbo.sqlite'}")
    (data / "grids" / "1").mkdir(parents=True)
    (data / "grids" / "1" / "points.npy").write_bytes(b"p" * 1000)
    (data / "grids" / "1" / ".points.0a1b.part.npy").write_bytes(b"half")  # a temporary: not backed up
    (data / "stray.txt").write_text("not the service's")
    summary = backup(data, tmp_path / "b.tar", progress=False)
    assert summary.files == 1 and summary.bytes == (data / "dogbo.sqlite").stat().st_size + 1000
    import tarfile

    with tarfile.open(tmp_path / "b.tar") as tar:
        assert sorted(tar.getnames()) == ["dogbo-backup.json", "dogbo.sqlite", "grids/1/points.npy"]

    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("mine")
    with pytest.raises(BackupError, match="is not empty"):
        restore(tmp_path / "b.tar", other, progress=False)
    (tmp_path / "bad.tar").write_bytes(b"not a tar")
    with pytest.raises(BackupError, match="is not a backup"):
        restore(tmp_path / "bad.tar", other, force=True, progress=False)
    with tarfile.open(tmp_path / "evil.tar", "w") as tar:
        tar.add(tmp_path / "b.tar", arcname="dogbo.sqlite")
        tar.add(tmp_path / "b.tar", arcname="dogbo-backup.json")
        tar.add(data / "stray.txt", arcname="../escape.txt")
    with pytest.raises(BackupError, match=r"holds what a backup does not: \.\./escape\.txt"):
        restore(tmp_path / "evil.tar", other, force=True, progress=False)
    assert [p.name for p in other.iterdir()] == ["keep.txt"]  # untouched by each refusal
    restore(tmp_path / "b.tar", other, force=True, progress=False)
    assert sorted(p.name for p in other.iterdir()) == ["dogbo.sqlite", "grids"]
    assert (other / "grids" / "1" / "points.npy").read_bytes() == b"p" * 1000
    assert not (tmp_path / ".other.restore-").exists() and len(list(tmp_path.glob(".*"))) == 0
