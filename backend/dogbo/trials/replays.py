"""What the 3-D view replays of a trial: its simulated preview, or the frames its robot run uploaded."""

from __future__ import annotations

from typing import Literal

from dogbo_sim.contract import JobResult, Trajectory
from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.core.errors import ServiceError
from dogbo.statuses import PreviewStatus
from dogbo.trials import queries

ReplaySource = Literal["preview", "robot"]
# Where the 3-D view (``dogbo.viewer``) serves a trial's replay: its page and its websocket.
VIEWER_PATH = "/viewer/trials/{trial_id}/{source}"


def viewer_path(trial_id: int, source: ReplaySource) -> str:
    return VIEWER_PATH.format(trial_id=trial_id, source=source)


def replay_of(session: Session, trial_id: int, source: ReplaySource) -> tuple[str, Trajectory]:
    """The trial's replay and its label, or a 409 that says why it has none yet."""
    trial = queries.get_trial(session, trial_id)
    if source == "robot":
        if not trial.replay_path:
            raise ServiceError(409, f"trial {trial_id} has no replay frames of its robot run (a runner uploads "
                                    "them with the log)")
        trajectory = Trajectory.model_validate_json(files.resolve_in(session, trial.replay_path).read_text())
    else:
        if trial.preview_status != PreviewStatus.DONE or not trial.preview_path:
            raise ServiceError(409, f"trial {trial_id} has no finished preview yet (preview {trial.preview_status})")
        trajectory = JobResult.model_validate_json(files.resolve_in(session, trial.preview_path).read_text()).trajectory
        if trajectory is None:
            raise ServiceError(409, f"the preview of trial {trial_id} kept no trajectory")
    what = "simulated preview" if source == "preview" else "robot run"
    return f"Trial {trial.number} of study {trial.study_id}: {what}", trajectory
