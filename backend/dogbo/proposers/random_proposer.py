"""Random proposals over the remaining grid: the baseline, and BO's initial points."""

from __future__ import annotations

import numpy as np

from dogbo.proposers.base import GridTable, Observation, Proposal
from dogbo.statuses import TrialOrigin


class RandomProposer:
    kernel = "random"

    def propose(self, grid: GridTable, candidates: np.ndarray, observations: list[Observation],
                pending: list[int], count: int, rng: np.random.Generator) -> list[Proposal]:
        picks = rng.choice(len(candidates), size=min(count, len(candidates)), replace=False)
        return [
            Proposal(grid_index=int(candidates[i]), params=[float(v) for v in grid.points[candidates[i]]],
                     origin=TrialOrigin.RANDOM, seen={"kernel": self.kernel, "phi_sim": float(grid.phi[candidates[i]])})
            for i in picks
        ]
