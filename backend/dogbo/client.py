"""A typed Python client for lab scripts, the stand-in robot and the tests.

    from dogbo.client import DogboClient
    with DogboClient("http://127.0.0.1:8000", token) as api:
        study = api.create_study({"name": "5-D", "space": "raibert5d", "grid": {"space": "raibert5d", "size": 2000}})
        for trial in api.trials(study.id, status="approved").items: ...
"""

from __future__ import annotations

import json
import os
import ssl
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

import httpx

from dogbo.grids.schemas import GridOut, GridPoints
from dogbo.statuses import GridStatus, PreviewStatus, SearchStatus, TrialAction
from dogbo.studies.schemas import LogMappingOut, StudyOut
from dogbo.trials.log_formats.check import LogCheck
from dogbo.trials.schemas import TrialOut, TrialPage

if TYPE_CHECKING:
    from dogbo.robot.watch import Upload


class ApiError(RuntimeError):
    """The server refused a request; ``status`` and the server's message say why."""

    def __init__(self, status: int, message: str, body: dict) -> None:
        super().__init__(f"{status}: {message}")
        self.status = status
        self.message = message
        self.body = body


DEFAULT_URL = "http://127.0.0.1:8000"
# How often a request the server answered 503 (too many writes at once) is sent again, after its Retry-After.
BUSY_RETRIES = 10


