"""A trial's simulation job specs, built here only: its run (the study's space, speed profile and length), as
the preview, the log's scoring, a neighbourhood search and the stand-in robot play it, and its run on the
grid's window (the grid's profile, length and model variant), where the optimizer's features come from."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal, Protocol

from dogbo_sim.contract import JobSpec
from dogbo_sim.variants import ModelVariant

if TYPE_CHECKING:
    from dogbo.grids.models import Grid

REPLAY_HZ = 50.0  # replay frames for the 3-D view: a preview's, and the stand-in robot's run
Params = list[float] | Literal["default"]


class StudyRun(Protocol):
    """What a trial's run takes from its study: a ``Study`` row, or the client's ``StudyOut``."""

    @property
    def space(self) -> str: ...

    @property
    def profile(self) -> str: ...

    @property
    def seconds(self) -> float: ...


def trial_spec(study: StudyRun, params: Params, *, variant: ModelVariant | None = None,
               trajectory_hz: float | None = None, keep_log: bool = False) -> JobSpec:
    """The trial's run with ``params`` (the nominal model unless ``variant``)."""
    return JobSpec(space=study.space, params=params, profile=study.profile, seconds=study.seconds,
                   variant=variant if variant is not None else ModelVariant(), trajectory_hz=trajectory_hz,
                   keep_log=keep_log)


def grid_window_spec(study: StudyRun, grid: Grid, params: Params = "default") -> JobSpec:
    """The grid's own simulation of ``params``: what its row of the grid would be."""
    return JobSpec(space=study.space, params=params, profile=grid.profile, seconds=grid.seconds,
                   variant=ModelVariant.model_validate(grid.variant or {}))
