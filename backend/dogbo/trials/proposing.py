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
from dogbo.core.errors import conflict, invalid
from dogbo.grids.models import Grid
from dogbo.jobs.models import SimJob
from dogbo.proposers.base import Proposal
from dogbo.proposers.neighbourhood import Neighbourhood
from dogbo.proposers.neighbourhood import propose as neighbourhood_propose
from dogbo.proposers.registry import get_proposer
from dogbo.statuses import GridStatus, JobStatus, PreviewStatus, StudyStatus, TrialOrigin, TrialStatus
from dogbo.trials import lifecycle, neighbourhoods, previews, queries, repeats, replacements, withdrawal
from dogbo.trials.models import Trial
from dogbo.trials.schemas import ManualTrialCreate, TrialOut
from dogbo.trials.study import Study, get_study
from dogbo.trials.study import revision as study_revision

if TYPE_CHECKING:
    from dogbo.core.writes import WriteQueue
    from dogbo.jobs.service import Jobs

log = logging.getLogger(__name__)
# Plans made on a read session before one is recorded in the same transaction as its fit (the study kept
# changing under them: notes edits, previews finishing).
PLAN_TRIES = 3


@dataclass
class TrialContext:
    """What trial services need beyond the session: where files go and how jobs are dispatched."""

    data_dir: Path
    jobs: Jobs
    auto_propose: bool = True


def _enqueue_preview(session: Session, ctx: TrialContext, study: Study, trial: Trial) -> None:
    trial.preview_status = PreviewStatus.PENDING
    ctx.jobs.enqueue(session, previews.KIND, trial.id, previews.preview_job(session, study, trial).model_dump_json())


def _require_active(study: Study) -> None:
    if study.status != StudyStatus.ACTIVE:
        raise conflict(f"study {study.id} is {study.status}; set it active to propose or add trials",
                       status=study.status)


@dataclass(frozen=True)
class Plan:
    """The optimizer's next trials for a study as it stood at ``revision`` (``trials.study.revision``)."""

    study_id: int
    revision: str
    proposals: list[Proposal]
    nearby: Neighbourhood | None


def plan(session: Session, ctx: TrialContext, study: Study, count: int) -> Plan:
    """What to propose next, read-only: the checks that may refuse it (409), then the model's pick. Fitting the
    model takes tens to hundreds of ms: it runs on a read session, outside any write transaction."""
    _require_active(study)
    revision = study_revision(session, study.id)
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
        raise conflict(f"the simulator is still searching around {searching.origin} trial #{searching.number} "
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
                            study.initial_random, study.fall_risk)
    held = list(session.scalars(select(Trial).where(Trial.study_id == study.id, Trial.status.in_(lifecycle.OCCUPYING))))
    # One neighbour at a time: the next is chosen with the robot's score of the last.
    neighbour_pending = any(t.origin == TrialOrigin.NEIGHBOURHOOD and t.status in lifecycle.PENDING for t in held)
    nearby = None if neighbour_pending else neighbourhoods.load(session, ctx.data_dir, study, [t.params for t in held])
    seen = queries.observations(session, study, grid)
    # The grid's proposals withdrawn by their previews as many times in a row as the server withdraws: the next stays
    # near the controllers that walked on the robot, if the study has searched around one.
    stay_near = withdrawal.in_a_row(session, study.id) >= withdrawal.MAX_IN_A_ROW
    proposals = neighbourhood_propose(proposer, table, cands, seen, pending, count, rng, nearby, stay_near)
    return Plan(study.id, revision, proposals, nearby)


def record_plan(session: Session, ctx: TrialContext, plan: Plan, actor: str) -> list[Trial] | None:
    """The plan's trials, each with its preview job; None (nothing written) when the study has changed since
    the plan was made: then plan again."""
    if study_revision(session, plan.study_id) != plan.revision:
        return None
    study = session.get(Study, plan.study_id)
    made = []
    for p in plan.proposals:
        # A neighbour is off the grid and brings its own grid-window row (the preview need not redo it).
        nearby = plan.nearby
        row = nearby.grid_rows[nearby.index_of(p.params)] if p.grid_index is None and nearby else None
        trial = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=p.params,
                      grid_index=p.grid_index, origin=p.origin, status=TrialStatus.PROPOSED, proposal=p.seen,
                      grid_row=row)
        session.add(trial)
        session.flush()
        record(session, actor, "trial", trial.id, "propose", after={"params": p.params, "grid_index": p.grid_index})
        # A card holding its trial runs already (a neighbour's) is judged now; a grid proposal once its preview is in.
        again = repeats.replace_with_repeat(session, study, trial, actor) if (
            (p.seen.get("walk") or {}).get("preview") is not None) else None
        if again is None:
            _enqueue_preview(session, ctx, study, trial)
        made.append(again or trial)
    return made


