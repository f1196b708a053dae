from __future__ import annotations

from typing import Annotated

import anyio
from fastapi import APIRouter, File, Form, Query, UploadFile
from fastapi.responses import HTMLResponse
from pydantic import BaseModel
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.auth.deps import Operator, Runner, Viewer
from dogbo.core.bounds import IdPath, Version
from dogbo.core.config import Settings
from dogbo.core.errors import invalid
from dogbo.core.writes import WritesDep, transaction
from dogbo.deps import ReadSessionDep, SettingsDep
from dogbo.grids import chunk_jobs
from dogbo.jobs.deps import JobsDep
from dogbo.jobs.schemas import JobsSummary
from dogbo.studies import diagnostics, log_mapping, report, service
from dogbo.studies.diagnostics_schemas import StudyModel
from dogbo.studies.schemas import (
    FallRiskChange,
    LogMappingOut,
    StudyCopy,
    StudyCreate,
    StudyOut,
    StudyStatusChange,
)
from dogbo.trials import proposing
from dogbo.trials.deps import TrialContextDep
from dogbo.trials.log_formats.check import LogCheck, check_log
from dogbo.trials.log_formats.mapping import DEFAULT_MAPPING, study_mapping
from dogbo.trials.models import Trial
from dogbo.trials.proposing import TrialContext

router = APIRouter(prefix="/studies", tags=["studies"])


@router.post("", status_code=201)
@transaction
def create_study(body: StudyCreate, session: Session, settings: SettingsDep, who: Operator,
                 ctx: TrialContextDep) -> StudyOut:
    return _create(body, session, settings, who.name, ctx)


def _create(body: StudyCreate, session: Session, settings: Settings, actor: str, ctx: TrialContext) -> StudyOut:
    study = service.create_study(session, settings.data_dir, body, actor, settings.chunk_size)
    if body.baselines:
        proposing.create_baselines(session, ctx, study, body.baselines, actor)
    if body.grid is not None:
        ctx.jobs.fill_after_commit(session, chunk_jobs.KIND, study.grid_id)
    return service.study_out(session, study)


@router.post("/{study_id}/copy", status_code=201)
@transaction
def copy_study(study_id: IdPath, body: StudyCopy, session: Session, settings: SettingsDep, who: Operator,
               ctx: TrialContextDep) -> StudyOut:
    """A new study with this one's settings (the same grid, not rebuilt; its known controllers again as
    baselines) and none of its trials."""
    spec = service.copy_spec(session, service.get_study(session, study_id), body.name)
    return _create(spec, session, settings, who.name, ctx)


@router.get("")
def list_studies(session: ReadSessionDep, _: Viewer,
                 include_archived: bool = Query(False, description="also the archived studies")) -> list[StudyOut]:
    return [service.study_out(session, s) for s in service.list_studies(session, include_archived)]


@router.get("/{study_id}")
def get_study(study_id: IdPath, session: ReadSessionDep, _: Viewer) -> StudyOut:
    return service.study_out(session, service.get_study(session, study_id))


@router.post("/{study_id}/status")
@transaction
def set_status(study_id: IdPath, body: StudyStatusChange, session: Session, who: Operator) -> StudyOut:
    study = service.set_status(session, service.get_study(session, study_id), body.status, body.version, who.name)
    return service.study_out(session, study)


@router.post("/{study_id}/fall-risk")
@transaction
def set_fall_risk(study_id: IdPath, body: FallRiskChange, session: Session, who: Operator) -> StudyOut:
    """The predicted fall probability the study's next proposals may carry (0.1: at least 90% likely to walk)."""
    study = service.set_fall_risk(session, service.get_study(session, study_id), body.fall_risk, body.version,
                                  who.name)
    return service.study_out(session, study)


@router.get("/{study_id}/log-mapping")
def get_log_mapping(study_id: IdPath, session: ReadSessionDep, _: Viewer) -> LogMappingOut:
    """Where each scored column is in the study's robot's own logs (bags, .mat files); the default without one."""
    return log_mapping.mapping_out(service.get_study(session, study_id))


@router.put("/{study_id}/log-mapping")
async def put_log_mapping(
        study_id: IdPath, session: ReadSessionDep, who: Operator, writes: WritesDep,
        mapping: Annotated[str, Form(description="the mapping as JSON (GET's `mapping`); empty or null: the default")],
        version: Annotated[Version, Form(description="the study's version you saw")],
        sample: Annotated[UploadFile | None, File(description="a log of the robot: saved only if the mapping reads "
                                                              "it and the scorer takes it")] = None) -> LogMappingOut:
    """Set the study's log mapping, tried first on a sample log when one is sent (422 with the report if it fails)."""
    parsed = log_mapping.parse_mapping(mapping)
    check = None
    if sample is not None:
        check = await anyio.to_thread.run_sync(check_log, sample.file, parsed or DEFAULT_MAPPING)
        if not check.ok:
            raise invalid(f"the sample log does not fit this mapping, nothing was saved: {check.error}",
                          check=check.model_dump(mode="json"))

    def save(write: Session) -> LogMappingOut:
        return log_mapping.mapping_out(log_mapping.set_mapping(write, study_id, parsed, version, who.name), check)

    return await writes.run(save)


