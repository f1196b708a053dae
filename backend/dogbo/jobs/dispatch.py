"""Simulation jobs on Dask: a LocalCluster by default, or an existing scheduler.

The database is the record of what is done. Jobs are submitted from rows (grid chunks, preview jobs);
their results come back through one writer thread that stores them and updates the rows, so after a
crash or restart ``resume`` resubmits exactly the rows that are not done, and a result that arrives
twice is written once.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from distributed import Client, LocalCluster
from dogbo_sim.grid_chunk import run_grid_chunk, run_preview_json
from dogbo_sim.neighbourhood import run_neighbourhood_json
from sqlalchemy import select

from dogbo.core.config import Settings
from dogbo.core.db import Database, utcnow
from dogbo.core.tls import check_scheduler_address, security
from dogbo.grids import service as grids
from dogbo.grids.models import GridChunk
from dogbo.jobs.models import SimJob

log = logging.getLogger(__name__)
# What a worker runs for each kind of SimJob: spec JSON in, result JSON out.
JOB_FUNCTIONS: dict[str, Callable[[str], str]] = {"preview": run_preview_json,
                                                  "neighbourhood": run_neighbourhood_json}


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
                                        host="127.0.0.1", dashboard_address=None, silence_logs=logging.WARNING)
            self.client = Client(self.cluster)
        self._futures: dict[str, Any] = {}
        self._lock = threading.Lock()
        self._results: queue.Queue[tuple[str, int, Any] | None] = queue.Queue()
        # (kind, id) after each stored result: "chunk", or the SimJob's kind ("preview", "neighbourhood")
        self.listeners: list[Callable[[str, int], None]] = []
        self._writer = threading.Thread(target=self._drain, name="dogbo-results", daemon=True)
        self._writer.start()

    # -- submission ---------------------------------------------------------------------------------
    def _track(self, kind: str, ident: int, future: Any) -> None:
        with self._lock:
            self._futures[future.key] = future
        future.add_done_callback(lambda f: self._results.put((kind, ident, f)))

    def submit_chunks(self, chunk_ids: list[int]) -> None:
        with self.db.session() as s:
            for chunk_id in chunk_ids:
                chunk = s.get(GridChunk, chunk_id)
                if chunk is None or chunk.status == "done":
                    continue
                grid = chunk.grid
                points = grids.chunk_points(self.settings.data_dir, chunk).tolist()
                chunk.status, chunk.attempts = "running", chunk.attempts + 1
                future = self.client.submit(
                    run_grid_chunk, grid.space, points, grid.profile, grid.seconds, grid.variant,
                    key=f"grid{grid.id}-chunk{chunk.index}-try{chunk.attempts}", retries=self.settings.task_retries,
                    pure=False,
                )
                self._track("chunk", chunk.id, future)

    def submit_job(self, job_id: int, spec_json: str) -> None:
        """Submit a SimJob row (a preview or a neighbourhood search) with its spec JSON."""
        with self.db.session() as s:
            job = s.get(SimJob, job_id)
            if job is None or job.status == "done":
                return
            job.attempts += 1
            kind, key = job.kind, f"{job.kind}-job{job_id}-try{job.attempts}"
        future = self.client.submit(JOB_FUNCTIONS[kind], spec_json, key=key, retries=self.settings.task_retries,
                                    pure=False)
        self._track(kind, job_id, future)

    def resume(self, job_specs: Callable[[int], str]) -> int:
        """Resubmit every job the database says is not done; returns how many."""
        with self.db.session() as s:
            chunk_ids = [c.id for c in grids.chunks_to_run(s)]
            job_ids = list(s.scalars(select(SimJob.id).where(SimJob.status == "pending")))
        self.submit_chunks(chunk_ids)
        for job_id in job_ids:
            self.submit_job(job_id, job_specs(job_id))
        return len(chunk_ids) + len(job_ids)

    # -- results ------------------------------------------------------------------------------------
    def _drain(self) -> None:
        from dogbo.trials import neighbourhoods, previews

        stores = {"preview": previews.store, neighbourhoods.KIND: neighbourhoods.store}
        failed = {"preview": previews.mark_failed, neighbourhoods.KIND: neighbourhoods.mark_failed}

        while True:
            item = self._results.get()
            if item is None:
                return
            kind, ident, future = item
            with self._lock:
                self._futures.pop(future.key, None)
            if future.status == "cancelled":
                continue
            try:
                error = None if future.status == "finished" else repr(future.exception())
                value = future.result() if error is None else None
                with self.db.session() as s:
                    if kind == "chunk":
                        if error is None:
                            grids.store_chunk_result(s, self.settings.data_dir, ident, value)
                        else:
                            reason = f"failed after {self.settings.task_retries} retries: {error}"
                            grids.mark_chunk_failed(s, self.settings.data_dir, ident, reason)
                    else:
                        job = s.get(SimJob, ident)
                        if job is not None and job.status != "done":
                            if error is None:
                                stores[job.kind](s, self.settings.data_dir, job, value)
                            else:
                                job.status, job.error, job.finished_at = "failed", error, utcnow()
                                failed[job.kind](s, job, error)
                for listener in list(self.listeners):
                    listener(kind, ident)
            except Exception:  # a bad result must not stop the writer
                log.exception("storing the result of %s %s failed", kind, ident)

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

    def close(self) -> None:
        self._results.put(None)
        self._writer.join(timeout=5)
        try:
            self.client.close(timeout=5)
        finally:
            if self.cluster is not None:
                self.cluster.close(timeout=10)
