"""A Dask worker plugin that lowers the CPU priority of a server's own local simulation workers.

Why: on a lab's machine the local workers share the cores with the server; a grid build or a burst of previews
kept both cores busy, and the server's event loop (every request, /health included) then got a fraction of a core.
Simulation is batch work that can wait a few milliseconds; the operator's page and the robot's result cannot.
A worker farm behind an external scheduler sets its own priorities: this is installed on the local pool only.
"""

from __future__ import annotations

import os
from typing import Any

from distributed import WorkerPlugin

NICENESS = 10


class LowPriority(WorkerPlugin):
    """``os.nice`` up to ``NICENESS`` in each worker process, including a worker the watchdog restarts."""

    name = "dogbo-low-priority"

    def setup(self, worker: Any) -> None:
        now = os.nice(0)
        if now < NICENESS:
            os.nice(NICENESS - now)
