"""Trials: proposals, manual trials, the lifecycle's moves, results (summary or robot log), notes."""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from dogbo_sim.costs import hardware_cost
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.spaces import ParameterError, get_space
from pydantic_core import from_json, to_json
from sqlalchemy import Select, func, or_, select, type_coerce, update
from sqlalchemy.orm import Session
from sqlalchemy.types import NullType

from dogbo.audit.models import AuditEntry
from dogbo.audit.service import record
from dogbo.core.db import Database, after_commit, utcnow
from dogbo.core.errors import conflict, invalid, not_found
from dogbo.grids import service as grids
from dogbo.grids.models import Grid
from dogbo.jobs.models import SimJob
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.neighbourhood import propose as neighbourhood_propose
from dogbo.proposers.registry import get_proposer
from dogbo.studies.models import Study
from dogbo.trials import lifecycle, neighbourhoods, previews
from dogbo.trials.models import Trial
from dogbo.trials.schemas import AbortAction, ManualTrialCreate, ResultSummary, TrialOut

log = logging.getLogger(__name__)
RESULT_FIELDS = ("fell", "x_fall", "step_speeds", "cost", "phi_hw", "phi_hw_window", "result_source", "log_path",
                 "replay_path", "notes")


@dataclass
class TrialContext:
    """What trial services need beyond the session: where files go and how jobs are dispatched."""

    data_dir: Path
    submit_job: Any  # Callable[[int, str], None]: a SimJob's id and its spec JSON
    auto_propose: bool = True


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


def _list_query(study_id: int, status: str | None, order: str, changed_since: int | None = None,
                ids: list[int] | None = None) -> tuple[Select, list]:
    """The trial list's filter (statuses; changed after an audit entry, or among ``ids``) and its order."""
    q = select(Trial).where(Trial.study_id == study_id)
    if status:
        wanted = [s.strip() for s in status.split(",") if s.strip()]
        unknown = [s for s in wanted if s not in lifecycle.STATUSES]
        if unknown:
            raise invalid(f"unknown status {', '.join(unknown)}; known: {', '.join(lifecycle.STATUSES)}")
        q = q.where(Trial.status.in_(wanted))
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
    column = {"number": Trial.number, "cost": Trial.cost, "created": Trial.created_at}.get(order.lstrip("-"))
    if column is None:
        raise invalid(f"cannot sort by {order!r}; use number, cost or created (prefix - for descending)")
    return q, [column.desc() if order.startswith("-") else column.asc(), Trial.number]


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
# byte the model's JSON (tests/backend/test_api_speed.py holds it to that).
_OUT: dict[str, tuple[Any, Callable[[Any], Any] | None]] = {f: (getattr(Trial, f), None) for f in TrialOut.model_fields
                                                            if f not in ("phi_hw_comparable", "has_replay")}
_OUT.update({"params": (Trial.params, _floats), "step_speeds": (Trial.step_speeds, _floats),
             "proposal": (Trial.proposal, from_json), "preview": (Trial.preview, from_json),
             "grid_row": (Trial.grid_row, from_json), "fell": (Trial.fell, bool), "x_fall": (Trial.x_fall, float),
             "cost": (Trial.cost, float), "phi_hw": (Trial.phi_hw, float),
             "phi_hw_comparable": (Trial.phi_hw_window, float), "has_replay": (Trial.replay_path.is_not(None), bool),
             **{f: (getattr(Trial, f), _utc) for f in ("created_at", "approved_at", "started_at", "completed_at")}})
_OUT_FIELDS = tuple(TrialOut.model_fields)
# Raw values: no SQLAlchemy type processing (the conversions above are all that is needed).
_OUT_COLUMNS = [type_coerce(_OUT[f][0], NullType()) for f in _OUT_FIELDS]
_OUT_CONVERT = [(f, _OUT[f][1]) for f in _OUT_FIELDS if _OUT[f][1] is not None]


