"""Controller parameter spaces: names, order, bounds and hand-tuned defaults.

``raibert5d`` optimizes the first five parameters of the reactive stepping controller, ``raibert9d``
all nine (the authors' order). Parameters a space does not optimize stay at their hand-tuned values.
``vnmc50`` holds the virtual neuromuscular controller's 50 multipliers of its tuned centre, in the box
[0.75, 1.25] (paper, section V-D); its runs start with the reactive controller at its hand-tuned values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dogbo_sim.vnmc_parameters import PARAMETERS as VNMC_TABLE


class ParameterError(ValueError):
    """A controller parameter vector that cannot be used; the message names the parameter."""


@dataclass(frozen=True)
class Parameter:
    name: str
    low: float
    high: float
    default: float
    description: str
    unit: str = ""  # what the UI prints after a value ("" for a pure number)


# Hand-tuned defaults: the authors' table except k 0.1 -> 0.16, C 0 -> 0.1 (its upper bound),
# theta_des 0 -> 0.1 rad and z_des 0.95 -> 1.05 m; T and the torso and height gains are the authors'.
# They were re-tuned by a hand-guided grid search for the foot placement held from 30% of the swing on
# (reactive_controller.XP_FREEZE_FRACTION). When the controller commits that early, the authors' values
# (k 0.1) track the 0.4, 0.2 and 0 m/s segments of the 5-D profile 0.14-0.18 m/s off, and k 0.15 on its
# own tracks the 1.0 and 0.2 m/s segments about 0.19 m/s off; either way the speed settles below each
# target. The distance term (C), a taller stance (z_des) and a slight forward lean (theta_des) bring
# every segment within about 0.08-0.12 m/s after its first three steps. Neighbouring values (k 0.15-0.17,
# z_des 1.03-1.05, theta_des 0-0.12, T 0.3) stay within 0.14. k >= 0.2 over-corrects: the speed swings
# from step to step and undershoots the 1.0 -> 0.2 m/s drop.
RAIBERT_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("k", 0.0, 1.0, 0.16, "foot-placement velocity gain (s)", "s"),
    Parameter("T", 0.1, 0.7, 0.3, "swing time (s)", "s"),
    Parameter("C", 0.0, 0.1, 0.1, "foot-placement distance gain"),
    Parameter("K_pt", -1000.0, -200.0, -1000.0, "torso P gain (N/rad; negative: pitch forward is positive)",
              "N/rad"),
    Parameter("K_dt", -200.0, -50.0, -150.0, "torso D gain (N s/rad)", "N s/rad"),
    Parameter("theta_des", -math.pi / 8, math.pi / 4, 0.1, "desired trunk pitch (rad, forward positive)", "rad"),
    Parameter("z_des", 0.7, 1.2, 1.05, "desired CoM height (m)", "m"),
    Parameter("K_pz", 1000.0, 3500.0, 3000.0, "height P gain (N/m)", "N/m"),
    Parameter("K_dz", 100.0, 350.0, 300.0, "height D gain (N s/m)", "N s/m"),
)


VNMC_PARAMETERS: tuple[Parameter, ...] = tuple(
    Parameter(name, 0.75, 1.25, 1.0, f"{what} (x the centre; authors' scale {scale:g}{' ' + unit if unit else ''})",
              "x centre")
    for name, scale, unit, what in VNMC_TABLE
)


@dataclass(frozen=True)
class StudySettings:
    """What a new study on a space starts from in the UI: the trial's profile and length, the grid's run."""

    profile: str
    seconds: float
    grid_seconds: float


@dataclass(frozen=True)
class ParameterSpace:
    name: str
    parameters: tuple[Parameter, ...]
    controller: str
    suggested: StudySettings

    @property
    def dim(self) -> int:
        return len(self.parameters)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def units(self) -> list[str]:
        return [p.unit for p in self.parameters]

    @property
    def lower(self) -> np.ndarray:
        return np.array([p.low for p in self.parameters])

    @property
    def upper(self) -> np.ndarray:
        return np.array([p.high for p in self.parameters])

    @property
    def defaults(self) -> list[float]:
        return [p.default for p in self.parameters]

    def validate(self, values: Sequence[float]) -> list[float]:
        """Check length, finiteness and bounds; return the values as floats."""
        values = list(values)
        if len(values) != self.dim:
            raise ParameterError(
                f"space {self.name!r} takes {self.dim} parameters ({', '.join(self.names)}), got {len(values)}"
            )
        out = []
        for p, v in zip(self.parameters, values, strict=True):
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"parameter {p.name!r} must be a number, got {v!r}") from None
            if not math.isfinite(f):
                raise ParameterError(f"parameter {p.name!r} must be finite, got {f}")
            if f < p.low or f > p.high:
                raise ParameterError(f"parameter {p.name!r} = {f} is outside its bounds [{p.low}, {p.high}]")
            out.append(f)
        return out

    def from_unit(self, unit: np.ndarray) -> np.ndarray:
        """Map points in [0, 1]^d to the space's bounds."""
        return self.lower + np.asarray(unit) * (self.upper - self.lower)

    def to_unit(self, values: np.ndarray) -> np.ndarray:
        return (np.asarray(values) - self.lower) / (self.upper - self.lower)

    def full_raibert(self, values: Sequence[float]) -> dict[str, float]:
        """All nine reactive-controller parameters: the optimized ones from ``values``, the rest at
        their hand-tuned defaults."""
        full = {p.name: p.default for p in RAIBERT_PARAMETERS}
        if self.controller == "vnmc":  # the start-up: the reactive controller, hand-tuned and fixed
            self.validate(values)
            return full
        full.update(zip(self.names, self.validate(values), strict=True))
        return full


SPACES: dict[str, ParameterSpace] = {
    # The paper's set-ups (BENCHMARKS.md, experiments (b), (a) and (d)).
    "raibert5d": ParameterSpace("raibert5d", RAIBERT_PARAMETERS[:5], "reactive", StudySettings("paper5d", 30.0, 3.5)),
    "raibert9d": ParameterSpace("raibert9d", RAIBERT_PARAMETERS, "reactive", StudySettings("speed-up-down", 30.0, 5.0)),
    # VNMC: its seconds count from the switch. Its table runs as long as the trial (the paper's ran 7 s): the
    # box's gaits drift, and 72% of the controllers that walk 7 s fall within 30 s on the nominal model.
    "vnmc50": ParameterSpace("vnmc50", VNMC_PARAMETERS, "vnmc", StudySettings("0.5", 30.0, 30.0)),
}


def get_space(name: str) -> ParameterSpace:
    try:
        return SPACES[name]
    except KeyError:
        raise ParameterError(f"unknown controller space {name!r}; known: {', '.join(SPACES)}") from None
