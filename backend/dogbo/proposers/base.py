"""One proposer interface: given a study's history and its grid, choose the next grid points."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class Observation:
    grid_index: int | None
    params: list[float]
    cost: float
    phi_hw: float | None


@dataclass(frozen=True)
class Candidates:
    """The grid points a proposal may use: inside the safe box, never evaluated, pending or rejected."""

    indices: np.ndarray  # grid row numbers
    points: np.ndarray  # their parameters
    phi: np.ndarray  # their simulated DoG score


@dataclass(frozen=True)
class Proposal:
    grid_index: int
    params: list[float]
    origin: str  # random | bo
    seen: dict = field(default_factory=dict)  # what the proposer saw: acquisition, mean, std, phi_sim, kernel


class Proposer(Protocol):
    def propose(self, candidates: Candidates, observations: list[Observation], pending: list[int], count: int,
                rng: np.random.Generator) -> list[Proposal]: ...
