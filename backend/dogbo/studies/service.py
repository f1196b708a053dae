from __future__ import annotations

from pathlib import Path

from dogbo_sim.spaces import get_space
from pydantic import ValidationError
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.core.errors import conflict, invalid
from dogbo.grids import service as grids
from dogbo.grids.models import Grid
from dogbo.statuses import GridStatus, StudyStatus, TrialOrigin
from dogbo.studies.models import Study
from dogbo.studies.schemas import StudyCreate, StudyOut
from dogbo.trials import lifecycle
from dogbo.trials.models import Trial

# A study's look-up and its revision live with its row, below the trials domain (``trials.study``); named here too.
from dogbo.trials.study import _REVISION as _REVISION
from dogbo.trials.study import get_study as get_study
from dogbo.trials.study import revision as revision


def create_study(session: Session, data_dir: Path, spec: StudyCreate, actor: str, chunk_size: int) -> Study:
    if session.scalar(select(Study.id).where(Study.name == spec.name)) is not None:
        raise conflict(f"a study named {spec.name!r} already exists; choose another name")
    grid_id = spec.grid_id
    if grid_id is not None:
        grid = session.get(Grid, grid_id)
        if grid is None:
            raise invalid(f"grid_id {grid_id} does not exist")
        if grid.space != spec.space:
            raise invalid(f"grid {grid_id} is of space {grid.space!r}, the study is {spec.space!r}")
        if grid.status == GridStatus.CANCELLED:
            raise invalid(f"grid {grid_id} was cancelled before it was complete; choose another grid or give "
                          "'grid' to build a new one")
    elif spec.grid is not None:
        grid_id = grids.create_grid(session, data_dir, spec.grid, chunk_size).id
    study = Study(
        name=spec.name, space=spec.space, safe_lower=spec.safe_lower, safe_upper=spec.safe_upper,
        profile=spec.profile, seconds=spec.seconds, cost_kind=spec.cost_kind, kernel=spec.kernel,
        acquisition=spec.acquisition,
        hyper_policy=spec.hyper_policy, hyper_threshold=spec.hyper_threshold, initial_random=spec.initial_random,
        neighbourhood=spec.neighbourhood, fall_risk=spec.fall_risk,
        seed=spec.seed, grid_id=grid_id, robot=spec.robot.model_dump(mode="json"), trial_budget=spec.trial_budget,
    )
    session.add(study)
    try:
        session.flush()
    except IntegrityError:
        raise conflict(f"a study named {spec.name!r} already exists; choose another name") from None
    record(session, actor, "study", study.id, "create", after=spec.model_dump(mode="json"))
    return study


def study_out(session: Session, study: Study) -> StudyOut:
    counts = dict(session.execute(
        select(Trial.status, func.count()).where(Trial.study_id == study.id).group_by(Trial.status)).all())
    # An excluded trial (an operator's choice, or a flagged result held out: trials.plausibility) is never best.
    best = session.scalar(select(func.min(Trial.cost)).where(Trial.study_id == study.id,
                                                            Trial.status.in_(lifecycle.SCORED),
                                                            Trial.excluded.is_(False)))
    data = {c: getattr(study, c) for c in StudyOut.model_fields if hasattr(study, c)}
    return StudyOut.model_validate({**data, "parameter_names": get_space(study.space).names,
                                    "trial_counts": counts, "best_cost": best})


def list_studies(session: Session, include_archived: bool = False) -> list[Study]:
    q = select(Study).order_by(Study.id)
    return list(session.scalars(q if include_archived else q.where(Study.status != StudyStatus.ARCHIVED)))


def copy_spec(session: Session, study: Study, name: str) -> StudyCreate:
    """What creates a study with ``study``'s settings under ``name``: the same grid (not rebuilt) and its known
    controllers (its baseline trials' parameters) as baselines; none of its trials."""
    grid = session.get(Grid, study.grid_id) if study.grid_id is not None else None
    if grid is not None and grid.status == GridStatus.CANCELLED:
        raise conflict(f"study {study.id}'s grid {grid.id} was cancelled before it was complete, so a copy could "
                       "not propose from it; create a new study with a new grid instead", status=grid.status)
    baselines = list(session.scalars(select(Trial.params).where(
        Trial.study_id == study.id, Trial.origin == TrialOrigin.BASELINE).order_by(Trial.number)))
    try:
        return StudyCreate(
            name=name, space=study.space, safe_lower=study.safe_lower, safe_upper=study.safe_upper,
            profile=study.profile, seconds=study.seconds, cost_kind=study.cost_kind, kernel=study.kernel,
            acquisition=study.acquisition, hyper_policy=study.hyper_policy, hyper_threshold=study.hyper_threshold,
            initial_random=study.initial_random, baselines=baselines, neighbourhood=study.neighbourhood,
            seed=study.seed, grid_id=study.grid_id, robot=study.robot, trial_budget=study.trial_budget,
            fall_risk=study.fall_risk)
    except ValidationError as exc:  # settings today's rules refuse (made under older ones)
        raise invalid(f"study {study.id}'s settings cannot be copied as they are: "
                      f"{exc.errors()[0]['msg']}; create the study from the form instead") from None


def _check_version(study: Study, version: int) -> None:
    if study.version != version:
        raise conflict(f"study {study.id} changed since version {version} (now {study.version}); reload and retry",
                       version=study.version)


def _set(session: Session, study: Study, field: str, value: object, version: int, actor: str) -> Study:
    """One setting changed if the caller saw the study's current ``version``; audited as ``field``."""
    _check_version(study, version)
    before = getattr(study, field)
    setattr(study, field, value)
    study.version += 1
    record(session, actor, "study", study.id, field, before={field: before}, after={field: value})
    return study


def set_setting(session: Session, study: Study, field: str, value: object, version: int, actor: str) -> Study:
    """``_set`` for the study's other modules (e.g. ``studies.log_mapping``)."""
    return _set(session, study, field, value, version, actor)


def set_status(session: Session, study: Study, status: str, version: int, actor: str) -> Study:
    return _set(session, study, "status", status, version, actor)


def set_fall_risk(session: Session, study: Study, fall_risk: float, version: int, actor: str) -> Study:
    """The risk the study's next proposals may carry (proposals already made keep theirs, as shown)."""
    return _set(session, study, "fall_risk", fall_risk, version, actor)
