"""Simulation jobs on Dask: a LocalCluster by default, or an existing scheduler.

The database is the record of what is done. Jobs are submitted from rows: grid chunks, and ``SimJob`` rows
of the kinds registered with a ``JobHandler`` (``register``, where the app is wired). Their results come back
through one writer thread that stores them and updates the rows, so after a crash or restart ``resume``
resubmits exactly the rows that are not done, and a result that arrives twice is written once.

Grid builds run in their own thread (``submit_grid``): the points file, the chunk rows a request did not
make, and the claims (rows marked running, a batch per short write transaction) happen there, and the Dask
submissions outside any transaction. A watchdog thread notices a pool without workers: it reports it
(``pool_state``) and, for the local pool, restarts the workers and resubmits what has no live job.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import queue
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from distributed import Client, LocalCluster
from distributed.core import Status
from dogbo_sim.grid_chunk import run_grid_chunk
from dogbo_sim.local_worker import LocalWorker
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.core.config import Settings
from dogbo.core.db import Database, utcnow
from dogbo.core.tls import check_scheduler_address, security
from dogbo.grids import chunks as grid_chunks
from dogbo.grids import service as grids
from dogbo.grids import storage as grid_storage
from dogbo.grids.models import Grid, GridChunk
from dogbo.grids.schemas import PoolState
from dogbo.jobs.handlers import JobHandler
from dogbo.jobs.models import SimJob
from dogbo.statuses import GridStatus, JobStatus

log = logging.getLogger(__name__)

MIN_WINDOW = 32
# A Dask future's own states (``distributed.Future.status``), not ours: what the writer thread does with a result.
DASK_CANCELLED, DASK_LOST, DASK_FINISHED = "cancelled", "lost", "finished"
_closing: set[asyncio.Future] = set()  # nannies being closed by the watchdog (kept referenced until done)


class Dispatcher:
    def __init__(self, settings: Settings, db: Database) -> None:
        self.settings = settings
        self.db = db
        self.cluster: LocalCluster | None = None
        if settings.scheduler:
            if not settings.allow_plain_scheduler:
                check_scheduler_address(settings.scheduler, settings.tls_dir)
            sec = security(settings.tls_dir) if settings.tls_dir else None
            self.client = Client(settings.scheduler, timeout="20s", security=sec)
        else:
            self.cluster = LocalCluster(n_workers=settings.n_workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
            self.client.register_plugin(LocalWorker())  # the server's loop before the simulations; no Ctrl-C
        self._lock = threading.Lock()
        self._futures: dict[str, Any] = {}  # every live future by key
        self._chunks: dict[int, tuple[int, Any]] = {}  # chunk id -> (grid id, its live future)
        self._jobs: dict[int, Any] = {}  # SimJob id -> its live future
        self._cancelled: set[int] = set()  # grids cancelled while this process runs
        self._queued: set[int] = set()  # grids waiting for the builder thread
        self._rows_complete: set[int] = set()  # grids whose chunk rows all exist
        self.handlers: dict[str, JobHandler] = {}  # SimJob kind -> its handler (``register``)
        self._resumed = False  # SimJobs are resubmitted only once ``resume`` has run
        self._results: queue.Queue[tuple[str, int, Any] | None] = queue.Queue()
        self._grid_queue: queue.Queue[int | None] = queue.Queue()
        # The watchdog's view of the pool.
        self._stop = threading.Event()
        self._pool_workers = settings.n_workers if self.cluster is not None else 0
        self._empty_since: float | None = None
        self._last_restart = 0.0
        self._restarts = 0
        self._pool_error: str | None = None
        # Outcomes a full disk kept from the database: written again each watchdog round until they are (``_write``).
        self._unrecorded: list[tuple[Callable[[Session], None], str, Callable[[], None] | None]] = []
        self._threads = [threading.Thread(target=self._drain, name="dogbo-results", daemon=True),
                         threading.Thread(target=self._build_grids, name="dogbo-grids", daemon=True),
                         threading.Thread(target=self._watch_pool, name="dogbo-pool-watchdog", daemon=True)]
        for t in self._threads:
            t.start()

    def register(self, kind: str, handler: JobHandler) -> None:
        """How SimJobs of ``kind`` run and store their results; before ``resume``."""
        self.handlers[kind] = handler

    # -- submission ---------------------------------------------------------------------------------
    def _track(self, kind: str, ident: int, future: Any, grid_id: int | None = None) -> None:
        with self._lock:
            doomed = grid_id is not None and grid_id in self._cancelled
            if not doomed:
                self._futures[future.key] = future
                if kind == "chunk":
                    self._chunks[ident] = (grid_id, future)
                else:
                    self._jobs[ident] = future
        if doomed:  # the grid was cancelled while this batch was being submitted
            future.cancel()
            return
        future.add_done_callback(lambda f: self._results.put((kind, ident, f)))

    def submit_grid(self, grid_id: int) -> None:
        """Build a grid in the background: its points file, missing chunk rows, and jobs for its open chunks
        that have none in flight, up to the window. Safe to call again (a retry, a resume, a pool restart)."""
        with self._lock:
            if grid_id in self._queued:
                return
            self._queued.add(grid_id)
        self._grid_queue.put(grid_id)

    def _window(self) -> int:
        """Chunks of one grid in flight at once: enough to keep every worker busy while the rest wait as
        pending rows (a huge grid is not thousands of Dask tasks, nor a long submission)."""
        return max(MIN_WINDOW, 4 * self._pool_workers)

    def _build_grids(self) -> None:
        while True:
            grid_id = self._grid_queue.get()
            if grid_id is None:
                return
            with self._lock:
                self._queued.discard(grid_id)
            try:
                self._build_grid(grid_id)
            except Exception:  # one bad grid must not stop the others
                log.exception("submitting grid %s failed", grid_id)

    def _build_grid(self, grid_id: int) -> None:
        with self.db.session(write=False) as s:
            grid = s.get(Grid, grid_id)
            if grid is None or grid.status != GridStatus.BUILDING:
                return
            spec = (grid.space, grid.profile, grid.seconds, grid.variant, grid.variants, grid.seed)
            rows_missing = grid_id not in self._rows_complete and grid_chunks.missing_chunk_rows(s, grid) > 0
        try:
            points = np.load(grid_storage.ensure_points(self.settings.data_dir, grid), mmap_mode="r")
        except OSError as exc:  # a full disk: the grid fails with the reason, and a retry builds it
            self._fail_grid(grid_id, files.failure_reason(exc, f"grid {grid_id}'s points file"))
            return
        while rows_missing:  # the chunk rows the creating request left to us, a batch per transaction
            with self.db.session() as s:
                current = s.get(Grid, grid_id)
                if current.status != GridStatus.BUILDING:
                    return
                rows_missing = grid_chunks.add_chunk_rows(s, current, grid_chunks.ROW_BATCH) > 0
        self._rows_complete.add(grid_id)
        after: int | None = -1
        while after is not None:
            with self._lock:
                in_flight = {cid for cid, (gid, _) in self._chunks.items() if gid == grid_id}
            room = self._window() - len(in_flight)
            if room <= 0:
                return
            with self.db.session() as s:
                claimed, after = grid_chunks.claim_chunks(s, grid_id, after, in_flight, limit=room)
            if claimed:
                self._submit_chunks(grid_id, claimed, spec, points)
        self._settle_if_idle(grid)

    def _submit_chunks(self, grid_id: int, claimed: list[grid_chunks.Claimed], spec: tuple, points: np.ndarray) -> None:
        """One ``map`` per batch: the scheduler takes the whole batch in one message, not one per chunk."""
        space, profile, seconds, variant, variants, seed = spec
        n = len(claimed)
        futures = self.client.map(run_grid_chunk, [space] * n, [points[c.start:c.stop].tolist() for c in claimed],
                                  [profile] * n, [seconds] * n, [variant] * n, [None] * n, [variants] * n,
                                  [seed] * n,
                                  key=[f"grid{grid_id}-chunk{c.index}-try{c.attempts}" for c in claimed],
                                  retries=self.settings.task_retries, pure=False)
        for c, future in zip(claimed, futures, strict=True):
            self._track("chunk", c.id, future, grid_id)

    def _settle_if_idle(self, grid: Grid) -> None:
        """A building grid with no open chunk left (the server died after its last result, before it was
        marked complete): write its table, then settle it."""
        with self.db.session(write=False) as s:
            current = s.get(Grid, grid.id)
            if current is None or current.status != GridStatus.BUILDING:
                return
            p = grids.progress(s, current)
        if p.chunks_done + p.chunks_failed + p.chunks_cancelled < p.chunks_total:
            return
        if p.chunks_done == p.chunks_total:
            try:
                grid_storage.write_table(self.settings.data_dir, grid)
            except OSError as exc:
                self._fail_grid(grid.id, files.failure_reason(exc, f"grid {grid.id}'s table"))
                return
        self._write(lambda s: grid_chunks.settle_grid(s, self.settings.data_dir, grid.id), f"grid {grid.id}'s end")

    def _fail_grid(self, grid_id: int, reason: str) -> None:
        log.error("grid %s failed: %s", grid_id, reason)
        self._write(lambda s: grid_chunks.fail_grid(s, grid_id, reason), f"grid {grid_id}'s failure")

    def _write(self, unit: Callable[[Session], None], what: str, then: Callable[[], None] | None = None) -> None:
        """One short write transaction of a job's outcome, then ``then``. On a full disk (the database cannot
        grow) it is kept and written again each watchdog round until it is: once space is freed, what happened
        shows; were the server stopped first, the database still has the work open and ``resume`` runs it."""
        try:
            with self.db.session() as s:
                unit(s)
        except Exception as exc:
            if not files.is_disk_full(exc):
                raise
            log.error("%s could not be recorded (the disk of the data directory is full); trying again", what)
            with self._lock:
                self._unrecorded.append((unit, what, then))
            return
        if then is not None:
            then()

    def _write_unrecorded(self) -> None:
        with self._lock:
            waiting, self._unrecorded = self._unrecorded, []
        for i, (unit, what, then) in enumerate(waiting):
            try:
                with self.db.session() as s:
                    unit(s)
            except Exception as exc:
                if not files.is_disk_full(exc):
                    log.exception("%s could not be recorded", what)
                    continue
                with self._lock:  # still full: these wait, in their order, before any that came since
                    self._unrecorded[:0] = waiting[i:]
                return
            log.warning("%s recorded once the disk had room again", what)
            if then is not None:
                then()

    def submit_job(self, job_id: int, spec_json: str) -> None:
        """Submit a SimJob row with its spec JSON."""
        with self.db.session() as s:
            job = s.get(SimJob, job_id)
            if job is None or job.status == JobStatus.DONE:
                return
            job.attempts += 1
            kind, key = job.kind, f"{job.kind}-job{job_id}-try{job.attempts}"
        future = self.client.submit(self.handlers[kind].run, spec_json, key=key, retries=self.settings.task_retries,
                                    pure=False)
        self._track(kind, job_id, future)

    def resume(self) -> int:
        """Resubmit every job the database says is not done (grids in the background); returns how many."""
        self._resumed = True
        with self.db.session(write=False) as s:
            building = grid_chunks.building_grids(s)
            open_chunks = grid_chunks.open_chunk_count(s)
            job_ids = list(s.scalars(select(SimJob.id).where(SimJob.status == JobStatus.PENDING)))
        for g in building:
            self.submit_grid(g.id)
        for job_id in job_ids:
            self.submit_job(job_id, self._spec_json(job_id))
        return open_chunks + len(job_ids)

    def _spec_json(self, job_id: int) -> str:
        with self.db.session(write=False) as s:
            job = s.get(SimJob, job_id)
            return self.handlers[job.kind].spec(s, job)

    def _resubmit_lost(self) -> None:
        """Everything the database says is open and that has no live job (after the pool was restarted)."""
        with self.db.session(write=False) as s:
            building = [g.id for g in grid_chunks.building_grids(s)]
            job_ids = list(s.scalars(select(SimJob.id).where(SimJob.status == JobStatus.PENDING)))
        for grid_id in building:
            self.submit_grid(grid_id)
        with self._lock:
            lost = [j for j in job_ids if j not in self._jobs]
        if self._resumed:
            for job_id in lost:
                self.submit_job(job_id, self._spec_json(job_id))

    def cancel_grid(self, grid_id: int) -> int:
        """Cancel the grid's jobs (after its rows were marked cancelled): the scheduler drops them, so the
        workers take the next work. Returns how many were in flight."""
        with self._lock:
            self._cancelled.add(grid_id)
            doomed = [f for gid, f in self._chunks.values() if gid == grid_id]
        if doomed:
            self.client.cancel(doomed)
        return len(doomed)

    # -- results ------------------------------------------------------------------------------------
    def _forget(self, kind: str, ident: int, future: Any) -> int | None:
        """Drop a finished future; for a chunk, returns its grid when the grid's window has room again."""
        with self._lock:
            self._futures.pop(future.key, None)
            if kind != "chunk":
                if getattr(self._jobs.get(ident), "key", None) == future.key:
                    del self._jobs[ident]
                return None
            grid_id, live = self._chunks.get(ident, (None, None))
            if live is None or live.key != future.key:
                return None
            del self._chunks[ident]
            if grid_id in self._cancelled:
                return None
            left = sum(1 for gid, _ in self._chunks.values() if gid == grid_id)
            return grid_id if left <= self._window() // 2 else None

    def _drain(self) -> None:
        while True:
            item = self._results.get()
            if item is None:
                return
            kind, ident, future = item
            top_up = self._forget(kind, ident, future)
            if future.status == DASK_CANCELLED:
                continue
            if future.status == DASK_LOST:  # it finished, but its result died with its worker before it was fetched
                self._run_again(kind, ident)
                continue
            try:
                error = None if future.status == DASK_FINISHED else repr(future.exception())
                value = future.result() if error is None else None
                if kind == "chunk":
                    self._store_chunk(ident, value, error)
                else:
                    self._store_job(ident, value, error)
            except Exception:  # a bad result must not stop the writer
                log.exception("storing the result of %s %s failed", kind, ident)
            if top_up is not None:  # after storing, so the next pass sees this chunk done
                self.submit_grid(top_up)

    def _run_again(self, kind: str, ident: int) -> None:
        """Submit a lost chunk or job again: the database still has it open (it is not a failure, and it takes
        none of its retries)."""
        log.warning("%s %s: its result was lost with its worker; running it again", kind, ident)
        if kind != "chunk":
            self.submit_job(ident, self._spec_json(ident))
            return
        with self.db.session(write=False) as s:
            chunk = s.get(GridChunk, ident)
            grid_id = chunk.grid_id if chunk is not None and chunk.status in grid_chunks.OPEN else None
        if grid_id is not None:
            self.submit_grid(grid_id)  # claims the open chunks that have no live job, this one among them

    def _store_job(self, job_id: int, value: str | None, error: str | None) -> None:
        """One short transaction: the handler stores the result (or leaves the failure on its rows) and the job
        is marked done (or failed); then the handler's ``after``. On a full disk it waits, in memory, until there
        is room (``_write``)."""
        with self.db.session(write=False) as s:
            job = s.get(SimJob, job_id)
            if job is None:
                return
            handler = self.handlers[job.kind]

        def unit(s: Session) -> None:
            job = s.get(SimJob, job_id)
            if job is None or job.status == JobStatus.DONE:
                return
            if error is None:
                handler.store(s, self.settings.data_dir, job, value)
                job.status, job.finished_at = JobStatus.DONE, utcnow()
            else:
                job.status, job.error, job.finished_at = JobStatus.FAILED, error, utcnow()
                handler.failed(s, job, error)

        after = handler.after
        self._write(unit, f"the result of {handler.panel} job {job_id}",
                    then=(lambda: after(job_id)) if after is not None else None)

    def _store_chunk(self, chunk_id: int, value: Any, error: str | None) -> None:
        """Files first, outside any write transaction (the chunk's, and the grid's table if this chunk is its
        last), then one short transaction marks the chunk done (and the grid complete)."""
        data = self.settings.data_dir
        reason = f"failed after {self.settings.task_retries} retries: {error}"
        if error is None:
            with self.db.session(write=False) as s:
                chunk = s.get(GridChunk, chunk_id)
                if chunk is None or chunk.status not in grid_chunks.OPEN:
                    return
                grid_id, index, rows = chunk.grid_id, chunk.index, chunk.stop - chunk.start
                columns = grid_storage.columns_of(chunk.grid)
                last = grid_chunks.completes_grid(s, chunk_id)
            try:
                grid_storage.write_chunk_file(data, grid_id, index, rows, value, columns)
            except ValueError as exc:
                reason = f"a result that cannot be stored: {exc}"
            except OSError as exc:  # a full disk: the chunk fails with the reason, and a retry runs it again
                reason = files.failure_reason(exc, "its results")
            else:
                table_error = None
                if last is not None:
                    try:
                        grid_storage.write_table(data, last)
                    except OSError as exc:
                        table_error = files.failure_reason(exc, f"grid {grid_id}'s table")
                        log.error("grid %s failed: %s", grid_id, table_error)

                def done(s: Session) -> None:
                    if table_error is not None:  # the chunk is done; the grid waits for a retry to write its table
                        grid_chunks.fail_grid(s, grid_id, table_error)
                    grid_chunks.store_chunk_result(s, data, chunk_id, value)

                self._write(done, f"chunk {chunk_id}'s result")
                return
        self._write(lambda s: grid_chunks.mark_chunk_failed(s, data, chunk_id, reason), f"chunk {chunk_id}'s failure")

    def pending(self) -> int:
        with self._lock:
            return len(self._futures)

    def workers(self) -> list[dict[str, Any]]:
        info = self.client.scheduler_info(n_workers=-1)
        processing = self.client.processing()
        return [
            {"address": addr, "name": str(w.get("name")), "threads": w.get("nthreads"),
             "memory_limit": w.get("memory_limit"), "tasks": len(processing.get(addr, ()))}
            for addr, w in info.get("workers", {}).items()
        ]

    # -- the pool watchdog --------------------------------------------------------------------------
    def _watch_pool(self) -> None:
        interval = min(1.0, self.settings.no_worker_timeout / 4)
        while not self._stop.wait(interval):
            try:
                self._check_pool()
            except Exception:
                log.exception("the pool watchdog failed")
            try:
                self._write_unrecorded()
            except Exception:
                log.exception("writing the outcomes a full disk kept back failed")

    def _check_pool(self) -> None:
        try:
            n, error = len(self.client.nthreads()), None
        except Exception as exc:  # an unreachable scheduler counts as no workers
            n, error = 0, f"{type(exc).__name__}: {exc}"
        now = time.monotonic()
        with self._lock:
            self._pool_workers, self._pool_error = n, error
            if n:
                if self._empty_since is not None:
                    log.warning("simulation workers are back (%d) after %.0f s", n, now - self._empty_since)
                self._empty_since = None
                return
            if self._empty_since is None:
                self._empty_since = now
            lost_for = now - self._empty_since
        timeout = self.settings.no_worker_timeout
        if lost_for < timeout or now - self._last_restart < timeout:
            return
        if self.cluster is None:
            log.error("no simulation workers for %.0f s on the scheduler %s", lost_for, self.settings.scheduler)
            self._last_restart = now  # log once per period
            return
        self._restart_local_workers(lost_for)

    def _restart_local_workers(self, lost_for: float) -> None:
        with self._lock:
            self._restarts += 1
            self._last_restart = time.monotonic()
        log.error("no simulation workers for %.0f s: restarting the local pool (restart %d)", lost_for,
                  self._restarts)
        assert self.cluster is not None
        self.cluster.sync(_revive_local, self.cluster, self.settings.n_workers, callback_timeout=60)
        self._resubmit_lost()

    def pool_state(self) -> PoolState:
        now = time.monotonic()
        with self._lock:
            n, since, restarts, error = self._pool_workers, self._empty_since, self._restarts, self._pool_error
        lost_for = None if since is None else round(now - since, 1)
        ok = lost_for is None or lost_for < self.settings.no_worker_timeout
        message = None
        if not ok:
            message = f"no simulation workers for {lost_for:.0f} s"
            if error:
                message += f" (the scheduler does not answer: {error})"
            if self.cluster is not None:
                message += "; restarting the local workers" + (f" (restart {restarts})" if restarts else "")
            else:
                message += (f"; start workers for the scheduler {self.settings.scheduler} "
                            "('dogbo worker --scheduler ...')")
        return PoolState(kind="local" if self.cluster is not None else "scheduler", workers=n, ok=ok,
                         no_workers_for_s=lost_for, restarts=restarts, message=message)

    def close(self) -> None:
        self._stop.set()
        self._grid_queue.put(None)
        self._results.put(None)
        for t in self._threads:
            t.join(timeout=5)
        try:
            self.client.close(timeout=5)
        finally:
            if self.cluster is not None:
                self.cluster.close(timeout=10)


async def _revive_local(cluster: LocalCluster, n_workers: int) -> None:
    """Bring a LocalCluster back to ``n_workers``: a worker process that never connected (hung in start-up)
    is killed, so its nanny starts a fresh one; a nanny that gave up is dropped, and ``scale`` makes a new
    one for its place. Runs on the cluster's event loop."""
    connected = {ws.name for ws in cluster.scheduler.workers.values()}
    for name, nanny in list(cluster.workers.items()):
        if name in connected:
            continue
        pid = nanny.pid
        if nanny.status == Status.running and pid:
            log.warning("killing worker process %s (never connected); its nanny restarts it", pid)
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        else:
            log.warning("replacing worker %s (its nanny is %s)", name, nanny.status.name)
            cluster.workers.pop(name, None)
            task = asyncio.ensure_future(nanny.close(reason="dogbo-pool-watchdog"))
            _closing.add(task)
            task.add_done_callback(_closing.discard)
    cluster.scale(n_workers)
