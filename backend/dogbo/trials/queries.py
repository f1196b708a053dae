"""Reads of trials: one trial and its JSON, the study's list (built straight from rows), and what proposing and
the study's model read (the grid table, its free candidates, the scored trials)."""

from __future__ import annotations

from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

import numpy as np
from pydantic_core import from_json, to_json
from sqlalchemy import Select, bindparam, func, or_, select, type_coerce
from sqlalchemy.orm import Session
from sqlalchemy.types import NullType

from dogbo.audit.models import AuditEntry
from dogbo.core.errors import conflict, invalid, not_found
from dogbo.grids import storage as grid_storage
from dogbo.grids.models import Grid
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.walk_model import offered_walk
from dogbo.statuses import TrialOrigin
from dogbo.trials import lifecycle
from dogbo.trials.models import Trial
from dogbo.trials.schemas import TrialOut
from dogbo.trials.study import Study


def get_trial(session: Session, trial_id: int) -> Trial:
    trial = session.get(Trial, trial_id)
    if trial is None:
        raise not_found("trial", trial_id)
    return trial


def trial_out(session: Session, trial: Trial) -> TrialOut:
    out = TrialOut.model_validate(trial)
    out.has_replay = trial.replay_path is not None
    out.phi_hw_comparable = trial.phi_hw_window
    return out


# What the trial list sorts by (``order``; a leading - for descending), besides ``param:K``, the K-th parameter.
SORTS: dict[str, Any] = {
    "number": Trial.number, "cost": Trial.cost, "created": Trial.created_at, "status": Trial.status,
    "origin": Trial.origin, "outcome": Trial.fell, "x_fall": Trial.x_fall, "phi_robot": Trial.phi_hw_window,
    "phi_sim": func.json_extract(Trial.proposal, "$.phi_sim"),
    "p_walk": func.json_extract(Trial.proposal, "$.walk.probability"), "notes": Trial.notes,
}
MAX_PARAMS = 64  # the largest space has 50
ORIGINS = tuple(TrialOrigin)
OUTCOMES = ("walked", "fell", "unscored")


def _sort_column(order: str) -> Any:
    key = order.removeprefix("-")
    if key.startswith("param:") and key[6:].isdigit() and int(key[6:]) < MAX_PARAMS:
        return func.json_extract(Trial.params, f"$[{int(key[6:])}]")
    if key not in SORTS:
        raise invalid(f"cannot sort by {order!r}; use one of {', '.join(SORTS)} or param:K (the K-th parameter, "
                      f"from 0), with a leading - for descending")
    return SORTS[key]


def _listed(wanted: str, known: tuple[str, ...], what: str) -> list[str]:
    values = [v.strip() for v in wanted.split(",") if v.strip()]
    unknown = [v for v in values if v not in known]
    if unknown:
        raise invalid(f"unknown {what} {', '.join(unknown)}; known: {', '.join(known)}")
    return values


def _list_query(study_id: int, status: str | None, order: str, changed_since: int | None = None,
                ids: list[int] | None = None, origin: str | None = None, outcome: str | None = None,
                notes: str | None = None) -> tuple[Select, list]:
    """The trial list's filter (statuses, origins, outcomes, words in the notes; changed after an audit entry, or
    among ``ids``) and its order (trials without the value last, either way; then by number)."""
    q = select(Trial).where(Trial.study_id == study_id)
    if status:
        q = q.where(Trial.status.in_(_listed(status, tuple(lifecycle.STATUSES), "status")))
    if origin:
        q = q.where(Trial.origin.in_(_listed(origin, ORIGINS, "origin")))
    if outcome:
        wanted = _listed(outcome, OUTCOMES, "outcome")
        q = q.where(or_(*({"walked": Trial.fell.is_(False), "fell": Trial.fell.is_(True),
                           "unscored": Trial.fell.is_(None)}[w] for w in wanted)))
    if notes:
        escaped = notes.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
        q = q.where(Trial.notes.ilike(f"%{escaped}%", escape="\\"))
    # Every change to a trial is audited except a preview finishing: a client that holds trials with pending
    # previews names them in ``ids``.
    some = []
    if changed_since is not None:
        some.append(Trial.id.in_(select(AuditEntry.entity_id).where(
            AuditEntry.study_id == study_id, AuditEntry.entity == "trial", AuditEntry.id > changed_since)))
    if ids is not None:
        some.append(Trial.id.in_(ids))
    if some:
        q = q.where(or_(*some))
    column = _sort_column(order)
    return q, [column.is_(None), column.desc() if order.startswith("-") else column.asc(), Trial.number]


