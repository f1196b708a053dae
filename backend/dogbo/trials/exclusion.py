"""An operator excludes a scored trial from the model without deleting it, or includes it again: a versioned edit
of the trial (of two operators acting on one version exactly one wins), audited as ``exclude`` or ``include``.

An excluded trial is no observation of the optimizer's (``queries.scored_trials``) and never the study's best
cost; it keeps its result, and its grid point is not proposed again. A flagged result (``trials.plausibility``)
starts excluded by the server; including it is how an operator accepts it.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import update
from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.core.errors import conflict
from dogbo.trials import lifecycle
from dogbo.trials.models import Trial

FIELDS = ("excluded", "exclusion_reason", "exclusion_by", "flags")


def _snapshot(trial: Trial) -> dict[str, Any]:
    return {"version": trial.version, **{f: getattr(trial, f) for f in FIELDS}}


def set_exclusion(session: Session, trial: Trial, version: int, excluded: bool, reason: str, actor: str) -> Trial:
    """Exclude (``excluded``) or include a scored trial; 409 for a trial without a score, or a stale version."""
    if trial.status not in lifecycle.SCORED or trial.cost is None:
        raise conflict(f"trial {trial.id} is {trial.status} without a score: only a scored trial (completed, or "
                       "aborted as a fall) is in the model to exclude or include", status=trial.status)
    if trial.version != version:
        raise conflict(f"trial {trial.id} is at version {trial.version}, not {version}: someone changed it "
                       f"(it is {trial.status}); reload and retry", status=trial.status, version=trial.version)
    before = _snapshot(trial)
    result = session.execute(
        update(Trial).where(Trial.id == trial.id, Trial.version == version, Trial.status == trial.status)
        .values(excluded=excluded, exclusion_reason=reason, exclusion_by=actor, version=version + 1)
        .execution_options(synchronize_session=False)
    )
    if result.rowcount != 1:
        session.expire(trial)
        raise conflict(f"trial {trial.id} changed while you acted on it (now {trial.status}, version "
                       f"{trial.version}); reload and retry", status=trial.status, version=trial.version)
    session.refresh(trial)
    record(session, actor, "trial", trial.id, "exclude" if excluded else "include", before=before,
           after=_snapshot(trial))
    return trial
