"""The kernels a study can choose, each one class registered once: what it compares (its features, built for
every grid row and each observation), its default length scales, whether its GP models log(1 + cost), its prior
mean, what its length scales measure, and its line of help for the study form and the report.

Adding a kernel: a subclass of ``Kernel`` here, added to ``KERNELS``, and its test. The API lists them
(``GET /spaces`` ``kernels`` and ``choices``), the study schema validates against them, the proposer and the model
plots read everything else from the class. This module loads no optimizer (torch): the features are built by
``features`` (which does), imported when a kernel first builds them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

import numpy as np

from dogbo.proposers.base import GridTable, Observation

if TYPE_CHECKING:
    from dogbo.proposers.features import Features

# dog_cost's prior mean, in standardized log-cost units: PRIOR_WEIGHT times the mean of the two quality
# terms (0 for the grid's best-tracking, cheapest walkers, 1 for its worst and for fallers). The GP models
# the rest. Without it the GP has seen only a few walkers, all high-phi ones, and keeps proposing more of
# them: phi finds walkers, but among walkers the cost rises with phi. Measured on experiment (a) (16,384-point
# grid, 12 runs, cold): median best cost at trial 20 of 7.2 without the prior (the DoG kernel: 7.1), 4.46
# with weight 1, 4.38 with 3, 4.63 with 6.
PRIOR_WEIGHT = 3.0
# Default length scales are per feature in [0, 1]: phi-like features are 1-4 dimensions where a fifth of the
# range is "near"; the parameters' box is 5-9 dimensions, where the same share of each axis would make every grid
# point far from every other.
PARAMETER_LENGTHSCALE = 0.5
QUALITY_FEATURES = ("speed error", "transport per step")


class Kernel:
    """A kernel as a study names it. ``simulated``: it compares the grid's simulations, so until a trial walks its
    proposals take the grid's best phi (SE knows no simulation). ``has_model``: a GP proposes (not random)."""

    name: ClassVar[str]
    help: ClassVar[str]
    log_cost: ClassVar[bool] = False
    simulated: ClassVar[bool] = True
    has_model: ClassVar[bool] = True
    lengthscale: ClassVar[float] = 0.2

    def features(self, grid: GridTable, observations: list[Observation]) -> Features:
        raise NotImplementedError

    def feature_names(self, parameters: list[str]) -> list[str]:
        """What each of the features' length scales measures."""
        raise NotImplementedError

    def default_lengthscales(self, dim: int) -> tuple[float, ...]:
        """Before (or instead of) a fit, for ``dim`` features."""
        return (self.lengthscale,) * dim

    def parameter_lengthscales(self, lengthscale: tuple[float, ...], dim: int) -> list[float | None]:
        """The length scale over each of ``dim`` parameters where the kernel has one; None where it compares phi
        and not the parameters."""
        return [None] * dim

    def prior_mean(self, x: np.ndarray) -> np.ndarray:
        """The GP's prior mean at feature rows ``x`` (standardized units): zero unless the kernel knows better."""
        return np.zeros(len(x))

    def describe(self, feature_row: np.ndarray) -> dict[str, float]:
        """What a proposal's card shows of its features beyond the shared fields."""
        return {}


