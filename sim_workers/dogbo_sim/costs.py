"""The paper's costs, computed from a gait record (simulated or from a robot log alike).

Hardware (paper eq. 1): 100 - x_fall after a fall, else ||v_step - v_tgt|| (Euclidean norm over the
steps of each step's mean speed against its target).
Simulation (eq. 2): the same plus, when walking, a cost of transport
c_tr = C_TR * sum over the four motors of int tau^2 dt. C_TR = 1e-6 / (N^2 m^2 s) reproduces the
authors' ``1e-9 * sum tau^2`` over 1 kHz samples.
"""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict

from dogbo_sim.gait import GaitRecord

FALL_BASE = 100.0
C_TR = 1e-6


class Costs(BaseModel):
    model_config = ConfigDict(frozen=True)

    hardware: float
    simulation: float
    speed_error: float  # ||v_step - v_tgt||
    transport: float  # c_tr (reported whether or not the run walked)


def speed_error(record: GaitRecord) -> float:
    return math.sqrt(sum((s.speed - s.target_speed) ** 2 for s in record.steps))


def costs(record: GaitRecord) -> Costs:
    err = speed_error(record)
    c_tr = C_TR * record.torque_sq_integral
    if record.fell:
        fall = FALL_BASE - (record.x_fall or 0.0)
        return Costs(hardware=fall, simulation=fall, speed_error=err, transport=c_tr)
    return Costs(hardware=err, simulation=err + c_tr, speed_error=err, transport=c_tr)
