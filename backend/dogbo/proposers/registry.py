"""The proposer a study's settings name.

The kernel names are plain data, read by the API's schemas and so by the client: importing them loads no
optimizer. ``get_proposer`` imports BoTorch's side (torch, GPyTorch; seconds) when a proposal needs it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dogbo.proposers.base import Proposer

KERNELS = ("dog_cost", "dog", "dog_adjusted", "dog_ard", "se", "random")


def get_proposer(kernel: str, acquisition: str = "log_ei", hyper_policy: str = "gated",
                 hyper_threshold: float = 50.0, initial_random: int = 0, fall_risk: float = 1.0) -> Proposer:
    if kernel == "random":
        from dogbo.proposers.random_proposer import RandomProposer

        return RandomProposer()
    from dogbo.proposers.bo_proposer import BOProposer, BOSettings

    return BOProposer(BOSettings(kernel=kernel, acquisition=acquisition, hyper_policy=hyper_policy,
                                 hyper_threshold=hyper_threshold, initial_random=initial_random,
                                 fall_risk=fall_risk))
