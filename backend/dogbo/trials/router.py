from __future__ import annotations

from typing import Annotated

import anyio
from dogbo_sim.contract import JobResult
from fastapi import APIRouter, File, Form, Query, Request, Response, UploadFile
from pydantic import BaseModel, Field
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.auth.deps import Operator, Runner, Viewer
from dogbo.core import files
from dogbo.core.bounds import MAX_INT, IdPath, OffsetQuery, Version
from dogbo.core.errors import ServiceError, not_found
from dogbo.core.writes import ReadAfter, WriteQueue, WritesDep, transaction
from dogbo.deps import ReadSessionDep
from dogbo.statuses import PreviewStatus
from dogbo.trials import exclusion, export, log_results, proposing, queries, results, robot_logs, transitions
from dogbo.trials.deps import TrialContextDep
from dogbo.trials.models import Trial
from dogbo.trials.proposing import TrialContext
from dogbo.trials.replays import ReplaySource, replay_of, viewer_path
from dogbo.trials.schemas import (
    AbortAction,
    ExclusionUpdate,
    ManualTrialCreate,
    NotesUpdate,
    ProposeRequest,
    ReasonAction,
    ResultSummary,
    TrialOut,
    TrialPage,
    Versioned,
)
from dogbo.trials.study import Study, get_study

router = APIRouter(tags=["trials"])
REPLAY_DOC = ("optional: replay frames of the run for the 3-D view, JSON {hz, columns, frames} with columns "
              "t, x, z, pitch, hip_0, knee_0, hip_1, knee_1 (base pose and joint angles)")


# Async: the list is what browsers and scripts poll, and a trip to the thread pool cost a fifth of its CPU; its
# query holds the GIL on either thread.
@router.get("/studies/{study_id}/trials", response_model=TrialPage)
async def list_trials(study_id: IdPath, session: ReadSessionDep, _: Viewer,
                      status: str | None = Query(None, description="comma-separated statuses, e.g. approved"),
                      order: str = Query("number", max_length=40, description=(
                          f"{', '.join(queries.SORTS)} or param:K (the K-th parameter, from 0); a leading - for "
                          "descending; trials without the value come last either way")),
                      origin: str | None = Query(None, max_length=200, description=(
                          f"comma-separated origins: {', '.join(queries.ORIGINS)}")),
                      outcome: str | None = Query(None, max_length=40, description=(
                          f"comma-separated outcomes: {', '.join(queries.OUTCOMES)}")),
                      notes: str | None = Query(None, max_length=200, description="only trials whose notes contain "
                                                                                   "this text (any case)"),
                      limit: int = Query(100, ge=1, le=10_000), offset: OffsetQuery = 0,
                      changed_since: int | None = Query(None, ge=0, le=MAX_INT, description=(
                          "only trials changed after this audit entry (the first part of the study's revision)")),
                      ids: str | None = Query(None, max_length=100_000, description=(
                          "only these trials (comma-separated ids; with changed_since: these and the changed ones), "
                          "e.g. those whose previews were pending"))) -> Response:
    if session.connection().scalar(select(Study.id).where(Study.id == study_id)) is None:
        raise not_found("study", study_id)
    # Built straight from the rows (byte-identical to TrialPage's JSON): the list is what browsers and
    # scripts poll.
    return Response(queries.list_trials_json(session, study_id, status, limit, offset, order, changed_since,
                                             _ids(ids), origin, outcome, notes), media_type="application/json")