def list_trials_json(session: Session, study_id: int, status: str | None, limit: int, offset: int, order: str,
                     changed_since: int | None = None, ids: list[int] | None = None) -> bytes:
    """A page of the study's trials as the JSON of ``TrialPage``: byte-identical to validating the ORM rows
    into ``TrialOut`` and serializing, but built from one Core select of the needed columns (no ORM objects,
    no per-row model), which costs a fraction of the CPU."""
    q, ordering = _list_query(study_id, status, order, changed_since, ids)
    conn = session.connection()
    total = conn.execute(select(func.count()).select_from(q.subquery())).scalar_one()
    rows = conn.execute(q.with_only_columns(*_OUT_COLUMNS).order_by(*ordering).limit(limit).offset(offset))
    items = []
    for row in rows:
        item = dict(zip(_OUT_FIELDS, row, strict=True))
        for field, convert in _OUT_CONVERT:
            value = item[field]
            if value is not None:
                item[field] = convert(value)
        items.append(item)
    return to_json({"total": total, "items": items})


def _next_number(session: Session, study_id: int) -> int:
    return (session.scalar(select(func.max(Trial.number)).where(Trial.study_id == study_id)) or 0) + 1


def _enqueue(session: Session, ctx: TrialContext, trial: Trial, kind: str, spec_json: str) -> None:
    job = SimJob(kind=kind, trial_id=trial.id)
    session.add(job)
    session.flush()
    after_commit(session, lambda: ctx.submit_job(job.id, spec_json))


def _enqueue_preview(session: Session, ctx: TrialContext, study: Study, trial: Trial) -> None:
    trial.preview_status = "pending"
    _enqueue(session, ctx, trial, "preview", previews.preview_job(session, study, trial).model_dump_json())


def _require_active(study: Study) -> None:
    if study.status != "active":
        raise conflict(f"study {study.id} is {study.status}; set it active to propose or add trials",
                       status=study.status)


def grid_table(session: Session, study: Study) -> tuple[Grid, GridTable]:
    if study.grid_id is None:
        raise conflict(f"study {study.id} has no grid to propose from; create it with a grid")
    grid = session.get(Grid, study.grid_id)
    table = GridTable.from_arrays(grids.load_table(grid), np.asarray(study.safe_lower), np.asarray(study.safe_upper),
                                  grid.seconds)
    return grid, table


def candidates(session: Session, study: Study, table: GridTable) -> np.ndarray:
    """Grid rows inside the safe box that no trial of this study holds (evaluated, pending or rejected)."""
    inside = np.all((table.points >= table.lower) & (table.points <= table.upper), axis=1)
    taken = list(session.scalars(select(Trial.grid_index).where(
        Trial.study_id == study.id, Trial.grid_index.is_not(None), Trial.status.in_(lifecycle.OCCUPYING))))
    inside[np.asarray(taken, dtype=int)] = False
    return np.flatnonzero(inside)


def scored_trials(session: Session, study: Study) -> list[Trial]:
    """The trials the optimizer learns from (completed, and aborts scored as falls), by number."""
    return list(session.scalars(select(Trial).where(Trial.study_id == study.id, Trial.status.in_(lifecycle.SCORED),
                                                    Trial.cost.is_not(None)).order_by(Trial.number)))


def observations(session: Session, study: Study, grid: Grid) -> list[Observation]:
    """Scored trials (completed, and aborts scored as falls), the robot's phi on the grid's window."""
    return [Observation(t.grid_index, t.params, t.cost, t.phi_hw_window, t.grid_row)
            for t in scored_trials(session, study)]