def _floats(text: str) -> list[float]:
    return [float(x) for x in from_json(text)]


def _utc(text: str) -> datetime | str:
    """A stored naive UTC timestamp as ``UtcDateTime`` serializes it."""
    if len(text) == 26 and text[10] == " " and text[19] == ".":  # SQLAlchemy's format: rewritten as text
        return f"{text[:10]}T{text[11:19]}Z" if text.endswith(".000000") else f"{text[:10]}T{text[11:]}Z"
    return datetime.fromisoformat(text).replace(tzinfo=UTC)


# How each ``TrialOut`` field comes from the stored row, as SQLite returns it (JSON as text, timestamps as
# text, booleans as 0/1): what validating into ``TrialOut`` does to these values (integers in list[float]
# fields become floats, naive timestamps UTC), so that ``pydantic_core.to_json`` of the dicts is byte for
# byte the model's JSON (tests/api/test_api_speed.py holds it to that).
_OUT: dict[str, tuple[Any, Callable[[Any], Any] | None]] = {f: (getattr(Trial, f), None) for f in TrialOut.model_fields
                                                            if f not in ("phi_hw_comparable", "has_replay")}
_OUT.update({"params": (Trial.params, _floats), "step_speeds": (Trial.step_speeds, _floats),
             "proposal": (Trial.proposal, from_json), "preview": (Trial.preview, from_json),
             "grid_row": (Trial.grid_row, from_json), "fell": (Trial.fell, bool), "x_fall": (Trial.x_fall, float),
             "flags": (Trial.flags, from_json), "excluded": (Trial.excluded, bool),
             "withdrawn": (Trial.withdrawn, bool),
             "cost": (Trial.cost, float), "phi_hw": (Trial.phi_hw, float),
             "phi_hw_comparable": (Trial.phi_hw_window, float), "has_replay": (Trial.replay_path.is_not(None), bool),
             **{f: (getattr(Trial, f), _utc) for f in ("created_at", "approved_at", "started_at", "completed_at")}})
_OUT_FIELDS = tuple(TrialOut.model_fields)
# Raw values: no SQLAlchemy type processing (the conversions above are all that is needed).
_OUT_COLUMNS = [type_coerce(_OUT[f][0], NullType()) for f in _OUT_FIELDS]
_OUT_CONVERT = [(f, _OUT[f][1]) for f in _OUT_FIELDS if _OUT[f][1] is not None]
# Built once: a statement's cache key is memoized on the object, and generating it for ~40 columns was a tenth of
# a notes edit's CPU when the statement was built per call.
_ONE_OUT = select(*_OUT_COLUMNS).where(Trial.id == bindparam("trial_id"))


def list_trials_json(session: Session, study_id: int, status: str | None, limit: int, offset: int, order: str,
                     changed_since: int | None = None, ids: list[int] | None = None, origin: str | None = None,
                     outcome: str | None = None, notes: str | None = None) -> bytes:
    """A page of the study's trials as the JSON of ``TrialPage``: byte-identical to validating the ORM rows
    into ``TrialOut`` and serializing, but built from one Core select of the needed columns (no ORM objects,
    no per-row model), which costs a fraction of the CPU."""
    q, ordering = _list_query(study_id, status, order, changed_since, ids, origin, outcome, notes)
    conn = session.connection()
    total = conn.execute(select(func.count()).select_from(q.subquery())).scalar_one()
    rows = conn.execute(q.with_only_columns(*_OUT_COLUMNS).order_by(*ordering).limit(limit).offset(offset))
    return to_json({"total": total, "items": [_out_item(row) for row in rows]})


