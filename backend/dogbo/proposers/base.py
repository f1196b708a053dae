"""One proposer interface: given a study's history and its grid, choose the next grid points."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

PHI_FLOOR = -10.0  # the authors clip phi at -10 before use


@dataclass(frozen=True)
class GridTable:
    """The simulated grid a proposer chooses from: every row's parameters, phi and per-metric sums."""

    points: np.ndarray  # (N, d) controller parameters
    phi: np.ndarray  # (N,) DoG score on the grid's window
    metrics: np.ndarray  # (N, 4) M1..M4 sums, scaled by t_sim / t_max like phi
    lower: np.ndarray  # (d,) the box the parameters are normalized by (the study's safe box)
    upper: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)  # every other column of the grid file
    seconds: float = 0.0  # the grid's run length

    @classmethod
    def from_arrays(cls, table: dict[str, np.ndarray], lower: np.ndarray, upper: np.ndarray,
                    seconds: float) -> GridTable:
        """From the grid file's columns; ``seconds`` is the grid's run length (t_max)."""
        fraction = np.clip(table["duration"] / seconds, 0.0, 1.0)
        metrics = np.stack([table[m] * fraction for m in ("m1", "m2", "m3", "m4")], axis=1)
        columns = {k: np.asarray(v, dtype=float) for k, v in table.items() if k != "points"}
        return cls(points=np.asarray(table["points"], dtype=float), phi=np.asarray(table["phi"], dtype=float),
                   metrics=metrics, lower=np.asarray(lower, dtype=float), upper=np.asarray(upper, dtype=float),
                   columns=columns, seconds=seconds)

    def __len__(self) -> int:
        return len(self.phi)

    def with_observed_rows(self, observations: list[Observation]) -> tuple[GridTable, list[Observation]]:
        """Off-grid observations that carry their own grid-window simulation become rows of their own,
        appended after the grid's (so candidates, which index the grid, are unchanged)."""
        extra = [o for o in observations if o.grid_index is None and o.grid_row is not None]
        if not extra:
            return self, observations
        n = len(self)
        table = {"points": np.vstack([self.points, np.array([o.params for o in extra], dtype=float)])}
        for name, col in self.columns.items():
            added = [o.grid_row.get(name) for o in extra]  # type: ignore[union-attr]
            table[name] = np.concatenate([col, np.array([np.nan if v is None else v for v in added])])
        grid = GridTable.from_arrays(table, self.lower, self.upper, self.seconds)
        index = {id(o): n + k for k, o in enumerate(extra)}
        obs = [replace(o, grid_index=index[id(o)]) if id(o) in index else o for o in observations]
        return grid, obs

    def normalized(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points, dtype=float) - self.lower) / (self.upper - self.lower)

    def nearest(self, params: list[float]) -> int:
        """The grid row closest to ``params`` (normalized distance): how an off-grid manual trial gets a phi."""
        d = self.normalized(self.points) - self.normalized(np.asarray(params)[None, :])
        return int(np.argmin(np.einsum("ij,ij->i", d, d)))


@dataclass(frozen=True)
class Observation:
    grid_index: int | None  # None for a manual trial off the grid
    params: list[float]
    cost: float
    phi_hw: float | None  # the robot's DoG score on the grid's window, when its log was scored
    grid_row: dict[str, float | None] | None = None  # an off-grid trial's own grid-window simulation
    # (walked, runs) of the trial's own run in simulation on the nominal model and the table's variants (its robust
    # preview, or a neighbour's search), when it had more than the nominal one (``walk_model.fold_preview``)
    trial_runs: tuple[int, int] | None = None
    origin: str | None = None  # the proposal's: bo | grid | random | neighbourhood | baseline | manual
    p_walk: float | None = None  # the P(walk) its card offered, its preview folded in (``walk_model.offered_walk``)


@dataclass(frozen=True)
class Proposal:
    grid_index: int | None  # None: off the grid (a neighbour of a known controller)
    params: list[float]
    origin: str  # random | bo | grid | neighbourhood
    seen: dict = field(default_factory=dict)  # what the proposer saw: acquisition, mean, std, phi_sim, kernel


class Proposer(Protocol):
    def propose(self, grid: GridTable, candidates: np.ndarray, observations: list[Observation],
                pending: list[int], count: int, rng: np.random.Generator) -> list[Proposal]:
        """``candidates``: grid rows inside the safe box that no trial holds; ``pending``: grid rows of
        trials proposed, approved or running, not yet scored."""
        ...
