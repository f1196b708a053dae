"""The proposer a study's settings name."""

from __future__ import annotations

from dogbo.proposers.base import Proposer
from dogbo.proposers.bo_proposer import BOProposer, BOSettings
from dogbo.proposers.random_proposer import RandomProposer

KERNELS = ("dog_cost", "dog", "dog_adjusted", "dog_ard", "se", "random")


def get_proposer(kernel: str, acquisition: str = "log_ei", hyper_policy: str = "gated",
                 hyper_threshold: float = 50.0, initial_random: int = 0) -> Proposer:
    if kernel == "random":
        return RandomProposer()
    return BOProposer(BOSettings(kernel=kernel, acquisition=acquisition, hyper_policy=hyper_policy,
                                 hyper_threshold=hyper_threshold, initial_random=initial_random))
