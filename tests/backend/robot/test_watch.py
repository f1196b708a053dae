"""``dogbo trial watch`` against a real server: logs dropped into a folder score the running trial, once each.

The watcher reaches the server through a TCP relay that the test closes and opens again: it starts with
the relay closed (the server unreachable, as if the watcher started first), and the relay drops while a log
waits to go. The watcher is the real command in a subprocess.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from dogbo.trials.log_formats import write_log
from dogbo_sim.contract import JobSpec, evaluate

pytestmark = pytest.mark.slow


class Relay:
    """Forwards a local port to the server while open; closing it refuses and cuts every connection."""

    def __init__(self, target: tuple[str, int]) -> None:
        self.target = target
        probe = socket.socket()
        probe.bind(("127.0.0.1", 0))
        self.port = probe.getsockname()[1]
        probe.close()
        self._listener: socket.socket | None = None
        self._open: list[socket.socket] = []

    def open(self) -> None:
        self._listener = socket.create_server(("127.0.0.1", self.port), reuse_port=False)
        threading.Thread(target=self._accept, args=(self._listener,), daemon=True).start()

    def close(self) -> None:
        if self._listener is not None:
            with contextlib.suppress(OSError):  # wakes the thread blocked in accept (close alone would not)
                self._listener.shutdown(socket.SHUT_RDWR)
            self._listener.close()
            self._listener = None
        for s in self._open:
            with contextlib.suppress(OSError):
                s.shutdown(socket.SHUT_RDWR)
            s.close()
        self._open.clear()

    def _accept(self, listener: socket.socket) -> None:
        while True:
            try:
                client, _ = listener.accept()
            except OSError:
                return
            upstream = socket.create_connection(self.target)
            self._open += [client, upstream]
            for a, b in ((client, upstream), (upstream, client)):
                threading.Thread(target=self._pipe, args=(a, b), daemon=True).start()

    @staticmethod
    def _pipe(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(65536):
                dst.sendall(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                with contextlib.suppress(OSError):
                    s.shutdown(socket.SHUT_RDWR)


class Watcher:
    """The command's output, line by line, as it comes."""

    def __init__(self, args: list[str], env: dict[str, str]) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "dogbo.cli", *args], env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_for(self, text: str, timeout: float = 120.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.5)
            except queue.Empty:
                continue
            self.seen.append(line)
            if text in line:
                return line
        raise AssertionError(f"no {text!r} from the watcher in {timeout} s; it said:\n" + "\n".join(self.seen))