def propose(session: Session, ctx: TrialContext, study: Study, count: int, actor: str) -> list[Trial]:
    _require_active(study)
    existing = session.scalar(select(func.count()).where(Trial.study_id == study.id)) or 0
    if existing + count > study.trial_budget:
        raise conflict(f"study {study.id} has used {existing} of its {study.trial_budget} trials; "
                       f"{count} more would exceed the budget")
    waiting = _unscored_baseline(session, study)
    if waiting is not None:
        raise conflict(f"baseline trial #{waiting.number} is {waiting.status}: score it (or reject it) first, so "
                       "that the optimizer starts from it", status=waiting.status)
    searching = neighbourhoods.waiting_for(session, study)
    if searching is not None:
        raise conflict(f"the simulator is still searching around baseline trial #{searching.number} "
                       f"({study.neighbourhood} simulations); propose again when it is done",
                       status="searching")
    grid, table = grid_table(session, study)
    cands = candidates(session, study, table)
    if len(cands) < count:
        raise conflict(f"only {len(cands)} grid points remain in the safe box; asked for {count}")
    pending = list(session.scalars(select(Trial.grid_index).where(
        Trial.study_id == study.id, Trial.status.in_(lifecycle.PENDING), Trial.grid_index.is_not(None))))
    # Deterministic: the study's seed and how many trials it already has fix the draw.
    rng = np.random.default_rng([study.seed, existing])
    proposer = get_proposer(study.kernel, study.acquisition, study.hyper_policy, study.hyper_threshold,
                            study.initial_random)
    held = list(session.scalars(select(Trial).where(Trial.study_id == study.id, Trial.status.in_(lifecycle.OCCUPYING))))
    # One neighbour at a time: the next is chosen with the robot's score of the last.
    neighbour_pending = any(t.origin == "neighbourhood" and t.status in lifecycle.PENDING for t in held)
    nearby = None if neighbour_pending else neighbourhoods.load(session, ctx.data_dir, study, [t.params for t in held])
    proposals = neighbourhood_propose(proposer, table, cands, observations(session, study, grid), pending, count,
                                      rng, nearby)
    number = _next_number(session, study.id)
    made = []
    for offset, p in enumerate(proposals):
        # A neighbour is off the grid and brings its own grid-window row (the preview need not redo it).
        row = nearby.grid_rows[nearby.index_of(p.params)] if p.grid_index is None and nearby else None
        trial = Trial(study_id=study.id, number=number + offset, params=p.params, grid_index=p.grid_index,
                      origin=p.origin, status="proposed", proposal=p.seen, grid_row=row)
        session.add(trial)
        session.flush()
        _enqueue_preview(session, ctx, study, trial)
        record(session, actor, "trial", trial.id, "propose", after={"params": p.params, "grid_index": p.grid_index})
        made.append(trial)
    return made


def create_baselines(session: Session, ctx: TrialContext, study: Study, baselines: list, actor: str) -> list[Trial]:
    """The study's known controllers (validated against its safe box by ``StudyCreate``) as its first trials:
    proposed, previewed, approved, run and scored like any other, and the optimizer's first observations.
    With ``study.neighbourhood`` > 0 the simulator also searches around each (``trials.neighbourhoods``)."""
    space = get_space(study.space)
    made = []
    for b in baselines:
        params = space.defaults if b == "default" else space.validate(b)
        why = "the space's hand-tuned defaults" if b == "default" else "a controller the operator knows"
        trial = Trial(study_id=study.id, number=_next_number(session, study.id), params=params, origin="baseline",
                      status="proposed", proposal={"kernel": "baseline", "why": why})
        session.add(trial)
        session.flush()
        _enqueue_preview(session, ctx, study, trial)
        if study.neighbourhood > 0:
            spec = neighbourhoods.job_spec(session, study, trial)
            neighbourhoods.mark_pending(trial, spec.evaluations)
            _enqueue(session, ctx, trial, neighbourhoods.KIND, spec.model_dump_json())
        record(session, actor, "trial", trial.id, "create baseline", after={"params": params})
        made.append(trial)
    return made


def _unscored_baseline(session: Session, study: Study) -> Trial | None:
    return session.scalars(select(Trial).where(Trial.study_id == study.id, Trial.origin == "baseline",
                                               Trial.status.in_(lifecycle.PENDING)).order_by(Trial.number)).first()


