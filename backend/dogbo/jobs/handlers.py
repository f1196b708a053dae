"""What the dispatcher needs of each kind of simulation job (a ``SimJob`` row). The domains that make such jobs
register a handler per kind where the app is wired (``service/app.py``): ``jobs`` imports none of them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy.orm import Session

from dogbo.jobs.models import SimJob


@dataclass(frozen=True)
class JobHandler:
    run: Callable[[str], str]  # what a worker runs: the spec JSON in, the result JSON out
    spec: Callable[[Session, SimJob], str]  # a row's spec JSON, to submit it again (a restart, a lost pool)
    store: Callable[[Session, Path, SimJob, str], None]  # a result into its rows and files (the job is marked done)
    failed: Callable[[Session, SimJob, str], None]  # what a failure leaves on its rows (the job is marked failed)
    panel: str  # its counts' key in the jobs panel (GET /jobs)
    after: Callable[[int], None] | None = None  # once a result of the job (by id) is committed, done or failed
