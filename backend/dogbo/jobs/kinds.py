"""What the dispatcher needs of each kind of simulation job. The domains that make jobs (grids: chunks; trials:
previews and searches, as ``SimJob`` rows) register a kind each where the app is wired (``service/app.py``):
``jobs`` imports none of them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from sqlalchemy import Select
from sqlalchemy.orm import Session


@dataclass(frozen=True)
class Task:
    """One Dask task: ``fn(*args)`` on a worker, its result stored in row ``ident`` of its kind."""

    ident: int
    key: str  # the Dask key: what it is and which try (a name no other task has)
    fn: Callable[..., Any]
    args: tuple[Any, ...]


@dataclass(frozen=True)
class Scope:
    """Whose jobs the panel counts: every study's (all None), or one study's trials' jobs and its grid's."""

    study_id: int | None = None
    trial_ids: Select | None = None
    grid_id: int | None = None


class JobKind(Protocol):
    name: str  # its tasks' kind (e.g. "chunk", "preview"): unique among the registered kinds
    panel: str  # its counts' key in the jobs panel (GET /jobs)

    def store(self, ident: int, value: Any, error: str | None) -> None:
        """A finished task's result (``error`` None) or its failure, into the database (``ResultWriter.write``)."""

    def run_again(self, ident: int) -> None:
        """A task whose result was lost with its worker: the database still has it open; submit it again."""

    def resume(self) -> int:
        """Submit what the database says is open (at start-up); returns how many tasks that is."""

    def resubmit_lost(self) -> None:
        """Submit what is open and has no live task (after the local pool was restarted)."""

    def counts(self, session: Session, scope: Scope) -> dict[str, int]:
        """Its jobs by status, for the jobs panel."""


@runtime_checkable
class WindowedKind(JobKind, Protocol):
    """A kind whose work comes in groups (a grid's chunks) submitted a window at a time (``Submitter.fill``)."""

    def fill(self, group: int) -> None:
        """Submit the group's open tasks that have no live one, while the window has room."""
