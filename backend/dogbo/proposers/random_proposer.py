"""Random proposals over the remaining grid: the baseline, and BO's initial points."""

from __future__ import annotations

import numpy as np

from dogbo.proposers.base import Candidates, Observation, Proposal


class RandomProposer:
    kernel = "random"

    def propose(self, candidates: Candidates, observations: list[Observation], pending: list[int], count: int,
                rng: np.random.Generator) -> list[Proposal]:
        picks = rng.choice(len(candidates.indices), size=min(count, len(candidates.indices)), replace=False)
        return [
            Proposal(grid_index=int(candidates.indices[i]), params=[float(v) for v in candidates.points[i]],
                     origin="random", seen={"kernel": self.kernel, "phi_sim": float(candidates.phi[i])})
            for i in picks
        ]


def get_proposer(kernel: str) -> RandomProposer:
    if kernel == "random":
        return RandomProposer()
    raise ValueError(f"no proposer for kernel {kernel!r}")
