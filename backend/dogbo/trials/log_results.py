"""A trial scored from the robot's log, in two phases so that no upload holds the write lock.

``score_upload`` reads the trial (a read session), parses and scores the log, and stages its files under
unique names; none of that blocks another writer, however large the log. ``complete_with_log`` then makes
the short write: the versioned transition, the staged files moved into place, the next proposal. Of two
uploads for one version, the loser's staged files are discarded, so the winner's stay.
"""

from __future__ import annotations

import os
import shutil
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from dogbo_sim.contract import JobSpec, Trajectory, score_log, window_phi
from dogbo_sim.gait import GaitLog, GaitRecord
from dogbo_sim.profiles import SpeedProfile
from pydantic import ValidationError
from sqlalchemy.orm import Session

from dogbo.core.db import utcnow
from dogbo.core.errors import invalid
from dogbo.grids.models import Grid
from dogbo.studies.models import Study
from dogbo.trials import queries, transitions
from dogbo.trials.models import Trial
from dogbo.trials.robot_logs import parse_robot_log
from dogbo.trials.specs import trial_spec

# A runner may log a little before and after the run; more than this past the trial's length is not one run.
SLACK_SECONDS = 60.0
# A log that shows no fall must cover most of the trial (or the profile's last step): a log of 1 ms would
# otherwise be a walk with no speed error, the best cost there is. Any log covers at least MIN_SECONDS
# (the robot standing up and falling takes longer).
COVER_SHARE = 0.9
MIN_SECONDS = 0.5


@dataclass
class ScoredLog:
    trial_id: int
    version: int
    values: dict[str, Any]
    staged: list[tuple[Path, Path]] = field(default_factory=list)  # (temporary, final)

    def place(self) -> None:
        for tmp, final in self.staged:
            os.replace(tmp, final)

    def discard(self) -> None:
        for tmp, _ in self.staged:
            tmp.unlink(missing_ok=True)


def check_covers(log: GaitLog, record: GaitRecord, spec: JobSpec) -> None:
    """Refuse a log too short to be a run, or one that ends early without a fall (see ``COVER_SHARE``)."""
    span = log.t[-1] - log.t[0]
    if span < MIN_SECONDS:
        raise invalid(f"the log covers {span:.3g} s; a run's log covers at least {MIN_SECONDS:g} s (upload the "
                      "whole run)")
    total = SpeedProfile.parse(spec.profile).total_steps
    if record.fell or span >= COVER_SHARE * spec.seconds or (total is not None and len(record.steps) >= total):
        return
    raise invalid(f"the log covers {span:.3g} s of this trial's {spec.seconds:g} s and shows no fall; a log that "
                  f"does not fall must cover at least {COVER_SHARE:.0%} of the trial: upload the whole run, or "
                  "send fell=true if the robot fell")


def score_upload(session: Session, data_dir: Path, trial: Trial, log_file: BinaryIO, version: int,
                 fell: bool | None, replay: bytes | None) -> ScoredLog:
    transitions.check(trial, "complete", version)  # before any file is staged: a stale upload stages nothing
    study = session.get(Study, trial.study_id)
    spec = trial_spec(study, trial.params)
    robot_log = parse_robot_log(log_file, max_seconds=spec.seconds + SLACK_SECONDS)
    frames = None
    if replay is not None:
        try:
            frames = Trajectory.model_validate_json(replay)
        except ValidationError as exc:
            raise invalid(f"the replay file is not replay frames (JSON with hz, columns, frames): "
                          f"{exc.errors()[0]['msg']}") from None
    rec, dog, costs = score_log(robot_log, spec, fell=fell)
    check_covers(robot_log, rec, spec)
    grid = session.get(Grid, study.grid_id) if study.grid_id is not None else None
    phi_window = window_phi(robot_log, spec, grid.seconds, rec) if grid is not None else None
    folder = data_dir / "robot_logs"
    folder.mkdir(parents=True, exist_ok=True)
    scored = ScoredLog(trial.id, version, {})
    stem = f"trial_{trial.id}_v{version}"
    log_tmp = folder / f".{stem}.{uuid.uuid4().hex}.part"
    log_file.seek(0)
    with log_tmp.open("wb") as out:
        shutil.copyfileobj(log_file, out)
    scored.staged.append((log_tmp, folder / f"{stem}.csv"))
    replay_path = None
    if frames is not None:
        replay_tmp = folder / f".{stem}_replay.{uuid.uuid4().hex}.part"
        replay_tmp.write_text(frames.model_dump_json())
        replay_path = folder / f"{stem}_replay.json"
        scored.staged.append((replay_tmp, replay_path))
    cost = costs.of_kind(study.cost_kind)
    scored.values = {"fell": rec.fell, "x_fall": rec.x_fall, "step_speeds": [s.speed for s in rec.steps],
                     "cost": cost, "phi_hw": dog.phi, "phi_hw_window": phi_window, "result_source": "log",
                     "log_path": str(folder / f"{stem}.csv"),
                     "replay_path": str(replay_path) if replay_path else None, "completed_at": utcnow()}
    return scored


def complete_with_log(session: Session, scored: ScoredLog, actor: str) -> Trial:
    try:
        trial = transitions.transition(session, queries.get_trial(session, scored.trial_id), "complete",
                                       scored.version, actor, **scored.values)
    except BaseException:
        scored.discard()
        raise
    scored.place()
    return trial