def create_manual(session: Session, ctx: TrialContext, study: Study, spec: ManualTrialCreate, actor: str) -> Trial:
    _require_active(study)
    space = get_space(study.space)
    try:
        params = space.validate(spec.params)
    except ParameterError as exc:
        raise invalid(str(exc)) from None
    for p, v, lo, hi in zip(space.parameters, params, study.safe_lower, study.safe_upper, strict=True):
        if v < lo or v > hi:
            raise invalid(f"parameter {p.name!r} = {v} is outside the study's safe box [{lo}, {hi}]")
    existing = session.scalar(select(func.count()).where(Trial.study_id == study.id)) or 0
    if existing >= study.trial_budget:
        raise conflict(f"study {study.id} has used all {study.trial_budget} trials")
    trial = Trial(study_id=study.id, number=_next_number(session, study.id), params=params, origin="manual",
                  status="proposed", notes=spec.notes, proposal={"kernel": "manual"})
    session.add(trial)
    session.flush()
    _enqueue_preview(session, ctx, study, trial)
    record(session, actor, "trial", trial.id, "create manual", after={"params": params})
    return trial


def _snapshot(trial: Trial) -> dict[str, Any]:
    return {"status": trial.status, "version": trial.version, **{f: getattr(trial, f) for f in RESULT_FIELDS}}


def transition(session: Session, trial: Trial, action: str, version: int, actor: str, **values: Any) -> Trial:
    """Move a trial through the state machine with optimistic concurrency: the update applies only if
    the trial is still at ``version`` and in the state it was read in, so of two clients acting on the
    same version exactly one wins; the other gets 409."""
    current = trial.status
    target = lifecycle.check_move(action, current)
    if trial.version != version:
        raise conflict(f"trial {trial.id} is at version {trial.version}, not {version}: someone changed it "
                       f"(it is {current}); reload and retry", status=current, version=trial.version)
    before = _snapshot(trial)
    result = session.execute(
        update(Trial).where(Trial.id == trial.id, Trial.version == version, Trial.status == current)
        .values(status=target, version=version + 1, **values).execution_options(synchronize_session=False)
    )
    if result.rowcount != 1:
        session.expire(trial)
        raise conflict(f"trial {trial.id} changed while you acted on it (now {trial.status}, version "
                       f"{trial.version}); reload and retry", status=trial.status, version=trial.version)
    session.refresh(trial)
    record(session, actor, "trial", trial.id, action, before=before, after=_snapshot(trial))
    return trial


def approve(session: Session, trial: Trial, version: int, actor: str) -> Trial:
    return transition(session, trial, "approve", version, actor, approved_by=actor, approved_at=utcnow())


def reject(session: Session, trial: Trial, version: int, reason: str, actor: str) -> Trial:
    return transition(session, trial, "reject", version, actor, reason=reason)


def start(session: Session, trial: Trial, version: int, actor: str) -> Trial:
    return transition(session, trial, "start", version, actor, operator=actor, started_at=utcnow())


def fail(session: Session, trial: Trial, version: int, reason: str, actor: str) -> Trial:
    return transition(session, trial, "fail", version, actor, reason=reason)


def retry(session: Session, trial: Trial, version: int, actor: str) -> Trial:
    return transition(session, trial, "retry", version, actor, reason=None)


def abort(session: Session, ctx: TrialContext, trial: Trial, body: AbortAction, actor: str) -> Trial:
    values: dict[str, Any] = {"reason": body.reason, "abort_outcome": body.outcome, "completed_at": utcnow()}
    if body.outcome == "fall":
        values.update(fell=True, x_fall=body.x_fall, cost=hardware_cost(True, body.x_fall), result_source="abort")
    trial = transition(session, trial, "abort", body.version, actor, **values)
    maybe_auto_propose(session, ctx, trial.study_id, actor)
    return trial


