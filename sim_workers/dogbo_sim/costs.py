"""The paper's costs, computed from a gait record (simulated or from a robot log alike).

Hardware (paper eq. 1): 100 - x_fall after a fall, else ||v_step - v_tgt|| (Euclidean norm over the
steps of each step's mean speed against its target).
Simulation (eq. 2): the same plus, when walking, a cost of transport
c_tr = C_TR * sum over the four motors of int tau^2 dt. C_TR = 1e-6 / (N^2 m^2 s) reproduces the
authors' ``1e-9 * sum tau^2`` over 1 kHz samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

from pydantic import BaseModel, ConfigDict

from dogbo_sim.gait import GaitRecord

FALL_BASE = 100.0
C_TR = 1e-6
# Which of the two a study optimizes, each with its line for the study form and the report.
COST_KINDS = {"hardware": "paper eq. 1: the speed error of a walk; a fall costs 100 minus the distance walked",
              "simulation": "paper eq. 2: eq. 1 plus the cost of transport"}
CostKind = Literal[tuple(COST_KINDS)]  # type: ignore[valid-type]


class Costs(BaseModel):
    model_config = ConfigDict(frozen=True)

    hardware: float
    simulation: float
    speed_error: float  # ||v_step - v_tgt||
    transport: float  # c_tr (reported whether or not the run walked)

    def of_kind(self, kind: str) -> float:
        """The cost a study of ``kind`` (a ``CostKind``) optimizes: the one place that picks between the two."""
        return self.simulation if kind == "simulation" else self.hardware


def _norm(speeds: Sequence[float], targets: Sequence[float]) -> float:
    return math.sqrt(sum((v - t) ** 2 for v, t in zip(speeds, targets, strict=True)))


def speed_error(record: GaitRecord) -> float:
    return _norm([s.speed for s in record.steps], [s.target_speed for s in record.steps])


def hardware_cost(fell: bool, x_fall: float | None, step_speeds: Sequence[float] = (),
                  target_speeds: Sequence[float] = ()) -> float:
    """Eq. 1 from a run's outcome, whether a gait record's or a summary's (the robot side's step speeds
    against the profile's targets): 100 - x_fall after a fall, else ||v_step - v_tgt||."""
    if fell:
        return FALL_BASE - (x_fall or 0.0)
    return _norm(step_speeds, target_speeds)


def costs(record: GaitRecord) -> Costs:
    speeds, targets = [s.speed for s in record.steps], [s.target_speed for s in record.steps]
    err = _norm(speeds, targets)
    c_tr = C_TR * record.torque_sq_integral
    hardware = hardware_cost(record.fell, record.x_fall, speeds, targets)
    # Eq. 2: a fall costs the same in both; a walk adds its cost of transport.
    return Costs(hardware=hardware, simulation=hardware if record.fell else hardware + c_tr, speed_error=err,
                 transport=c_tr)
