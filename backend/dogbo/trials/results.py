"""A trial's result from a summary (the robot side's step speeds, or a fall), or from an abort scored as a fall;
each followed by the next automatic proposal. Results from a robot log: ``log_results``."""

from __future__ import annotations

from typing import Any

from dogbo_sim.costs import hardware_cost
from dogbo_sim.profiles import SpeedProfile
from sqlalchemy.orm import Session

from dogbo.core.db import utcnow
from dogbo.statuses import TrialAction
from dogbo.trials import plausibility
from dogbo.trials.models import Trial
from dogbo.trials.schemas import AbortAction, ResultSummary
from dogbo.trials.study import Study
from dogbo.trials.transitions import transition


def abort(session: Session, trial: Trial, body: AbortAction, actor: str) -> Trial:
    values: dict[str, Any] = {"reason": body.reason, "abort_outcome": body.outcome, "completed_at": utcnow()}
    if body.outcome == "fall":
        study = session.get(Study, trial.study_id)  # a fall's distance within what the robot can reach (422)
        values.update(plausibility.summary_values(trial, study.profile, study.seconds, True, body.x_fall, ()))
        values.update(fell=True, x_fall=body.x_fall, cost=hardware_cost(True, body.x_fall), result_source="abort")
    trial = transition(session, trial, TrialAction.ABORT, body.version, actor, **values)
    return trial


def summary_cost(study: Study, body: ResultSummary) -> float:
    """A summary carries no torques: its cost is eq. 1 (each step's speed against the profile's target), whatever
    the study's cost kind."""
    profile = SpeedProfile.parse(study.profile)
    targets = [profile.target(i) for i in range(len(body.step_speeds))]
    return hardware_cost(body.fell, body.x_fall, body.step_speeds, targets)


def post_summary(session: Session, trial: Trial, body: ResultSummary, actor: str) -> Trial:
    study = session.get(Study, trial.study_id)
    values: dict[str, Any] = {"fell": body.fell, "x_fall": body.x_fall if body.fell else None,
                              "step_speeds": body.step_speeds, "cost": summary_cost(study, body), "phi_hw": None,
                              "phi_hw_window": None,
                              "result_source": "summary", "log_path": None, "replay_path": None,
                              "completed_at": utcnow()}
    # The physical rules (422), and the flags of a result unlike any simulated gait (trials.plausibility).
    values.update(plausibility.summary_values(trial, study.profile, study.seconds, body.fell, body.x_fall,
                                              body.step_speeds))
    if body.notes is not None:
        values["notes"] = body.notes
    trial = transition(session, trial, TrialAction.COMPLETE, body.version, actor, **values)
    return trial

