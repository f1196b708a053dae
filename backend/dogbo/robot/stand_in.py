"""The stand-in robot: plays the robot with a simulator variant, over the same REST calls a real
robot-side runner makes (claim an approved trial, run it, upload its log)."""

from __future__ import annotations

import logging
import time

from dogbo_sim.contract import evaluate
from dogbo_sim.variants import ModelVariant

from dogbo.client import ApiError, DogboClient
from dogbo.statuses import StudyStatus, TrialStatus
from dogbo.trials.robot_logs import write_robot_log
from dogbo.trials.specs import REPLAY_HZ, trial_spec

log = logging.getLogger(__name__)


def run_one(api: DogboClient, study_id: int) -> int | None:
    """Claim and run the lowest-numbered approved trial; return its id, or None when there is none."""
    study = api.study(study_id)
    if study.robot.get("kind") != "stand-in":
        raise ValueError(f"study {study_id} runs on {study.robot.get('kind')!r}, not on a stand-in robot")
    variant = ModelVariant.model_validate(study.robot.get("variant") or {})
    for trial in api.trials(study_id, status=TrialStatus.APPROVED, order="number").items:
        try:
            running = api.start(trial.id, trial.version)
        except ApiError as exc:
            if exc.status == 409:  # another runner claimed it first
                continue
            raise
        result = evaluate(trial_spec(study, running.params, variant=variant, keep_log=True, trajectory_hz=REPLAY_HZ))
        replay = result.trajectory.model_dump_json() if result.trajectory else None
        api.post_log(running.id, running.version, write_robot_log(result.log), fell=result.record.fell,
                     replay_json=replay)
        log.info("trial %s: %s", running.number, "fell" if result.record.fell else "walked")
        return running.id
    return None


def serve_forever(api: DogboClient, study_id: int, poll: float = 0.5, max_trials: int | None = None,
                  stop: object | None = None) -> int:
    """Keep running approved trials until the study is done (or ``max_trials``, or ``stop.is_set()``)."""
    done = 0
    while max_trials is None or done < max_trials:
        if stop is not None and stop.is_set():  # type: ignore[attr-defined]
            break
        ran = run_one(api, study_id)
        if ran is None:
            if api.study(study_id).status in (StudyStatus.DONE, StudyStatus.ARCHIVED):
                break
            time.sleep(poll)
        else:
            done += 1
    return done
