"""Proposing trials: the optimizer's next ones (and the automatic one after each result), the study's known
controllers as its first trials (with their neighbourhood searches), and manual ones; each with its preview job."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from dogbo_sim.spaces import ParameterError, get_space
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.core.db import Database
from dogbo.core.errors import conflict, invalid
from dogbo.grids.models import Grid
from dogbo.jobs.models import SimJob
from dogbo.proposers.neighbourhood import propose as neighbourhood_propose
from dogbo.proposers.registry import get_proposer
from dogbo.studies.models import Study
from dogbo.trials import lifecycle, neighbourhoods, previews, queries
from dogbo.trials.models import Trial
from dogbo.trials.schemas import ManualTrialCreate

if TYPE_CHECKING:
    from dogbo.jobs.service import Jobs

log = logging.getLogger(__name__)


@dataclass
class TrialContext:
    """What trial services need beyond the session: where files go and how jobs are dispatched."""

    data_dir: Path
    jobs: Jobs
    auto_propose: bool = True


def _enqueue_preview(session: Session, ctx: TrialContext, study: Study, trial: Trial) -> None:
    trial.preview_status = "pending"
    ctx.jobs.enqueue(session, previews.KIND, trial.id, previews.preview_job(session, study, trial).model_dump_json())


def _require_active(study: Study) -> None:
    if study.status != "active":
        raise conflict(f"study {study.id} is {study.status}; set it active to propose or add trials",
                       status=study.status)


def propose(session: Session, ctx: TrialContext, study: Study, count: int, actor: str) -> list[Trial]:
    _require_active(study)
    existing = queries.count(session, study.id)
    if existing + count > study.trial_budget:
        raise conflict(f"study {study.id} has used {existing} of its {study.trial_budget} trials; "
                       f"{count} more would exceed the budget")
    waiting = queries.unscored_baseline(session, study)
    if waiting is not None:
        raise conflict(f"baseline trial #{waiting.number} is {waiting.status}: score it (or reject it) first, so "
                       "that the optimizer starts from it", status=waiting.status)
    searching = neighbourhoods.waiting_for(session, study)
    if searching is not None:
        raise conflict(f"the simulator is still searching around baseline trial #{searching.number} "
                       f"({study.neighbourhood} simulations); propose again when it is done",
                       status="searching")
    grid, table = queries.grid_table(session, study)
    cands = queries.candidates(session, study, table)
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
    seen = queries.observations(session, study, grid)
    proposals = neighbourhood_propose(proposer, table, cands, seen, pending, count, rng, nearby)
    number = queries.next_number(session, study.id)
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
        trial = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=params,
                      origin="baseline", status="proposed", proposal={"kernel": "baseline", "why": why})
        session.add(trial)
        session.flush()
        _enqueue_preview(session, ctx, study, trial)
        if study.neighbourhood > 0:
            spec = neighbourhoods.job_spec(session, study, trial)
            neighbourhoods.mark_pending(trial, spec.evaluations)
            ctx.jobs.enqueue(session, neighbourhoods.KIND, trial.id, spec.model_dump_json())
        record(session, actor, "trial", trial.id, "create baseline", after={"params": params})
        made.append(trial)
    return made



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
    existing = queries.count(session, study.id)
    if existing >= study.trial_budget:
        raise conflict(f"study {study.id} has used all {study.trial_budget} trials")
    trial = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=params, origin="manual",
                  status="proposed", notes=spec.notes, proposal={"kernel": "manual"})
    session.add(trial)
    session.flush()
    _enqueue_preview(session, ctx, study, trial)
    record(session, actor, "trial", trial.id, "create manual", after={"params": params})
    return trial


def after_job(db: Database, ctx: TrialContext, job_id: int) -> None:
    """After a neighbourhood search's result is stored (done or failed): it may be what its study waited for
    before its next proposal (the baseline scored meanwhile)."""
    with db.session() as session:
        job = session.get(SimJob, job_id)
        if job is None or job.status not in ("done", "failed"):
            return
        study = session.get(Study, session.get(Trial, job.trial_id).study_id)
        if queries.unscored_baseline(session, study) is None:
            maybe_auto_propose(session, ctx, study.id, "the neighbourhood search")


def maybe_auto_propose(session: Session, ctx: TrialContext, study_id: int, actor: str) -> None:
    """After a result, propose the next trial if the study is active, within budget, idle, and not waiting
    for a neighbourhood search."""
    if not ctx.auto_propose:
        return
    study = session.get(Study, study_id)
    if study.status != "active" or study.grid_id is None or neighbourhoods.waiting_for(session, study):
        return
    total = queries.count(session, study.id)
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

