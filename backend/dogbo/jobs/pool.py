"""The simulation workers: a Dask LocalCluster in the server by default, or an existing scheduler; and the
watchdog that notices a pool without workers, reports it (``state``) and, for the local pool, restarts the
workers (then ``on_restart`` resubmits what has no live job)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Callable
from typing import Any

from distributed import Client, LocalCluster
from distributed.core import Status
from dogbo_sim.local_worker import LocalWorker

from dogbo.core.config import Settings
from dogbo.core.tls import check_scheduler_address, security
from dogbo.jobs.schemas import PoolState

log = logging.getLogger(__name__)

_closing: set[asyncio.Future] = set()  # nannies being closed by the watchdog (kept referenced until done)


def connect(settings: Settings) -> tuple[Client, LocalCluster | None]:
    """The client of the scheduler ``settings`` names, or of a new LocalCluster (and that cluster)."""
    if settings.scheduler:
        if not settings.allow_plain_scheduler:
            check_scheduler_address(settings.scheduler, settings.tls_dir)
        sec = security(settings.tls_dir) if settings.tls_dir else None
        return Client(settings.scheduler, timeout="20s", security=sec), None
    cluster = LocalCluster(n_workers=settings.n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    client.register_plugin(LocalWorker())  # the server's loop before the simulations; no Ctrl-C
    return client, cluster


class Pool:
    """``client`` and ``cluster`` are ``connect``'s (tests pass a stand-in client and no cluster). The watchdog
    runs from ``start``: each round checks the workers, then runs ``on_tick``."""

    def __init__(self, settings: Settings, client: Any, cluster: LocalCluster | None,
                 on_restart: Callable[[], None], on_tick: Callable[[], None]) -> None:
        self.settings, self.client, self.cluster = settings, client, cluster
        self._on_restart, self._on_tick = on_restart, on_tick
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._workers = settings.n_workers if cluster is not None else 0
        self._empty_since: float | None = None
        self._last_restart = 0.0
        self._restarts = 0
        self._error: str | None = None
        self._thread = threading.Thread(target=self._watch, name="dogbo-pool-watchdog", daemon=True)

    def start(self) -> None:
        self._thread.start()

    @property
    def size(self) -> int:
        """Workers connected at the watchdog's last look."""
        with self._lock:
            return self._workers

    def workers(self) -> list[dict[str, Any]]:
        info = self.client.scheduler_info(n_workers=-1)
        processing = self.client.processing()
        return [
            {"address": addr, "name": str(w.get("name")), "threads": w.get("nthreads"),
             "memory_limit": w.get("memory_limit"), "tasks": len(processing.get(addr, ()))}
            for addr, w in info.get("workers", {}).items()
        ]

    def _watch(self) -> None:
        interval = min(1.0, self.settings.no_worker_timeout / 4)
        while not self._stop.wait(interval):
            try:
                self.check()
            except Exception:
                log.exception("the pool watchdog failed")
            try:
                self._on_tick()
            except Exception:
                log.exception("the pool watchdog's round failed")

    def check(self) -> None:
        """One look at the workers: how many there are, since when there are none, and a restart of the local
        pool once there have been none for ``no_worker_timeout`` seconds (at most once a period)."""
        try:
            n, error = len(self.client.nthreads()), None
        except Exception as exc:  # an unreachable scheduler counts as no workers
            n, error = 0, f"{type(exc).__name__}: {exc}"
        now = time.monotonic()
        with self._lock:
            self._workers, self._error = n, error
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
        self._on_restart()

    def state(self) -> PoolState:
        now = time.monotonic()
        with self._lock:
            n, since, restarts, error = self._workers, self._empty_since, self._restarts, self._error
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

    def stop_watching(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)

    def close(self) -> None:
        self.stop_watching()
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
