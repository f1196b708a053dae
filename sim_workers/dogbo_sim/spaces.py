"""Controller parameter spaces: names, order, bounds and hand-tuned defaults.

``raibert5d`` optimizes the first five parameters of the reactive stepping controller, ``raibert9d``
all nine (the authors' order). Parameters a space does not optimize stay at their hand-tuned values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


class ParameterError(ValueError):
    """A controller parameter vector that cannot be used; the message names the parameter."""


@dataclass(frozen=True)
class Parameter:
    name: str
    low: float
    high: float
    default: float
    description: str


# Hand-tuned defaults: the authors' table, except k 0.1 -> 0.15. With the foot placement held from
# mid-swing on (reactive_controller.py), k = 0.1 walks but tracks the 1.0 and 0.2 m/s segments of the 5-D
# profile loosely; k = 0.15 tracks each segment within 0.05-0.11 m/s after three steps. k >= 0.3 makes
# the held placement over-correct (speed oscillates step to step) and k = 0.5, our earlier default for a
# placement updated until touch-down, falls.
RAIBERT_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("k", 0.0, 1.0, 0.15, "foot-placement velocity gain (s)"),
    Parameter("T", 0.1, 0.7, 0.3, "swing time (s)"),
    Parameter("C", 0.0, 0.1, 0.0, "foot-placement distance gain"),
    Parameter("K_pt", -1000.0, -200.0, -1000.0, "torso P gain (N/rad; negative: pitch forward is positive)"),
    Parameter("K_dt", -200.0, -50.0, -150.0, "torso D gain (N s/rad)"),
    Parameter("theta_des", -math.pi / 8, math.pi / 4, 0.0, "desired trunk pitch (rad, forward positive)"),
    Parameter("z_des", 0.7, 1.2, 0.95, "desired CoM height (m)"),
    Parameter("K_pz", 1000.0, 3500.0, 3000.0, "height P gain (N/m)"),
    Parameter("K_dz", 100.0, 350.0, 300.0, "height D gain (N s/m)"),
)


@dataclass(frozen=True)
class ParameterSpace:
    name: str
    parameters: tuple[Parameter, ...]
    controller: str

    @property
    def dim(self) -> int:
        return len(self.parameters)

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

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
        full.update(zip(self.names, self.validate(values), strict=True))
        return full


SPACES: dict[str, ParameterSpace] = {
    "raibert5d": ParameterSpace("raibert5d", RAIBERT_PARAMETERS[:5], "reactive"),
    "raibert9d": ParameterSpace("raibert9d", RAIBERT_PARAMETERS, "reactive"),
}


def get_space(name: str) -> ParameterSpace:
    try:
        return SPACES[name]
    except KeyError:
        raise ParameterError(f"unknown controller space {name!r}; known: {', '.join(SPACES)}") from None