def trial_json(session: Session, trial_id: int) -> bytes:
    """One trial as the JSON of ``TrialOut``, built as the list's rows are (what every trial endpoint answers;
    in a write, after what it changed is flushed)."""
    session.flush()
    row = session.connection().execute(_ONE_OUT, {"trial_id": trial_id}).first()
    if row is None:
        raise not_found("trial", trial_id)
    return to_json(_out_item(row))


def _out_item(row: Any) -> dict[str, Any]:
    item = dict(zip(_OUT_FIELDS, row, strict=True))
    for field, convert in _OUT_CONVERT:
        value = item[field]
        if value is not None:
            item[field] = convert(value)
    item["actions"] = lifecycle.allowed_actions(item["status"])  # TrialOut's computed field, serialized last
    return item


def next_number(session: Session, study_id: int) -> int:
    return (session.scalar(select(func.max(Trial.number)).where(Trial.study_id == study_id)) or 0) + 1


def count(session: Session, study_id: int) -> int:
    """How many trials count against the study's budget: all but those the server withdrew (trials.withdrawal)."""
    return session.scalar(select(func.count()).where(Trial.study_id == study_id, Trial.withdrawn.is_(False))) or 0


def grid_table(session: Session, study: Study) -> tuple[Grid, GridTable]:
    if study.grid_id is None:
        raise conflict(f"study {study.id} has no grid to propose from; create it with a grid")
    grid = session.get(Grid, study.grid_id)
    table = GridTable.from_arrays(grid_storage.load_table(grid), np.asarray(study.safe_lower),
                                  np.asarray(study.safe_upper), grid.seconds)
    return grid, table


def candidates(session: Session, study: Study, table: GridTable) -> np.ndarray:
    """Grid rows inside the safe box that no trial of this study holds (evaluated, pending or rejected)."""
    inside = np.all((table.points >= table.lower) & (table.points <= table.upper), axis=1)
    taken = list(session.scalars(select(Trial.grid_index).where(
        Trial.study_id == study.id, Trial.grid_index.is_not(None), Trial.status.in_(lifecycle.OCCUPYING))))
    inside[np.asarray(taken, dtype=int)] = False
    return np.flatnonzero(inside)


def scored_trials(session: Session, study: Study) -> list[Trial]:
    """The trials the optimizer learns from (completed, and aborts scored as falls; not those excluded, by an operator
    or held out as flagged: ``trials.plausibility``), by number."""
    return list(session.scalars(select(Trial).where(Trial.study_id == study.id, Trial.status.in_(lifecycle.SCORED),
                                                    Trial.cost.is_not(None), Trial.excluded.is_(False))
                                .order_by(Trial.number)))


def observations(session: Session, study: Study, grid: Grid) -> list[Observation]:
    """Scored trials (completed, and aborts scored as falls), the robot's phi on the grid's window."""
    return [Observation(t.grid_index, t.params, t.cost, t.phi_hw_window, t.grid_row, _trial_runs(t), t.origin,
                        _offered_walk(t)) for t in scored_trials(session, study)]


def _offered_walk(trial: Trial) -> float | None:
    """The P(walk) the trial's card offered, its preview folded in (``walk_model.offered_walk``)."""
    walk = (trial.proposal or {}).get("walk")
    return offered_walk(walk) if walk and walk.get("probability") is not None else None


def _trial_runs(trial: Trial) -> tuple[int, int] | None:
    """(walked, runs) of the trial's own run in simulation on the model and the table's variants, as its walk card
    holds them (``walk_model.fold_preview``)."""
    runs = ((trial.proposal or {}).get("walk") or {}).get("trial_runs")
    return (int(runs["walked"]), int(runs["of"])) if runs else None



def unscored_baseline(session: Session, study: Study) -> Trial | None:
    return session.scalars(select(Trial).where(Trial.study_id == study.id, Trial.origin == TrialOrigin.BASELINE,
                                               Trial.status.in_(lifecycle.PENDING)).order_by(Trial.number)).first()
