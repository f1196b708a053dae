"""The simulator's search around each baseline trial (``dogbo_sim.neighbourhood``): one job per baseline,
run by the worker pool while the operator runs the baseline on the robot; its rows are a file in the data
directory, and they join the study's proposals (``proposers.neighbourhood``) once the job is done.

A study without a baseline (a cold start) gets one search too, around its first controller that walked on the
robot (``search_around_walker``): before it, every proposal is a jump on the grid; after it, the study can stay
near a controller this robot walks with whenever the grid's candidates are riskier.

A baseline that fell on the robot is no controller to stay near: its search's neighbours are not proposed, the
study does not wait for it, and the study searches around its first walker as a cold one does. The search is a
CMA-ES on the nominal model around the centre, so its neighbours keep what made the centre fall (the held-out
robots of benchmarks/fewer_falls.py whose defaults fell then fell on 2 neighbours of them in a row)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from dogbo_sim.neighbourhood import NeighbourhoodJob, NeighbourRow
from pydantic import TypeAdapter
from sqlalchemy import ColumnElement, Select, and_, not_, select
from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.core import files
from dogbo.grids.models import Grid
from dogbo.jobs.models import SimJob
from dogbo.jobs.service import Jobs
from dogbo.proposers.neighbourhood import Neighbourhood
from dogbo.statuses import JobStatus, SearchStatus, TrialStatus
from dogbo.trials.models import Trial
from dogbo.trials.specs import grid_window_spec, trial_spec
from dogbo.trials.study import Study

log = logging.getLogger(__name__)
KIND = "neighbourhood"
ROWS = TypeAdapter(list[NeighbourRow])


def path(data_dir: Path, trial_id: int) -> Path:
    return data_dir / "neighbourhoods" / f"trial_{trial_id}.json"


def job_spec(session: Session, study: Study, trial: Trial) -> NeighbourhoodJob:
    grid = session.get(Grid, study.grid_id) if study.grid_id is not None else None
    window = grid_window_spec(study, grid) if grid is not None else None
    # The search replaces the specs' parameters with each point's. On a robust table its cheapest walkers also run
    # on the table's variants (the same ones: the grid's seed), for the walk model.
    return NeighbourhoodJob(centre=trial.params, trial=trial_spec(study, "default"), grid_window=window,
                            lower=study.safe_lower, upper=study.safe_upper, evaluations=study.neighbourhood,
                            seed=(study.seed + trial.number) % 2**31, cost_kind=study.cost_kind,  # type: ignore[arg-type]
                            variants=grid.variants if grid is not None else 0,
                            variants_seed=grid.seed if grid is not None else 0)


def spec_json(session: Session, job: SimJob) -> str:
    """A search's spec JSON, from its baseline trial."""
    trial = session.get(Trial, job.trial_id)
    return job_spec(session, session.get(Study, trial.study_id), trial).model_dump_json()


def _note(trial: Trial, **values: object) -> None:
    """What the baseline's card shows of its search (in its proposal record)."""
    trial.proposal = {**trial.proposal, "neighbourhood": {**trial.proposal.get("neighbourhood", {}), **values}}


def mark_pending(trial: Trial, simulations: int) -> None:
    _note(trial, status=SearchStatus.PENDING, simulations=simulations)


def _standing(study: Study) -> tuple[ColumnElement[bool], ...]:
    """The study's searches that count (joined to their trials): not around a rejected baseline (a controller the
    operator will not run), nor around a trial that fell on the robot (the module's docstring) unless that fall is
    excluded from the model."""
    return (Trial.study_id == study.id, SimJob.kind == KIND, Trial.status != TrialStatus.REJECTED,
            not_(and_(Trial.fell.is_(True), Trial.excluded.is_(False))))


def has_search(session: Session, study: Study) -> bool:
    """Whether the study has a search that counts (``_standing``), of any status."""
    return session.scalar(select(SimJob.id).join(Trial, SimJob.trial_id == Trial.id)
                          .where(*_standing(study)).limit(1)) is not None


def search_around_walker(session: Session, jobs: Jobs, study: Study) -> Trial | None:
    """Enqueue the search around the study's best scored walker, if the study searches (``study.neighbourhood``
    > 0) and has no search yet, of any status; the trial searched around, or None."""
    if study.neighbourhood <= 0 or has_search(session, study):
        return None
    walker = session.scalars(select(Trial).where(
        Trial.study_id == study.id, Trial.status == TrialStatus.COMPLETED, Trial.fell.is_(False),
        Trial.excluded.is_(False), Trial.cost.is_not(None)).order_by(Trial.cost, Trial.number)).first()
    if walker is None:
        return None
    spec = job_spec(session, study, walker)
    mark_pending(walker, spec.evaluations)
    jobs.enqueue(session, KIND, walker.id, spec.model_dump_json())
    record(session, "server", "trial", walker.id, "neighbourhood search",
           after={"why": "the study's first controller that walked on the robot", "simulations": spec.evaluations})
    return walker


def store(session: Session, data_dir: Path, job: SimJob, result_json: str) -> None:
    rows = ROWS.validate_json(result_json)
    with files.written_whole(path(data_dir, job.trial_id)) as tmp:
        tmp.write_text(json.dumps([r.model_dump() for r in rows]))
    walkers = [r.sim_cost for r in rows[1:] if not r.fell]
    trial = session.get(Trial, job.trial_id)
    _note(trial, status=SearchStatus.DONE, simulations=len(rows), centre_sim_cost=rows[0].sim_cost,
          best_sim_cost=min(walkers) if walkers else None, walkers=len(walkers))
    # Audited: the study page's revision moves, so browsers show the search's end.
    record(session, "simulator", "trial", trial.id, "neighbourhood search done", after=trial.proposal["neighbourhood"])


def mark_failed(session: Session, job: SimJob, error: str) -> None:
    trial = session.get(Trial, job.trial_id)
    if trial is not None:
        _note(trial, status=SearchStatus.FAILED, error=error)
        record(session, "simulator", "trial", trial.id, "neighbourhood search failed", after={"error": error})


def _searches(study: Study, status: JobStatus) -> Select[tuple[Trial]]:
    return (select(Trial).join(SimJob, SimJob.trial_id == Trial.id)
            .where(*_standing(study), SimJob.status == status).order_by(Trial.number))


def waiting_for(session: Session, study: Study) -> Trial | None:
    """The first trial (a baseline, or the first walker of a cold study) whose search has not finished, if any."""
    return session.scalars(_searches(study, JobStatus.PENDING)).first()


def load(session: Session, data_dir: Path, study: Study, tried: list[list[float]]) -> Neighbourhood | None:
    """Every finished search of the study (around its baselines, or its first walker) as one set of neighbours,
    less those around a trial that fell on the robot; None without any."""
    rows: list[dict] = []
    for trial in session.scalars(_searches(study, JobStatus.DONE)):
        file = path(data_dir, trial.id)
        if not file.exists():  # e.g. a database restored without its data directory: no neighbours, no error
            log.warning("the neighbourhood search of trial %s has no results file %s", trial.id, file)
            continue
        rows.extend(json.loads(file.read_text()))
    return Neighbourhood.from_rows(rows, tried) if rows else None
