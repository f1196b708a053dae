"""At the robot's computer: follow a study's running trial and upload the log its run leaves in a folder.

The rules, so that a log is never uploaded twice or to the wrong trial:

- a file belongs to the trial that was running when the watcher first saw it (it asks the server, then
  lists the folder): one that appeared while no trial ran, or that was already there when the watcher
  started, is never uploaded; nor one first seen while another trial ran;
- a file is closed once its size and modification time have not changed for ``settle`` seconds; of a
  trial's closed files the newest is uploaded (the others are left, and said so);
- every uploaded file's SHA-256 is kept in ``.dogbo-watch.json`` in the folder (with its trial): the same
  content is never uploaded again, under any name, after a restart too;
- with ``confirm`` the operator says yes or no before each upload (no: the file is never offered again);
- a refused upload (4xx: a bad log) is reported and not retried, so the operator drops a fixed file; an
  unreachable server (or a 5xx) is retried with backoff (1 s doubling to 30 s), the watcher never exits on it.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from dogbo.client import ApiError, DogboClient
from dogbo.statuses import TrialStatus
from dogbo.trials.schemas import TrialOut

STATE_FILE = ".dogbo-watch.json"
BACKOFF_MAX_S = 30.0


@dataclass
class Upload:
    file: str
    trial: TrialOut  # the trial as the server answered the upload: its cost, phi_hw


@dataclass
class _Seen:
    trial_id: int | None  # the trial running when it was first seen
    size: int
    mtime_ns: int
    stable_since: float


@dataclass
class LogWatcher:
    api: DogboClient
    study_id: int
    folder: Path
    confirm: Callable[[TrialOut, Path], bool] | None = None
    say: Callable[[str], None] = print
    poll: float = 1.0
    settle: float = 2.0
    _seen: dict[str, _Seen] = field(default_factory=dict)
    _state: dict[str, Any] = field(default_factory=dict)
    _announced: int | None = None

    def __post_init__(self) -> None:
        self.folder = Path(self.folder)
        path = self.folder / STATE_FILE
        self._state = json.loads(path.read_text()) if path.exists() else {}
        self._state.setdefault("uploaded", {})
        self._state.setdefault("refused", {})
        # What is there already was not made by a trial the watcher saw run: never uploaded.
        for name, (size, mtime) in self._listing().items():
            self._seen[name] = _Seen(None, size, mtime, time.monotonic())

    def run(self, max_uploads: int | None = None, until: Callable[[], bool] | None = None) -> list[Upload]:
        """Watch until ``max_uploads`` logs were uploaded (forever without), or ``until()`` says stop."""
        done: list[Upload] = []
        delay = 1.0
        while (max_uploads is None or len(done) < max_uploads) and not (until and until()):
            try:
                upload = self.step()
                delay = 1.0
            except (httpx.TransportError, _ServerBusyError) as exc:
                self.say(f"the server is unreachable or failing ({exc}); retrying in {delay:g} s")
                time.sleep(delay)
                delay = min(2 * delay, BACKOFF_MAX_S)
                continue
            if upload is not None:
                done.append(upload)
            else:
                time.sleep(self.poll)
        return done

    def step(self) -> Upload | None:
        """One look: the running trial, then the folder; uploads at most one file."""
        trial = self._running()
        now = time.monotonic()
        for name, (size, mtime) in self._listing().items():
            seen = self._seen.get(name)
            if seen is None:
                self._seen[name] = _Seen(trial.id if trial else None, size, mtime, now)
                if trial is None:
                    self.say(f"{name} appeared while no trial of study {self.study_id} runs: it will not be uploaded")
            elif (seen.size, seen.mtime_ns) != (size, mtime):
                seen.size, seen.mtime_ns, seen.stable_since = size, mtime, now
        if trial is None:
            return None
        if self._announced != trial.id:
            self._announced = trial.id
            self.say(f"trial {trial.id} (#{trial.number} of study {self.study_id}) is running: waiting for its log "
                     f"in {self.folder}")
        mine = [n for n, s in self._seen.items() if s.trial_id == trial.id and (self.folder / n).exists()
                and n not in self._state["refused"] and now - s.stable_since >= self.settle]
        for name in sorted(mine, key=lambda n: self._seen[n].mtime_ns, reverse=True):
            if (upload := self._offer(trial, name)) is not None:
                return upload
        return None

    def _offer(self, trial: TrialOut, name: str) -> Upload | None:
        path = self.folder / name
        data = path.read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        if digest in self._state["uploaded"]:
            before = self._state["uploaded"][digest]
            self._refuse(name, f"same content as {before['file']}, uploaded to trial {before['trial']}")
            return None
        if self.confirm is not None and not self.confirm(trial, path):
            self._refuse(name, "the operator declined it")
            return None
        self.say(f"uploading {name} to trial {trial.id} (#{trial.number} of study {self.study_id})")
        try:
            scored = self.api.post_log(trial.id, trial.version, data, filename=name)
        except ApiError as exc:
            if exc.status >= 500:
                raise _ServerBusyError(exc.message) from None
            self._refuse(name, f"the server refused it: {exc.message}")
            return None
        self._state["uploaded"][digest] = {"file": name, "trial": trial.id}
        self._save()
        for other in (n for n, s in self._seen.items() if s.trial_id == trial.id and n != name):
            self._seen[other].trial_id = -1  # the trial has its log: the rest stay where they are
            self.say(f"{other} is not uploaded: {name} is trial {trial.id}'s newest log")
        self.say(f"trial {trial.id} scored from {name}: cost {_number(scored.cost)}, phi_hw {_number(scored.phi_hw)}"
                 f", {'fell' if scored.fell else 'walked'}")
        return Upload(name, scored)

    def _refuse(self, name: str, why: str) -> None:
        self._state["refused"][name] = why
        self._save()
        self.say(f"{name} is not uploaded: {why}")

    def _running(self) -> TrialOut | None:
        try:
            page = self.api.trials(self.study_id, status=TrialStatus.RUNNING, limit=2)
        except ApiError as exc:
            if exc.status >= 500:
                raise _ServerBusyError(exc.message) from None
            raise
        if len(page.items) > 1:
            self.say(f"study {self.study_id} has {page.total} running trials; the watcher follows one at a time: "
                     "waiting until only one runs")
            return None
        return page.items[0] if page.items else None

    def _listing(self) -> dict[str, tuple[int, int]]:
        out = {}
        for entry in os.scandir(self.folder):
            if entry.is_file() and not entry.name.startswith(".") and not entry.name.endswith((".part", ".tmp")):
                st = entry.stat()
                out[entry.name] = (st.st_size, st.st_mtime_ns)
        return out

    def _save(self) -> None:
        path = self.folder / STATE_FILE
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self._state, indent=1))
        os.replace(tmp, path)


class _ServerBusyError(RuntimeError):
    """A 5xx: the server is there but cannot take it now; retried like a dropped connection."""


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"