def _ids(text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        ids = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ServiceError(422, f"ids must be comma-separated trial ids, got {text[:100]!r}") from None
    if any(i < 1 or i > MAX_INT for i in ids) or len(ids) > 10_000:
        raise ServiceError(422, f"ids must be at most 10,000 trial ids, each from 1 to {MAX_INT}")
    return ids


@router.get("/studies/{study_id}/export", response_class=Response,
            responses={200: {"content": {"text/csv": {}, "application/json": {}}}})
def export_trials(study_id: IdPath, session: ReadSessionDep, _: Viewer,
                  format: str = Query("csv", pattern="^(csv|json)$", description="csv or json")) -> Response:
    """Every trial of the study: CSV (a column per parameter) or JSON (the full records)."""
    study = get_study(session, study_id)
    name = f"study_{study.id}_trials.{format}"
    headers = {"Content-Disposition": f'attachment; filename="{name}"'}
    if format == "csv":
        return Response(export.as_csv(session, study), media_type="text/csv", headers=headers)
    return Response(export.as_json(session, study, queries.trial_out), media_type="application/json",
                    headers=headers)


class ViewerOut(BaseModel):
    path: str = Field(description="the trial's 3-D view on this server (the study page embeds it); the same "
                                  "sign-in as the UI opens it")
    url: str = Field(description="the same page as a whole address, as this request reached the server")


@router.post("/trials/{trial_id}/viewer")
def open_viewer(trial_id: IdPath, session: ReadSessionDep, _: Viewer, request: Request,
                source: Annotated[ReplaySource, Query(description="preview (the simulation) or robot (the run's "
                                                                  "replay frames)")] = "preview") -> ViewerOut:
    """Where the trial's simulated preview, or its robot run, replays in 3-D: each browser that opens it gets a
    scene of its own. Refused (409) while the trial has nothing to replay."""
    replay_of(session, trial_id, source)
    path = viewer_path(trial_id, source)
    return ViewerOut(path=path, url=str(request.base_url).rstrip("/") + path)


@router.post("/studies/{study_id}/proposals", status_code=201)
async def propose(study_id: IdPath, body: ProposeRequest, who: Operator, writes: WritesDep,
                  ctx: TrialContextDep) -> list[TrialOut]:
    # The model is fitted in the thread pool on a read session; only recording the trials writes.
    return await anyio.to_thread.run_sync(proposing.propose, writes, ctx, study_id, body.count, who.name)


@router.post("/studies/{study_id}/trials", status_code=201, response_model=TrialOut)
@transaction
def create_manual(study_id: IdPath, body: ManualTrialCreate, session: Session, who: Operator,
                  ctx: TrialContextDep) -> Response:
    trial = proposing.create_manual(session, ctx, get_study(session, study_id), body, who.name)
    return _answer_after(trial.id, status_code=201)


@router.get("/trials/{trial_id}", response_model=TrialOut)
async def get_trial(trial_id: IdPath, session: ReadSessionDep, _: Viewer) -> Response:
    return _answer(session, trial_id)


def _answer(session: Session, trial_id: int, status_code: int = 200) -> Response:
    """What every trial endpoint answers: the trial's ``TrialOut`` JSON, built from its row (``trial_json``)."""
    return Response(queries.trial_json(session, trial_id), status_code=status_code, media_type="application/json")


def _answer_after(trial_id: int, status_code: int = 200) -> ReadAfter:
    """``_answer`` from a write: read once the write has committed, outside the write lock."""
    return ReadAfter(lambda read: _answer(read, trial_id, status_code))


@router.get("/trials/{trial_id}/preview", response_model=JobResult)
def get_preview(trial_id: IdPath, session: ReadSessionDep, _: Viewer) -> Response:
    """The full preview simulation: gait record, DoG, costs and the replay trajectory (the stored file, a
    ``JobResult`` as the worker wrote it)."""
    trial = queries.get_trial(session, trial_id)
    if trial.preview_status != PreviewStatus.DONE or not trial.preview_path:
        raise ServiceError(409, f"the preview of trial {trial_id} is {trial.preview_status}",
                           status=trial.preview_status)
    return Response(files.resolve_in(session, trial.preview_path).read_bytes(), media_type="application/json")


@router.post("/trials/{trial_id}/approve", response_model=TrialOut)
@transaction
def approve(trial_id: IdPath, body: Versioned, session: Session, who: Operator) -> Response:
    trial = transitions.approve(session, queries.get_trial(session, trial_id), body.version, who.name)
    return _answer_after(trial.id)


@router.post("/trials/{trial_id}/reject", response_model=TrialOut)
@transaction
def reject(trial_id: IdPath, body: ReasonAction, session: Session, who: Operator) -> Response:
    trial = transitions.reject(session, queries.get_trial(session, trial_id), body.version, body.reason, who.name)
    return _answer_after(trial.id)


@router.post("/trials/{trial_id}/start", response_model=TrialOut)
@transaction
def start(trial_id: IdPath, body: Versioned, session: Session, who: Runner) -> Response:
    """Claim an approved trial for the robot (it becomes running)."""
    trial = transitions.start(session, queries.get_trial(session, trial_id), body.version, who.name)
    return _answer_after(trial.id)


@router.post("/trials/{trial_id}/abort", response_model=TrialOut)
async def abort(trial_id: IdPath, body: AbortAction, who: Runner, writes: WritesDep, ctx: TrialContextDep) -> Response:
    scored = await writes.run(lambda s: _scored(s, results.abort(s, queries.get_trial(s, trial_id), body, who.name)))
    return await _then_propose(writes, ctx, scored, who.name)


@router.post("/trials/{trial_id}/fail", response_model=TrialOut)
@transaction
def fail(trial_id: IdPath, body: ReasonAction, session: Session, who: Runner) -> Response:
    trial = transitions.fail(session, queries.get_trial(session, trial_id), body.version, body.reason, who.name)
    return _answer_after(trial.id)


@router.post("/trials/{trial_id}/retry", response_model=TrialOut)
@transaction
def retry(trial_id: IdPath, body: Versioned, session: Session, who: Operator) -> Response:
    trial = transitions.retry(session, queries.get_trial(session, trial_id), body.version, who.name)
    return _answer_after(trial.id)


@router.post("/trials/{trial_id}/result", response_model=TrialOut)
async def post_result(trial_id: IdPath, body: ResultSummary, who: Runner, writes: WritesDep,
                      ctx: TrialContextDep) -> Response:
    """Score a running trial from a summary (or correct a completed one; the old result stays in the audit
    log)."""
    scored = await writes.run(lambda s: _scored(s, results.post_summary(s, queries.get_trial(s, trial_id), body,
                                                                        who.name)))
    return await _then_propose(writes, ctx, scored, who.name)


def _scored(session: Session, trial: Trial) -> ReadAfter:
    study_id, trial_id = trial.study_id, trial.id
    return ReadAfter(lambda read: (study_id, queries.trial_json(read, trial_id)))


async def _then_propose(writes: WriteQueue, ctx: TrialContext, scored: tuple[int, bytes], actor: str) -> Response:
    """After a result has committed, the study's next proposal (``proposing.auto_propose``), before the answer:
    a runner that asks next finds it."""
    study_id, answer = scored
    await anyio.to_thread.run_sync(proposing.auto_propose, writes, ctx, study_id, actor)
    return Response(answer, media_type="application/json")


@router.post("/trials/{trial_id}/result/log", description=robot_logs.__doc__, response_model=TrialOut)
async def post_log(trial_id: IdPath, session: ReadSessionDep, who: Runner, writes: WritesDep, ctx: TrialContextDep,
                   file: Annotated[UploadFile, File(description="the robot log: CSV, a ROS 2 bag (MCAP or SQLite3) or "
                                                                  "a MATLAB .mat file (v5 or v7.3)")],
                   version: Annotated[Version, Form()],
                   fell: Annotated[bool | None, Form(description="override the fall detection")] = None,
                   replay: Annotated[UploadFile | None, File(description=REPLAY_DOC)] = None) -> Response:
    # Parsed and scored on a read session in the thread pool; only the last, short step writes
    # (trials.log_results).
    def score() -> log_results.ScoredLog:
        return log_results.score_upload(session, ctx.data_dir, queries.get_trial(session, trial_id), file.file,
                                        version, fell, replay.file.read() if replay is not None else None)

    scored = await anyio.to_thread.run_sync(score)
    answer = await writes.run(lambda write: _scored(write, log_results.complete_with_log(write, scored, who.name)))
    return await _then_propose(writes, ctx, answer, who.name)


@router.patch("/trials/{trial_id}/notes", response_model=TrialOut)
@transaction
def update_notes(trial_id: IdPath, body: NotesUpdate, session: Session, who: Operator) -> Response:
    transitions.update_notes(session, trial_id, body.notes, body.notes_version, who.name)
    return _answer_after(trial_id)


@router.post("/trials/{trial_id}/exclusion", response_model=TrialOut)
@transaction
def set_exclusion(trial_id: IdPath, body: ExclusionUpdate, session: Session, who: Operator) -> Response:
    """Exclude a scored trial from the model and the best cost without deleting it (``excluded`` true), or include
    it again (false: how a flagged result is accepted). The reason stays with the trial and in the audit log."""
    trial = exclusion.set_exclusion(session, queries.get_trial(session, trial_id), body.version, body.excluded,
                                    body.reason, who.name)
    return _answer_after(trial.id)
