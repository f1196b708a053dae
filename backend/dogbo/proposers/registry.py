"""The proposer a study's settings name (its kernel: ``kernels``).

Importing this loads no optimizer. ``get_proposer`` imports BoTorch's side (torch, GPyTorch; seconds) when a
proposal needs it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dogbo.proposers.kernels import get_kernel

if TYPE_CHECKING:
    from dogbo.proposers.base import Proposer



def get_proposer(kernel: str, acquisition: str = "log_ei", hyper_policy: str = "gated",
                 hyper_threshold: float = 50.0, initial_random: int = 0, fall_risk: float = 1.0) -> Proposer:
    if not get_kernel(kernel).has_model:
        from dogbo.proposers.random_proposer import RandomProposer

        return RandomProposer()
    from dogbo.proposers.bo_proposer import BOProposer, BOSettings

    return BOProposer(BOSettings(kernel=kernel, acquisition=acquisition, hyper_policy=hyper_policy,
                                 hyper_threshold=hyper_threshold, initial_random=initial_random,
                                 fall_risk=fall_risk))