class DogCost(Kernel):
    name = "dog_cost"
    help = ("the default: the grid's phi, tracking and transport, and the parameters; log cost (fewest falls, best "
            "final cost in BENCHMARKS.md)")
    # Kernels whose GP models log(1 + cost): a fall (about 100) and a walker (about 2-10) differ by 2-4 units
    # instead of 90, so the differences between walkers are not lost in the standardized scale.
    log_cost = True
    # phi and its two quality terms first (a fifth to a third of their range is near), then the parameters at the
    # SE kernel's length scale.
    LEADING: ClassVar[tuple[float, ...]] = (0.2, 0.3, 0.3)

    def features(self, grid: GridTable, observations: list[Observation]) -> Features:
        from dogbo.proposers import features

        return features.dog_cost(grid, observations)

    def feature_names(self, parameters: list[str]) -> list[str]:
        return ["phi", *QUALITY_FEATURES, *parameters]

    def default_lengthscales(self, dim: int) -> tuple[float, ...]:
        lead = self.LEADING[:dim]
        return lead + (PARAMETER_LENGTHSCALE,) * (dim - len(lead))

    def parameter_lengthscales(self, lengthscale: tuple[float, ...], dim: int) -> list[float | None]:
        return list(lengthscale[len(self.LEADING):len(self.LEADING) + dim])

    def prior_mean(self, x: np.ndarray) -> np.ndarray:
        """PRIOR_WEIGHT times the mean of the two quality terms (the columns after phi)."""
        return PRIOR_WEIGHT * x[:, 1:3].mean(axis=1)


class Dog(Kernel):
    name = "dog"
    help = "the paper's DoG kernel: distance in the simulated phi alone"

    def features(self, grid: GridTable, observations: list[Observation]) -> Features:
        from dogbo.proposers import features

        return features.dog(grid, observations)

    def feature_names(self, parameters: list[str]) -> list[str]:
        return ["phi"]


class DogAdjusted(Kernel):
    name = "dog_adjusted"
    help = "the paper's adjusted DoG: phi corrected by a GP of this robot's sim-to-hardware mismatch"

    def features(self, grid: GridTable, observations: list[Observation]) -> Features:
        from dogbo.proposers import features

        return features.dog_adjusted(grid, observations)

    def feature_names(self, parameters: list[str]) -> list[str]:
        return ["phi", "g* (predicted phi mismatch)"]

    def describe(self, feature_row: np.ndarray) -> dict[str, float]:
        return {"g_star": float(feature_row[1])}


class DogArd(Kernel):
    name = "dog_ard"
    help = "DoG over phi's four terms, each with its own length scale"
    lengthscale = 0.3

    def features(self, grid: GridTable, observations: list[Observation]) -> Features:
        from dogbo.proposers import features

        return features.dog_ard(grid, observations)

    def feature_names(self, parameters: list[str]) -> list[str]:
        return ["M1", "M2", "M3", "M4"]


class Se(Kernel):
    name = "se"
    help = "squared exponential over the parameters: knows no simulation (the paper's baseline)"
    simulated = False
    lengthscale = PARAMETER_LENGTHSCALE

    def features(self, grid: GridTable, observations: list[Observation]) -> Features:
        from dogbo.proposers import features

        return features.se(grid, observations)

    def feature_names(self, parameters: list[str]) -> list[str]:
        return list(parameters)

    def parameter_lengthscales(self, lengthscale: tuple[float, ...], dim: int) -> list[float | None]:
        return list(lengthscale)


class Random(Kernel):
    name = "random"
    help = "uniform random points in the safe box: a baseline, not for a robot"
    simulated = False
    has_model = False


# What a study may choose beyond its kernel, each with its line of help (in the order of the API's schema).
ACQUISITIONS = {"log_ei": "expected improvement (log form): the next trial most likely to beat the best so far",
                "ucb": "upper confidence bound: explores where the model is unsure, more falls"}
HYPER_POLICIES = {"fixed": "never fitted: the defaults throughout",
                  "learned": "fitted to the scores from the first trial",
                  "gated": "the GP's hyperparameters fixed until a trial walks, then fitted to the scores"}

# In the order the study form lists them: the default first.
KERNELS: dict[str, Kernel] = {k.name: k for k in (DogCost(), Dog(), DogAdjusted(), DogArd(), Se(), Random())}
MODEL_KERNELS = tuple(name for name, k in KERNELS.items() if k.has_model)


def get_kernel(name: str) -> Kernel:
    if name not in KERNELS:
        raise ValueError(f"unknown kernel {name!r}; known: {', '.join(KERNELS)}")
    return KERNELS[name]