def _drop(folder: Path, name: str, data: bytes) -> None:
    """A log written as a robot does: in pieces, over about a second (the watcher must wait for its end)."""
    path = folder / name
    with path.open("wb") as out:
        for i in range(0, len(data), len(data) // 4 + 1):
            out.write(data[i:i + len(data) // 4 + 1])
            out.flush()
            time.sleep(0.3)


def test_three_trials_in_a_row_scored_from_a_folder(server, ready_study, tmp_path):
    run = evaluate(JobSpec(space="raibert5d", profile="0.4x10", seconds=6, keep_log=True))
    logs = [("run1.mcap", write_log(run.log, "mcap")), ("run2.mat", write_log(run.log, "mat5")),
            ("run3.csv", write_log(run.log, "csv"))]
    with server.client() as api:
        study = api.create_study({"name": "watched folder", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
                                  "grid_id": ready_study["grid_id"], "trial_budget": 200, "neighbourhood": 0})
    folder = tmp_path / "logs"
    folder.mkdir()
    (folder / "old.csv").write_bytes(logs[2][1])  # there before the watcher: never uploaded
    host, port = server.url.removeprefix("http://").split(":")
    relay = Relay((host, int(port)))
    env = {**os.environ, "DOGBO_URL": f"http://127.0.0.1:{relay.port}", "DOGBO_TOKEN": server.token}
    watcher = Watcher(["trial", "watch", str(folder), "--study", str(study.id), "--settle", "1", "--poll", "0.3",
                       "--max-uploads", "3"], env)
    try:
        watcher.wait_for("the server is unreachable")  # started before the server could be reached: it waits
        relay.open()
        _drop(folder, "between.csv", logs[0][1][:1000] + b"no trial runs")  # while no trial runs
        watcher.wait_for("between.csv appeared while no trial of study")
        scored = []
        for i, (name, data) in enumerate(logs):
            with server.client() as api:
                t = api.add_manual_trial(study.id, [0.5, 0.3, 0.0, -1000, -150])
                t = api.start(t.id, api.approve(t.id, t.version).version)
            watcher.wait_for(f"trial {t.id} (#{t.number} of study {study.id}) is running")
            if i == 1:
                relay.close()  # the network drops while the log is written
                _drop(folder, name, data)
                watcher.wait_for("the server is unreachable")
                relay.open()
            else:
                if i == 2:  # the first log again under another name: its content went already
                    _drop(folder, "copy-of-run1.mcap", logs[0][1])
                    watcher.wait_for("copy-of-run1.mcap is not uploaded: same content as run1.mcap, uploaded to "
                                     f"trial {scored[0][0]}")
                _drop(folder, name, data)
            line = watcher.wait_for(f"trial {t.id} scored from {name}: cost ")
            scored.append((t.id, line))
        assert watcher.proc.wait(timeout=30) == 0
    finally:
        relay.close()
        if watcher.proc.poll() is None:
            watcher.proc.kill()
    with server.client() as api:
        trials = api.trials(study.id, status="completed").items
        assert sorted(t.id for t in trials) == sorted(tid for tid, _ in scored)
        for t in trials:
            assert t.result_source == "log" and t.fell is False
            assert t.cost == pytest.approx(trials[0].cost, abs=1e-3)  # the same run in three formats
    stored = [next((server.data_dir / "robot_logs").glob(f"trial_{tid}_v*.*")).suffix for tid, _ in scored]
    assert stored == [".mcap", ".mat", ".csv"]
    uploads = [line for line in watcher.seen if line.startswith("uploading ")]
    assert [u.split()[1] for u in uploads] == ["run1.mcap", "run2.mat", "run3.csv"]  # never old.csv, between.csv
    state = json.loads((folder / ".dogbo-watch.json").read_text())
    assert sorted(u["file"] for u in state["uploaded"].values()) == ["run1.mcap", "run2.mat", "run3.csv"]
    assert "copy-of-run1.mcap" in state["refused"]


def test_from_python_the_operator_declines_a_log_and_takes_the_next(server, ready_study, tmp_path):
    """``DogboClient.watch_logs`` with ``confirm``: a declined file is never offered again; the next one goes."""
    run = evaluate(JobSpec(space="raibert5d", profile="0.4x10", seconds=6, keep_log=True))
    with server.client() as api:
        study = api.create_study({"name": "watched with confirmation", "space": "raibert5d", "profile": "0.4x10",
                                  "seconds": 6, "grid_id": ready_study["grid_id"], "trial_budget": 200,
                                  "neighbourhood": 0})
        t = api.add_manual_trial(study.id, [0.5, 0.3, 0.0, -1000, -150])
        t = api.start(t.id, api.approve(t.id, t.version).version)
    asked: list[tuple[int, str]] = []
    said: list[str] = []
    uploads: list = []

    def confirm(trial, path: Path) -> bool:
        asked.append((trial.id, path.name))
        return path.name != "wrong.csv"

    def said_so(text: str) -> None:
        deadline = time.monotonic() + 60
        while not any(text in line for line in said):
            assert time.monotonic() < deadline, said
            time.sleep(0.1)

    with server.client() as api:
        watcher = threading.Thread(target=lambda: uploads.extend(api.watch_logs(
            study.id, tmp_path, max_uploads=1, confirm=confirm, say=said.append, poll=0.2, settle=0.5)))
        watcher.start()
        said_so(f"trial {t.id} (#{t.number} of study {study.id}) is running")
        (tmp_path / "wrong.csv").write_bytes(write_log(run.log, "csv"))
        said_so("wrong.csv is not uploaded: the operator declined it")
        (tmp_path / "right.db3").write_bytes(write_log(run.log, "sqlite3"))
        watcher.join(timeout=120)
    assert not watcher.is_alive() and asked == [(t.id, "wrong.csv"), (t.id, "right.db3")]
    assert [u.file for u in uploads] == ["right.db3"] and uploads[0].trial.id == t.id
    assert uploads[0].trial.status == "completed" and uploads[0].trial.cost == pytest.approx(run.costs.hardware,
                                                                                              abs=1e-6)
    assert json.loads((tmp_path / ".dogbo-watch.json").read_text())["refused"] == {
        "wrong.csv": "the operator declined it"}