def summary_cost(study: Study, body: ResultSummary) -> float:
    """A summary carries no torques: its cost is eq. 1 (each step's speed against the profile's target), whatever
    the study's cost kind."""
    profile = SpeedProfile.parse(study.profile)
    targets = [profile.target(i) for i in range(len(body.step_speeds))]
    return hardware_cost(body.fell, body.x_fall, body.step_speeds, targets)


def post_summary(session: Session, ctx: TrialContext, trial: Trial, body: ResultSummary, actor: str) -> Trial:
    study = session.get(Study, trial.study_id)
    values: dict[str, Any] = {"fell": body.fell, "x_fall": body.x_fall if body.fell else None,
                              "step_speeds": body.step_speeds, "cost": summary_cost(study, body), "phi_hw": None,
                              "phi_hw_window": None,
                              "result_source": "summary", "log_path": None, "replay_path": None,
                              "completed_at": utcnow()}
    if body.notes is not None:
        values["notes"] = body.notes
    trial = transition(session, trial, "complete", body.version, actor, **values)
    maybe_auto_propose(session, ctx, trial.study_id, actor)
    return trial


def update_notes(session: Session, trial: Trial, notes: str, notes_version: int, actor: str) -> Trial:
    result = session.execute(
        update(Trial).where(Trial.id == trial.id, Trial.notes_version == notes_version)
        .values(notes=notes, notes_version=notes_version + 1).execution_options(synchronize_session=False)
    )
    if result.rowcount != 1:
        session.refresh(trial)
        raise conflict(f"the notes of trial {trial.id} were edited by someone else (now version "
                       f"{trial.notes_version}, you edited {notes_version}); reload them and reapply your edit",
                       notes_version=trial.notes_version, notes=trial.notes)
    before = trial.notes
    session.refresh(trial)
    record(session, actor, "trial", trial.id, "notes", before={"notes": before}, after={"notes": notes})
    return trial


def after_job(db: Database, ctx: TrialContext, job_id: int) -> None:
    """After a neighbourhood search's result is stored (done or failed): it may be what its study waited for
    before its next proposal (the baseline scored meanwhile)."""
    with db.session() as session:
        job = session.get(SimJob, job_id)
        if job is None or job.status not in ("done", "failed"):
            return
        study = session.get(Study, session.get(Trial, job.trial_id).study_id)
        if _unscored_baseline(session, study) is None:
            maybe_auto_propose(session, ctx, study.id, "the neighbourhood search")


def maybe_auto_propose(session: Session, ctx: TrialContext, study_id: int, actor: str) -> None:
    """After a result, propose the next trial if the study is active, within budget, idle, and not waiting
    for a neighbourhood search."""
    if not ctx.auto_propose:
        return
    study = session.get(Study, study_id)
    if study.status != "active" or study.grid_id is None or neighbourhoods.waiting_for(session, study):
        return
    total = session.scalar(select(func.count()).where(Trial.study_id == study.id)) or 0
    busy = session.scalar(select(func.count()).where(Trial.study_id == study.id,
                                                     Trial.status.in_(lifecycle.PENDING))) or 0
    grid = session.get(Grid, study.grid_id)
    if total < study.trial_budget and busy == 0 and grid.status == "complete":
        # The result must stand even if no next proposal can be made (the safe box used up, a failed
        # fit): propose inside a savepoint, and record why it failed instead.
        hooks = session.info.setdefault("after_commit", [])
        kept = len(hooks)
        try:
            with session.begin_nested():
                propose(session, ctx, study, 1, f"auto (after {actor})")
        except Exception as exc:
            del hooks[kept:]  # the rolled-back trials' preview dispatches
            log.warning("study %s: no automatic proposal after %s: %s", study.id, actor, exc)
            record(session, f"auto (after {actor})", "study", study.id, "auto-propose failed",
                   after={"error": getattr(exc, "message", None) or f"{type(exc).__name__}: {exc}"})