@router.post("/{study_id}/log-mapping/check")
async def check_log_mapping(
        study_id: IdPath, session: ReadSessionDep, _: Runner,
        sample: Annotated[UploadFile, File(description="a log of the robot (bag, .mat or CSV)")],
        mapping: Annotated[str | None, Form(description="a mapping to try (JSON); default: the study's")] = None,
) -> LogCheck:
    """What a mapping (the study's, or one to try) finds in a sample log; changes nothing."""
    parsed = log_mapping.parse_mapping(mapping) if mapping is not None else None
    chosen = parsed or study_mapping(service.get_study(session, study_id).log_mapping)
    return await anyio.to_thread.run_sync(check_log, sample.file, chosen)


@router.get("/{study_id}/model")
def study_model(study_id: IdPath, session: ReadSessionDep, _: Viewer,
                x: str | None = Query(None, description="the map's first parameter (default: the most important)"),
                y: str | None = Query(None, description="its second (default: the next most important)"),
                bins: int | None = Query(None, ge=2, le=40, description="map bins per axis (default: about four "
                                         "candidates a cell, 4 to 16)")
                ) -> StudyModel:
    """What the study's model says, for its plots: the GP its grid proposals use (the study's kernel, features,
    hyperparameters and prior mean, fitted to the scored trials; pending trials not counted; a known controller's
    neighbours are ranked by a model of their own, not shown here), read back over the grid's candidates (grid
    rows in the safe box that no trial holds; over 100,000 of them, a random subset seeded by the study's
    seed, ``points``).

    - ``importance``: per parameter, the first-order share of the variance of the predicted mean over the
      candidates (a Sobol index estimated by binning the candidates by that parameter: the variance of the
      slice's bin means over the variance of all predictions). It measures the model, whatever the kernel:
      the DoG kernels compare simulated phi, so they have no length scales over parameters (``lengthscale``
      is given only for se, and for dog_cost's parameter features).
    - ``slices``: per parameter, the candidates in equal bins over the safe box: the average predicted cost,
      +/- the bin's average posterior standard deviation, and the best (lowest) predicted cost.
    - ``contour``: the candidates binned over parameters ``x`` and ``y``: per cell the average and the lowest
      predicted cost (null: no grid point in the cell). The DoG kernels predict only where phi is known, so
      the map bins the grid's predictions instead of inventing values between them.
    - ``trials``: each scored trial's cost against its leave-one-out prediction (closed form: the model
      without that trial, hyperparameters, standardization and features kept), with ``loo`` their RMSE and
      rank correlation.

    For a log-cost kernel (``scale``) averages and spreads are taken on log(1 + cost) and mapped to costs.
    409 without a model yet (fewer than 2 scored trials, grid not complete, kernel random); 422 for an unknown
    or repeated parameter."""
    return diagnostics.study_model(session, service.get_study(session, study_id), x, y, bins)


@router.get("/{study_id}/jobs")
def study_jobs(study_id: IdPath, session: ReadSessionDep, _: Viewer, sim_jobs: JobsDep) -> JobsSummary:
    """This study's simulation jobs (its trials' previews and searches, its grid's chunks; a grid two studies share
    counts in both), with the shared pool's workers and jobs in flight."""
    study = service.get_study(session, study_id)
    return sim_jobs.summary(session, study.id, select(Trial.id).where(Trial.study_id == study.id), study.grid_id)


@router.get("/{study_id}/report", response_class=HTMLResponse,
            responses={200: {"content": {"text/html": {}}, "description": "the report, one self-contained page"},
                       404: {"content": {"application/json": {}}, "description": "no such study"}})
def study_report(study_id: IdPath, session: ReadSessionDep, _: Viewer,
                 download: bool = Query(False, description="as an attachment named study_ID_NAME_report.html")
                 ) -> HTMLResponse:
    """The study summed up on one printable page (no scripts, the chart inline): its settings, the best controller
    with its parameters and units, the cost history, the model's leave-one-out check and every trial. The study
    page shows it; ``dogbo study report ID`` writes it as HTML or PDF."""
    study = service.get_study(session, study_id)
    name = report.file_name_for(study.id, study.name)
    headers = {"Content-Disposition": f'attachment; filename="{name}"'} if download else None
    return HTMLResponse(report.render(session, study), headers=headers)


class Revision(BaseModel):
    revision: str


@router.get("/{study_id}/revision")
async def revision(study_id: IdPath, session: ReadSessionDep, _: Viewer) -> Revision:
    """A cheap token that changes whenever anything the study page shows changes (a trial move, a note, a
    preview or grid chunk finishing): browsers poll it and reload only what differs. It reads
    ``{last change}.{finished previews}.{finished grid chunks}.{grid status}.{study version}``, the last
    change being an audit entry id (``changed_since`` of the trial list)."""
    # Async: one statement of index seeks, cheaper on the event loop than a trip to the thread pool.
    return Revision(revision=service.revision(session, study_id))
