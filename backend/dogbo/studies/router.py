from __future__ import annotations

from fastapi import APIRouter, Request
from pydantic import BaseModel

from dogbo.core.bounds import IdPath
from dogbo.deps import Operator, ReadSessionDep, SessionDep, SettingsDep, Viewer
from dogbo.studies import service
from dogbo.studies.schemas import StudyCreate, StudyOut, StudyStatusChange
from dogbo.trials import service as trials

router = APIRouter(prefix="/studies", tags=["studies"])


@router.post("", status_code=201)
def create_study(body: StudyCreate, session: SessionDep, settings: SettingsDep, who: Operator,
                 request: Request) -> StudyOut:
    study = service.create_study(session, settings.data_dir, body, who.name, settings.chunk_size)
    if body.baselines:
        ctx = trials.TrialContext(settings.data_dir, request.app.state.jobs.submit_job, settings.auto_propose)
        trials.create_baselines(session, ctx, study, body.baselines, who.name)
    if body.grid is not None:
        request.app.state.jobs.dispatch_grid_after_commit(session, study.grid_id)
    return service.study_out(session, study)


@router.get("")
def list_studies(session: SessionDep, _: Viewer) -> list[StudyOut]:
    return [service.study_out(session, s) for s in service.list_studies(session)]


@router.get("/{study_id}")
def get_study(study_id: IdPath, session: SessionDep, _: Viewer) -> StudyOut:
    return service.study_out(session, service.get_study(session, study_id))


@router.post("/{study_id}/status")
def set_status(study_id: IdPath, body: StudyStatusChange, session: SessionDep, who: Operator) -> StudyOut:
    study = service.set_status(session, service.get_study(session, study_id), body.status, body.version, who.name)
    return service.study_out(session, study)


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