class DogboClient:
    def __init__(self, base_url: str, token: str, timeout: float = 30.0, verify: str | bool = True) -> None:
        """``verify``: for an https server, the CA file that signed its certificate (e.g. the ca.pem of
        'dogbo tls-certs'), or True for the system's CAs."""
        tls = ssl.create_default_context(cafile=verify) if isinstance(verify, str) else verify
        self.http = httpx.Client(base_url=base_url.rstrip("/") + "/api/v1", timeout=timeout, verify=tls,
                                 headers={"Authorization": f"Bearer {token}"})

    @classmethod
    def from_env(cls, **kwargs: Any) -> DogboClient:
        """The server at ``DOGBO_URL`` (default http://127.0.0.1:8000) with the token in ``DOGBO_TOKEN``, as the
        ``dogbo study`` and ``dogbo trial`` commands read them; ``kwargs`` go to the constructor."""
        token = os.environ.get("DOGBO_TOKEN")
        if not token:
            raise ValueError("DOGBO_TOKEN is not set: export a token ('dogbo token --role operator' prints one)")
        return cls(os.environ.get("DOGBO_URL") or DEFAULT_URL, token, **kwargs)

    def close(self) -> None:
        self.http.close()

    def __enter__(self) -> DogboClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _call(self, method: str, path: str, **kwargs: Any) -> Any:
        for _ in range(BUSY_RETRIES):
            response = self.http.request(method, path, **kwargs)
            # A busy server stored nothing of a 503: wait as it asks and send the same request again.
            if response.status_code != 503 or "retry-after" not in response.headers:
                break
            time.sleep(min(float(response.headers["retry-after"]), 30.0))
        self._raise_for(response)
        return response.json()

    @staticmethod
    def _raise_for(response: httpx.Response) -> None:
        if response.status_code >= 400:
            try:
                body = response.json()
            except ValueError:
                body = {"error": response.text}
            raise ApiError(response.status_code, str(body.get("error", body)), body)

    # studies and grids
    def create_study(self, spec: dict) -> StudyOut:
        return StudyOut.model_validate(self._call("POST", "/studies", json=spec))

    def study(self, study_id: int) -> StudyOut:
        return StudyOut.model_validate(self._call("GET", f"/studies/{study_id}"))

    def studies(self, include_archived: bool = False) -> list[StudyOut]:
        params = {"include_archived": "true"} if include_archived else {}
        return [StudyOut.model_validate(s) for s in self._call("GET", "/studies", params=params)]

    def copy_study(self, study_id: int, name: str) -> StudyOut:
        """A new study with this one's settings (same grid, same known controllers), no trials."""
        return StudyOut.model_validate(self._call("POST", f"/studies/{study_id}/copy", json={"name": name}))

    def set_study_status(self, study_id: int, status: str, version: int) -> StudyOut:
        return StudyOut.model_validate(self._call("POST", f"/studies/{study_id}/status",
                                                  json={"status": status, "version": version}))

    def set_fall_risk(self, study_id: int, fall_risk: float, version: int) -> StudyOut:
        """The predicted fall probability the study's next proposals may carry (0.1: at least 90% to walk)."""
        return StudyOut.model_validate(self._call("POST", f"/studies/{study_id}/fall-risk",
                                                  json={"fall_risk": fall_risk, "version": version}))

    def log_mapping(self, study_id: int) -> LogMappingOut:
        """Where each scored column is in the study's robot's bags and .mat files (the default without one)."""
        return LogMappingOut.model_validate(self._call("GET", f"/studies/{study_id}/log-mapping"))

    def set_log_mapping(self, study_id: int, mapping: dict | None, version: int, sample: bytes | None = None,
                        sample_name: str = "sample-log") -> LogMappingOut:
        """Save the study's log mapping (None: back to the default), tried first on ``sample`` if given (a 422
        with the report, nothing saved, if the mapping does not read it)."""
        data = {"mapping": json.dumps(mapping), "version": str(version)}
        files = {"sample": (sample_name, sample, "application/octet-stream")} if sample is not None else None
        return LogMappingOut.model_validate(self._call("PUT", f"/studies/{study_id}/log-mapping", data=data,
                                                       files=files))

    def check_log_mapping(self, study_id: int, sample: bytes, mapping: dict | None = None,
                          sample_name: str = "sample-log") -> LogCheck:
        """What a mapping (the study's, or ``mapping``) finds in a sample log; changes nothing."""
        data = {"mapping": json.dumps(mapping)} if mapping is not None else {}
        return LogCheck.model_validate(self._call("POST", f"/studies/{study_id}/log-mapping/check", data=data,
                                                  files={"sample": (sample_name, sample, "application/octet-stream")}))

    def watch_logs(self, study_id: int, folder: str | os.PathLike, max_uploads: int | None = None,
                   confirm: Callable[[TrialOut, Path], bool] | None = None, say: Callable[[str], None] = print,
                   poll: float = 1.0, settle: float = 2.0) -> list[Upload]:
        """At the robot: upload each log that appears in ``folder`` to the study's trial running then, once the
        file is closed (``dogbo.robot.watch`` has the rules); returns after ``max_uploads`` (None: never)."""
        from dogbo.robot.watch import LogWatcher

        return LogWatcher(self, study_id, Path(folder), confirm=confirm, say=say, poll=poll,
                          settle=settle).run(max_uploads)

    def create_grid(self, spec: dict) -> GridOut:
        return GridOut.model_validate(self._call("POST", "/grids", json=spec))

    def grid(self, grid_id: int) -> GridOut:
        return GridOut.model_validate(self._call("GET", f"/grids/{grid_id}"))

    def grid_points(self, grid_id: int, indices: list[int] | None = None) -> GridPoints:
        params = {"indices": ",".join(map(str, indices))} if indices else {}
        return GridPoints.model_validate(self._call("GET", f"/grids/{grid_id}/points", params=params))

    def wait_for_grid(self, grid_id: int, timeout: float = 600.0, poll: float = 0.5,
                      on_progress: Callable[[GridOut], None] | None = None) -> GridOut:
        """Wait until the grid is no longer building; ``on_progress`` sees each poll's grid."""
        deadline = time.monotonic() + timeout
        while True:
            grid = self.grid(grid_id)
            if on_progress is not None:
                on_progress(grid)
            if grid.status != GridStatus.BUILDING:
                return grid
            if time.monotonic() > deadline:
                raise TimeoutError(f"grid {grid_id} still building after {timeout} s ({grid.progress})")
            time.sleep(poll)

    # trials
    def trials(self, study_id: int, status: str | None = None, order: str = "number", limit: int = 100,
               offset: int = 0, origin: str | None = None, outcome: str | None = None,
               notes: str | None = None) -> TrialPage:
        """A page of the study's trials: ``order`` as the endpoint takes it (``cost``, ``-p_walk``, ``param:3``...),
        filtered by comma-separated statuses, origins, outcomes (walked, fell, unscored) and text in the notes."""
        params: dict[str, Any] = {"order": order, "limit": limit, "offset": offset}
        for name, value in (("status", status), ("origin", origin), ("outcome", outcome), ("notes", notes)):
            if value:
                params[name] = value
        return TrialPage.model_validate(self._call("GET", f"/studies/{study_id}/trials", params=params))

    def trial(self, trial_id: int) -> TrialOut:
        return TrialOut.model_validate(self._call("GET", f"/trials/{trial_id}"))

    def export(self, study_id: int, format: str = "csv") -> bytes:
        """Every trial of the study as the server exports it: CSV (a column per parameter) or JSON."""
        response = self.http.get(f"/studies/{study_id}/export", params={"format": format})
        self._raise_for(response)
        return response.content

    def report(self, study_id: int) -> str:
        """The study's report, one self-contained HTML page (as the study page shows it)."""
        response = self.http.get(f"/studies/{study_id}/report")
        self._raise_for(response)
        return response.text

    def propose(self, study_id: int, count: int = 1) -> list[TrialOut]:
        return [TrialOut.model_validate(t) for t in self._call("POST", f"/studies/{study_id}/proposals",
                                                                json={"count": count})]

    def add_manual_trial(self, study_id: int, params: list[float], notes: str = "") -> TrialOut:
        return TrialOut.model_validate(self._call("POST", f"/studies/{study_id}/trials",
                                                  json={"params": params, "notes": notes}))

    def preview(self, trial_id: int) -> dict:
        return self._call("GET", f"/trials/{trial_id}/preview")

    def wait_for_searches(self, study_id: int, timeout: float = 1800.0, poll: float = 1.0) -> list[TrialOut]:
        """Wait until the simulator's search around each baseline of the study (and around a cold study's first
        walker) has finished (done or failed; proposals wait for it); returns the trials searched around."""
        deadline = time.monotonic() + timeout
        while True:
            bases = [t for t in self.trials(study_id, limit=1000).items if "neighbourhood" in t.proposal]
            if all(t.proposal.get("neighbourhood", {}).get("status") != SearchStatus.PENDING for t in bases):
                return bases
            if time.monotonic() > deadline:
                raise TimeoutError(f"the neighbourhood searches of study {study_id} are not done after {timeout} s")
            time.sleep(poll)

    def wait_for_preview(self, trial_id: int, timeout: float = 300.0, poll: float = 0.3) -> TrialOut:
        deadline = time.monotonic() + timeout
        while True:
            trial = self.trial(trial_id)
            if trial.preview_status in (PreviewStatus.DONE, PreviewStatus.FAILED):
                return trial
            if time.monotonic() > deadline:
                raise TimeoutError(f"preview of trial {trial_id} not done after {timeout} s")
            time.sleep(poll)

    def _act(self, trial_id: int, action: str, **body: Any) -> TrialOut:
        return TrialOut.model_validate(self._call("POST", f"/trials/{trial_id}/{action}", json=body))

    def approve(self, trial_id: int, version: int) -> TrialOut:
        return self._act(trial_id, TrialAction.APPROVE, version=version)

    def reject(self, trial_id: int, version: int, reason: str) -> TrialOut:
        return self._act(trial_id, TrialAction.REJECT, version=version, reason=reason)

    def start(self, trial_id: int, version: int) -> TrialOut:
        return self._act(trial_id, TrialAction.START, version=version)

    def abort(self, trial_id: int, version: int, reason: str, outcome: str, x_fall: float | None = None) -> TrialOut:
        return self._act(trial_id, TrialAction.ABORT, version=version, reason=reason, outcome=outcome, x_fall=x_fall)

    def fail(self, trial_id: int, version: int, reason: str) -> TrialOut:
        return self._act(trial_id, TrialAction.FAIL, version=version, reason=reason)

    def retry(self, trial_id: int, version: int) -> TrialOut:
        return self._act(trial_id, TrialAction.RETRY, version=version)

    def post_result(self, trial_id: int, version: int, fell: bool, x_fall: float | None = None,
                    step_speeds: list[float] | None = None, notes: str | None = None) -> TrialOut:
        return self._act(trial_id, "result", version=version, fell=fell, x_fall=x_fall,
                         step_speeds=step_speeds or [], notes=notes)

    def post_log(self, trial_id: int, version: int, csv_bytes: bytes | BinaryIO, fell: bool | None = None,
                 replay_json: str | None = None, filename: str = "robot_log.csv") -> TrialOut:
        """Score a running trial from its log: the CSV, a ROS 2 bag (.mcap, .db3) or a .mat file, as bytes or an
        open file (the server tells the format from the content; ``filename`` only names it)."""
        data: dict[str, Any] = {"version": str(version)}
        if fell is not None:
            data["fell"] = "true" if fell else "false"
        files: dict[str, Any] = {"file": (filename, csv_bytes, "application/octet-stream")}
        if replay_json is not None:
            files["replay"] = ("replay.json", replay_json.encode(), "application/json")
        return TrialOut.model_validate(self._call("POST", f"/trials/{trial_id}/result/log", data=data, files=files))

    def set_exclusion(self, trial_id: int, version: int, excluded: bool, reason: str) -> TrialOut:
        """Exclude a scored trial from the model (or include it again: how a flagged result is accepted)."""
        return self._act(trial_id, "exclusion", version=version, excluded=excluded, reason=reason)

    def update_notes(self, trial_id: int, notes: str, notes_version: int) -> TrialOut:
        return TrialOut.model_validate(self._call("PATCH", f"/trials/{trial_id}/notes",
                                                  json={"notes": notes, "notes_version": notes_version}))

    def jobs(self, study_id: int | None = None) -> dict:
        """The workers and the jobs by kind and status: every study's, or one study's."""
        return self._call("GET", "/jobs" if study_id is None else f"/studies/{study_id}/jobs")

    def audit(self, entity: str | None = None, entity_id: int | None = None) -> list[dict]:
        params: dict[str, Any] = {}
        if entity:
            params["entity"] = entity
        if entity_id is not None:
            params["entity_id"] = entity_id
        return self._call("GET", "/audit", params=params)