def propose(writes: WriteQueue, ctx: TrialContext, study_id: int, count: int, actor: str) -> list[TrialOut]:
    """The next ``count`` trials: planned on a read session, recorded in a short write that checks the study
    has not changed meanwhile (planned again if it has, up to ``PLAN_TRIES`` times; then planned and recorded
    in one transaction, which holds the write lock for the fit). A study that has a walker and no search yet
    starts the search around it first (``neighbourhoods.search_around_walker``): then the answer is 409,
    "searching", and the proposal follows the search. From a thread, not the event loop."""
    start_walker_search(writes, ctx, study_id)
    for _ in range(PLAN_TRIES):
        with writes.db.session(write=False) as read:
            made_plan = plan(read, ctx, get_study(read, study_id), count)

        def write(session: Session, made_plan: Plan = made_plan) -> list[TrialOut] | None:
            trials = record_plan(session, ctx, made_plan, actor)
            return None if trials is None else [queries.trial_out(session, t) for t in trials]

        made = writes.run_sync(write)
        if made is not None:
            return made

    def plan_and_write(session: Session) -> list[TrialOut]:
        trials = record_plan(session, ctx, plan(session, ctx, get_study(session, study_id), count), actor)
        assert trials is not None  # planned in this transaction: nothing changed since
        return [queries.trial_out(session, t) for t in trials]

    return writes.run_sync(plan_and_write)


def start_walker_search(writes: WriteQueue, ctx: TrialContext, study_id: int) -> bool:
    """Whether a search around the study's first walker was enqueued now."""
    with writes.db.session(write=False) as read:
        study = read.get(Study, study_id)
        if (study is None or study.grid_id is None or study.neighbourhood <= 0
                or neighbourhoods.has_search(read, study)):
            return False

    def write(session: Session) -> bool:
        study = session.get(Study, study_id)
        return study.status == StudyStatus.ACTIVE and neighbourhoods.search_around_walker(
            session, ctx.jobs, study) is not None

    return writes.run_sync(write)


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
                      origin=TrialOrigin.BASELINE, status=TrialStatus.PROPOSED,
                      proposal={"kernel": "baseline", "why": why})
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
    trial = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=params,
                  origin=TrialOrigin.MANUAL, status=TrialStatus.PROPOSED, notes=spec.notes,
                  proposal={"kernel": "manual"})
    session.add(trial)
    session.flush()
    _enqueue_preview(session, ctx, study, trial)
    record(session, actor, "trial", trial.id, "create manual", after={"params": params})
    return trial


def after_job(writes: WriteQueue, ctx: TrialContext, job_id: int) -> None:
    """After a neighbourhood search's result is stored (done or failed): it may be what its study waited for
    before its next proposal (the baseline scored meanwhile)."""
    with writes.db.session(write=False) as session:
        job = session.get(SimJob, job_id)
        if job is None or job.status not in (JobStatus.DONE, JobStatus.FAILED):
            return
        study_id = session.get(Trial, job.trial_id).study_id
        if queries.unscored_baseline(session, session.get(Study, study_id)) is not None:
            return
    auto_propose(writes, ctx, study_id, "the neighbourhood search")


def after_preview(writes: WriteQueue, ctx: TrialContext, job_id: int) -> None:
    """After a preview is stored: a proposal the server withdrew (``trials.withdrawal``) gets another in its place,
    as the operator asked for one (whether or not results propose by themselves), while the study can."""
    with writes.db.session(write=False) as session:
        job = session.get(SimJob, job_id)
        trial = session.get(Trial, job.trial_id) if job is not None else None
        if (trial is None or not trial.withdrawn or replacements.replaced(trial)
                or not _can_propose(session, trial.study_id)):
            return
        study_id, number = trial.study_id, trial.number
    _propose_or_record(writes, ctx, study_id, f"auto (in place of #{number}, withdrawn)")


def auto_propose(writes: WriteQueue, ctx: TrialContext, study_id: int, actor: str) -> None:
    """After a result (committed: it stands whatever happens here), propose the next trial if the study is
    active, within budget, idle, and not waiting for a neighbourhood search. A proposal that cannot be made (the
    safe box used up, a failed fit) is recorded in the audit log instead. From a thread, not the event loop."""
    if not ctx.auto_propose:
        return
    with writes.db.session(write=False) as session:
        if not _wants_proposal(session, study_id):
            return
    _propose_or_record(writes, ctx, study_id, f"auto (after {actor})", after_search=True)


def _propose_or_record(writes: WriteQueue, ctx: TrialContext, study_id: int, who: str,
                       after_search: bool = False) -> None:
    """One proposal by the server; one that cannot be made is recorded in the audit log instead. With
    ``after_search``, none now if this starts the search around the study's first walker: it follows the search
    (``after_job``)."""
    try:
        if after_search and start_walker_search(writes, ctx, study_id):
            return
        propose(writes, ctx, study_id, 1, who)
    except Exception as exc:
        log.warning("study %s: no automatic proposal (%s): %s", study_id, who, exc)
        error = getattr(exc, "message", None) or f"{type(exc).__name__}: {exc}"
        writes.run_sync(lambda session: record(session, who, "study", study_id, "auto-propose failed",
                                               after={"error": error}))


def _can_propose(session: Session, study_id: int) -> bool:
    """Active, with a complete grid, within budget and not waiting for a neighbourhood search."""
    study = session.get(Study, study_id)
    if study.status != StudyStatus.ACTIVE or study.grid_id is None or neighbourhoods.waiting_for(session, study):
        return False
    grid = session.get(Grid, study.grid_id)
    return queries.count(session, study.id) < study.trial_budget and grid.status == GridStatus.COMPLETE


def _wants_proposal(session: Session, study_id: int) -> bool:
    """``_can_propose``, and idle: no trial proposed, approved or running."""
    busy = session.scalar(select(func.count()).where(Trial.study_id == study_id,
                                                     Trial.status.in_(lifecycle.PENDING))) or 0
    return busy == 0 and _can_propose(session, study_id)
