"""The FastAPI application: migrations before serving, the Dask dispatcher, routers under /api/v1."""

from __future__ import annotations

import gc
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager

import anyio
from dogbo_sim.contract import Trajectory
from dogbo_sim.neighbourhood import run_neighbourhood_json
from dogbo_sim.preview import run_preview_json
from fastapi import APIRouter, FastAPI, Query, Request
from pydantic import BaseModel, Field

from dogbo.audit.router import router as audit_router
from dogbo.auth.router import router as auth_router
from dogbo.core import files
from dogbo.core.bounds import MAX_INT, document_integer_bounds_as_ints
from dogbo.core.config import Settings
from dogbo.core.db import Database, upgrade
from dogbo.core.errors import ERROR_RESPONSES, install_handlers
from dogbo.core.limits import BodyLimit
from dogbo.core.writes import HookThread, WriteAdmission, WriteQueue
from dogbo.grids.chunk_jobs import GridChunkJobs
from dogbo.grids.router import router as grids_router
from dogbo.jobs.dispatch import Dispatcher
from dogbo.jobs.handlers import JobHandler
from dogbo.jobs.router import router as jobs_router
from dogbo.jobs.service import Jobs
from dogbo.jobs.sim_jobs import SimJobs
from dogbo.meta import Meta, meta
from dogbo.service.web_ui import mount_frontend
from dogbo.studies.router import router as studies_router
from dogbo.trials import neighbourhoods, previews
from dogbo.trials.proposing import TrialContext, after_job, after_preview
from dogbo.trials.replays import ReplaySource, replay_of
from dogbo.trials.router import router as trials_router
from dogbo.viewer.routes import router as viewer_router
from dogbo.viewer.scene_server import SceneServerHolder

API_PREFIX = "/api/v1"
CHECKPOINT_EVERY_S = 1.0  # the WAL copied back into the database file off the write path (core/db.py)


class Health(BaseModel):
    status: str = Field(description="ok while the server answers")
    writes_waiting: int = Field(description="write requests queued for the writer now")
    write_lock_ms: dict[str, float] = Field(description=(
        "the write lock's hold times over the last 10,000 write transactions, ms: count, p50, p99, max; last: "
        "the number of this server's last write"))


def register_jobs(dispatcher: Dispatcher, writes: WriteQueue, ctx: TrialContext) -> None:
    """Each kind of simulation job: what workers run, and where its results land (in this order on the jobs
    panel)."""
    dispatcher.register(GridChunkJobs(dispatcher))
    # A preview that fell may withdraw its proposal (trials.withdrawal): another takes its place.
    dispatcher.register(SimJobs(previews.KIND, JobHandler(
        run=run_preview_json, spec=previews.spec_json, store=previews.store, failed=previews.mark_failed,
        panel="previews", after=lambda job_id: after_preview(writes, ctx, job_id)), dispatcher))
    # A finished neighbourhood search may be what an idle study waits for: propose then.
    dispatcher.register(SimJobs(neighbourhoods.KIND, JobHandler(
        run=run_neighbourhood_json, spec=neighbourhoods.spec_json, store=neighbourhoods.store,
        failed=neighbourhoods.mark_failed, panel="neighbourhood_searches",
        after=lambda job_id: after_job(writes, ctx, job_id)), dispatcher))


def create_app(settings: Settings, on_ready: Callable[[FastAPI], None] | None = None) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        files.remove_temporaries(settings.data_dir)  # what a crash (or a full disk, before) left half-written
        await anyio.to_thread.run_sync(upgrade, settings.database_url)
        app.state.db = Database(settings.database_url, checkpoint_every=CHECKPOINT_EVERY_S)
        hooks = app.state.db.run_hooks = HookThread()
        app.state.writes = WriteQueue(app.state.db)
        dispatcher = await anyio.to_thread.run_sync(Dispatcher, settings, app.state.db)
        app.state.jobs = Jobs(dispatcher)
        ctx = TrialContext(settings.data_dir, app.state.jobs, settings.auto_propose)
        register_jobs(dispatcher, app.state.writes, ctx)
        app.state.resumed = await anyio.to_thread.run_sync(app.state.jobs.resume)

        def replay(trial_id: int, source: ReplaySource) -> tuple[str, Trajectory]:
            with app.state.db.session(write=False) as session:
                return replay_of(session, trial_id, source)

        app.state.viewer = SceneServerHolder(replay, settings.viewer_port)
        if on_ready:
            on_ready(app)
        # Everything loaded so far (torch, BoTorch, SQLAlchemy, the app) lives as long as the server: out of the
        # collector's sight, a full collection no longer walks it (they took 130-380 ms, the loop stopped, under a
        # burst of writes: /health's worst answer and the edits' p99).
        gc.collect()
        gc.freeze()
        try:
            yield
        finally:
            if (demo_stop := getattr(app.state, "demo_stop", None)) is not None:
                demo_stop.set()  # the stand-in robot stops before the server it calls
            await anyio.to_thread.run_sync(app.state.viewer.close)
            await anyio.to_thread.run_sync(app.state.writes.close)
            await anyio.to_thread.run_sync(hooks.close)
            await anyio.to_thread.run_sync(dispatcher.close)
            app.state.db.dispose()
            print("DoG-BO stopped: every answered write is in the database", flush=True)

    app = FastAPI(title="DoG-BO", version="0.1.0", lifespan=lifespan, docs_url=None, redoc_url=None,  # web.py: /docs
                  description="Bayesian optimization of walking controllers with the Determinants-of-Gait kernel.")
    app.state.settings = settings
    app.add_middleware(BodyLimit)
    app.add_middleware(WriteAdmission)  # outermost: a write over the limit costs nothing more
    install_handlers(app)
    document_integer_bounds_as_ints(app)
    api = APIRouter(prefix=API_PREFIX, responses=ERROR_RESPONSES)

    @api.get("/health", tags=["meta"])
    async def health(request: Request, writes_since: int = Query(0, ge=0, le=MAX_INT, description=(
            "the write lock's figures only for the writes after this one (a monitor passes the last 'last' "
            "it saw)"))) -> Health:
        """Answered on the event loop (no thread, no database), so it answers under any load: with the writes
        waiting now and how long the last write transactions held the write lock."""
        writes = request.app.state.writes
        return Health(status="ok", writes_waiting=writes.pending, write_lock_ms=writes.db.held_ms(writes_since))

    @api.get("/spaces", tags=["meta"])
    def spaces() -> Meta:
        """The controller spaces (names, units, what each parameter does, bounds, hand-tuned defaults), the
        named speed profiles, and the study form's choices with their help and defaults."""
        return meta()

    for router in (studies_router, trials_router, grids_router, jobs_router, audit_router):
        api.include_router(router)
    app.include_router(api)
    app.include_router(auth_router, responses=ERROR_RESPONSES)
    app.include_router(viewer_router)
    mount_frontend(app)
    return app
