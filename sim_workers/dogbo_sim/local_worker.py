"""A Dask worker plugin for a server's own local simulation workers: lower CPU priority, and Ctrl-C left to the
server.

Priority: on a lab's machine the local workers share the cores with the server; a grid build or a burst of
previews kept both cores busy, and the server's event loop (every request, /health included) then got a fraction
of a core. Simulation is batch work that can wait a few milliseconds; the operator's page and the robot's result
cannot.

Ctrl-C: a terminal sends SIGINT to the whole process group, workers included, and each printed a traceback of
its interrupted event loop. The server stops its workers itself when it stops.

A worker farm behind an external scheduler sets its own priorities and signals: this is installed on the local
pool only.
"""

from __future__ import annotations

import os
import signal
import threading
from typing import Any

from distributed import WorkerPlugin

NICENESS = 10


class LocalWorker(WorkerPlugin):
    """In each worker process (a worker the watchdog restarts included): ``os.nice`` up to ``NICENESS``, SIGINT
    ignored."""

    name = "dogbo-local-worker"

    def setup(self, worker: Any) -> None:
        now = os.nice(0)
        if now < NICENESS:
            os.nice(NICENESS - now)
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
