"""One proposer interface: given a study's history and its grid, choose the next grid points."""

from __future__ import annotations

from dataclasses import dataclass, field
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

    @classmethod
    def from_arrays(cls, table: dict[str, np.ndarray], lower: np.ndarray, upper: np.ndarray,
                    seconds: float) -> GridTable:
        """From the grid file's columns; ``seconds`` is the grid's run length (t_max)."""
        fraction = np.clip(table["duration"] / seconds, 0.0, 1.0)
        metrics = np.stack([table[m] * fraction for m in ("m1", "m2", "m3", "m4")], axis=1)
        return cls(points=np.asarray(table["points"], dtype=float), phi=np.asarray(table["phi"], dtype=float),
                   metrics=metrics, lower=np.asarray(lower, dtype=float), upper=np.asarray(upper, dtype=float))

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


@dataclass(frozen=True)
class Proposal:
    grid_index: int
    params: list[float]
    origin: str  # random | bo
    seen: dict = field(default_factory=dict)  # what the proposer saw: acquisition, mean, std, phi_sim, kernel


class Proposer(Protocol):
    def propose(self, grid: GridTable, candidates: np.ndarray, observations: list[Observation],
                pending: list[int], count: int, rng: np.random.Generator) -> list[Proposal]:
        """``candidates``: grid rows inside the safe box that no trial holds; ``pending``: grid rows of
        trials proposed, approved or running, not yet scored."""
        ...
