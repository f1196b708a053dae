"""The proposer a study's settings name.

The kernel names are plain data, read by the API's schemas and so by the client: importing them loads no
optimizer. ``get_proposer`` imports BoTorch's side (torch, GPyTorch; seconds) when a proposal needs it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dogbo.proposers.base import Proposer

# Each kernel, with the line that explains it (the study form shows it; GET /spaces "choices").
KERNEL_HELP = {
    "dog_cost": "the default: the grid's phi, tracking and transport, and the parameters; log cost (fewest falls, "
                "best final cost in BENCHMARKS.md)",
    "dog": "the paper's DoG kernel: distance in the simulated phi alone",
    "dog_adjusted": "the paper's adjusted DoG: phi corrected by a GP of this robot's sim-to-hardware mismatch",
    "dog_ard": "DoG over phi's four terms, each with its own length scale",
    "se": "squared exponential over the parameters: knows no simulation (the paper's baseline)",
    "random": "uniform random points in the safe box: a baseline, not for a robot",
}
KERNELS = tuple(KERNEL_HELP)


def get_proposer(kernel: str, acquisition: str = "log_ei", hyper_policy: str = "gated",
                 hyper_threshold: float = 50.0, initial_random: int = 0, fall_risk: float = 1.0) -> Proposer:
    if kernel == "random":
        from dogbo.proposers.random_proposer import RandomProposer

        return RandomProposer()
    from dogbo.proposers.bo_proposer import BOProposer, BOSettings

    return BOProposer(BOSettings(kernel=kernel, acquisition=acquisition, hyper_policy=hyper_policy,
                                 hyper_threshold=hyper_threshold, initial_random=initial_random,
                                 fall_risk=fall_risk))
