"""A trial scored from the robot's log, in two phases so that no upload holds the write lock.

``score_upload`` reads the trial (a read session), parses and scores the log, and stages its files under
unique names; none of that blocks another writer, however large the log. ``complete_with_log`` then makes
the short write: the versioned transition, the staged files moved into place, the next proposal. Of two
uploads for one version, the loser's staged files are discarded, so the winner's stay.
"""

from __future__ import annotations

import os
import shutil
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, BinaryIO

from dogbo_sim.contract import Trajectory, score_log, window_phi
from pydantic import ValidationError
from sqlalchemy import event
from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.core.db import utcnow
from dogbo.core.errors import invalid
from dogbo.grids.models import Grid
from dogbo.statuses import TrialAction
from dogbo.trials import plausibility, queries, transitions
from dogbo.trials.log_formats import SUFFIXES, parse_log
from dogbo.trials.log_formats.mapping import study_mapping
from dogbo.trials.models import Trial
from dogbo.trials.specs import trial_spec
from dogbo.trials.study import Study

# A runner may log a little before and after the run; more than this past the trial's length is not one run.
SLACK_SECONDS = 60.0
# What a log must be (long enough, covering the trial, a body no faster than the robot): trials.plausibility.


@dataclass
class ScoredLog:
    trial_id: int
    version: int
    values: dict[str, Any]
    staged: list[tuple[Path, Path]] = field(default_factory=list)  # (temporary, final)

    def stage(self, final: Path, write: Callable[[IO[bytes]], object]) -> None:
        """Write a file under a temporary name beside ``final`` (``discard`` removes it, written or half-written)."""
        tmp = files.temporary_for(final)
        self.staged.append((tmp, final))
        # Should this be dropped unplaced (e.g. the write refused with 503 before it ran), its temporary goes too.
        weakref.finalize(self, tmp.unlink, missing_ok=True)
        with tmp.open("wb") as out:
            write(out)

    def place(self) -> None:
        for tmp, final in self.staged:
            os.replace(tmp, final)

    def discard(self) -> None:
        for tmp, _ in self.staged:
            tmp.unlink(missing_ok=True)

    def unplace(self) -> None:
        """Remove the placed files again (their transaction did not commit: no file without its row)."""
        for _, final in self.staged:
            final.unlink(missing_ok=True)


def score_upload(session: Session, data_dir: Path, trial: Trial, log_file: BinaryIO, version: int,
                 fell: bool | None, replay: bytes | None) -> ScoredLog:
    transitions.check(trial, TrialAction.COMPLETE, version)  # before any file is staged: a stale upload stages nothing
    study = session.get(Study, trial.study_id)
    spec = trial_spec(study, trial.params)
    # CSV, a ROS 2 bag or a .mat file, told apart by its first bytes; the study's mapping reads the latter two.
    fmt, robot_log = parse_log(log_file, study_mapping(study.log_mapping), max_seconds=spec.seconds + SLACK_SECONDS)
    frames = None
    if replay is not None:
        try:
            frames = Trajectory.model_validate_json(replay)
        except ValidationError as exc:
            raise invalid(f"the replay file is not replay frames (JSON with hz, columns, frames): "
                          f"{exc.errors()[0]['msg']}") from None
    rec, dog, costs = score_log(robot_log, spec, fell=fell)
    plausible = plausibility.log_values(trial, robot_log, rec, spec.profile, spec.seconds)  # 422, or flags
    grid = session.get(Grid, study.grid_id) if study.grid_id is not None else None
    phi_window = window_phi(robot_log, spec, grid.seconds, rec) if grid is not None else None
    folder = data_dir / "robot_logs"
    scored = ScoredLog(trial.id, version, {})
    stem = f"trial_{trial.id}_v{version}"
    stored = folder / f"{stem}{SUFFIXES[fmt]}"
    log_file.seek(0)
    replay_path = folder / f"{stem}_replay.json" if frames is not None else None
    try:  # a full disk: a 507, and no temporary left behind
        scored.stage(stored, lambda out: shutil.copyfileobj(log_file, out))
        if frames is not None and replay_path is not None:
            scored.stage(replay_path, lambda out: out.write(frames.model_dump_json().encode()))
    except BaseException:
        scored.discard()
        raise
    cost = costs.of_kind(study.cost_kind)
    scored.values = {"fell": rec.fell, "x_fall": rec.x_fall, "step_speeds": [s.speed for s in rec.steps],
                     "cost": cost, "phi_hw": dog.phi, "phi_hw_window": phi_window, "result_source": "log", **plausible,
                     "log_path": files.stored(data_dir, stored),
                     "replay_path": files.stored(data_dir, replay_path) if replay_path else None,
                     "completed_at": utcnow()}
    return scored


def complete_with_log(session: Session, scored: ScoredLog, actor: str) -> Trial:
    try:
        trial = transitions.transition(session, queries.get_trial(session, scored.trial_id), TrialAction.COMPLETE,
                                       scored.version, actor, **scored.values)
    except BaseException:
        scored.discard()
        raise
    scored.place()
    # Should the transaction not commit after all (a full disk), the placed files go too.
    committed: list[bool] = []
    event.listen(session, "after_commit", lambda _: committed.append(True), once=True)
    event.listen(session, "after_rollback", lambda _: None if committed else scored.unplace(), once=True)
    return trial
