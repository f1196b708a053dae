"""A trial's moves through the state machine (``lifecycle``), each versioned and audited, and its notes."""

from __future__ import annotations

from typing import Any

from sqlalchemy import bindparam, select, update
from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.core.db import utcnow
from dogbo.core.errors import conflict, not_found
from dogbo.statuses import TrialAction
from dogbo.trials import lifecycle
from dogbo.trials.models import Trial

RESULT_FIELDS = ("fell", "x_fall", "step_speeds", "cost", "phi_hw", "phi_hw_window", "result_source", "log_path",
                 "replay_path", "notes", "flags", "excluded", "exclusion_reason")


def _snapshot(trial: Trial) -> dict[str, Any]:
    return {"status": trial.status, "version": trial.version, **{f: getattr(trial, f) for f in RESULT_FIELDS}}


def check(trial: Trial, action: str, version: int) -> str:
    """The state ``action`` moves the trial to, if the state machine allows it from where the trial is and the
    caller saw its current ``version``; else the 409 that says which."""
    target = lifecycle.check_move(action, trial.status)
    if trial.version != version:
        raise conflict(f"trial {trial.id} is at version {trial.version}, not {version}: someone changed it "
                       f"(it is {trial.status}); reload and retry", status=trial.status, version=trial.version)
    return target


def transition(session: Session, trial: Trial, action: str, version: int, actor: str, **values: Any) -> Trial:
    """Move a trial through the state machine if the caller saw its current ``version``: of two clients acting
    on the same version exactly one wins; the other gets 409. The trial was read in this write transaction
    (BEGIN IMMEDIATE: no other writer runs until it commits), so the check and the change are one step."""
    target = check(trial, action, version)
    before = _snapshot(trial)
    for name, value in {"status": target, "version": version + 1, **values}.items():
        setattr(trial, name, value)
    record(session, actor, "trial", trial.id, action, before=before, after=_snapshot(trial))
    return trial


def approve(session: Session, trial: Trial, version: int, actor: str) -> Trial:
    return transition(session, trial, TrialAction.APPROVE, version, actor, approved_by=actor, approved_at=utcnow())


def reject(session: Session, trial: Trial, version: int, reason: str, actor: str) -> Trial:
    return transition(session, trial, TrialAction.REJECT, version, actor, reason=reason)


def start(session: Session, trial: Trial, version: int, actor: str) -> Trial:
    return transition(session, trial, TrialAction.START, version, actor, operator=actor, started_at=utcnow())


def fail(session: Session, trial: Trial, version: int, reason: str, actor: str) -> Trial:
    return transition(session, trial, TrialAction.FAIL, version, actor, reason=reason)


def retry(session: Session, trial: Trial, version: int, actor: str) -> Trial:
    return transition(session, trial, TrialAction.RETRY, version, actor, reason=None)


# Built once (their cache keys memoized on them).
_NOTES_OF = select(Trial.notes, Trial.notes_version, Trial.study_id).where(Trial.id == bindparam("trial_id"))
_SET_NOTES = update(Trial.__table__).where(Trial.__table__.c.id == bindparam("trial_id")).values(
    notes=bindparam("notes"), notes_version=bindparam("notes_version"))


def update_notes(session: Session, trial_id: int, notes: str, notes_version: int, actor: str) -> None:
    """Replace the notes if the caller edited the current ``notes_version`` (read in this write transaction, as
    in ``transition``); a stale edit is refused with the notes as they are now, never overwritten. Core statements:
    an edit is a keystroke's save, the most frequent write there is."""
    conn = session.connection()
    row = conn.execute(_NOTES_OF, {"trial_id": trial_id}).first()
    if row is None:
        raise not_found("trial", trial_id)
    if row.notes_version != notes_version:
        raise conflict(f"the notes of trial {trial_id} were edited by someone else (now version "
                       f"{row.notes_version}, you edited {notes_version}); reload them and reapply your edit",
                       notes_version=row.notes_version, notes=row.notes)
    conn.execute(_SET_NOTES, {"trial_id": trial_id, "notes": notes, "notes_version": notes_version + 1})
    record(session, actor, "trial", trial_id, "notes", before={"notes": row.notes}, after={"notes": notes},
           study_id=row.study_id)
