"""A chunk of a DoG grid: many controllers of one space, one short simulation each, compact results.

This is what simulation workers run for grid builds; the arrays come back to the server, which stores
them. Pure function of its arguments: rerunning a chunk gives the same arrays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dogbo_sim.contract import JobSpec, iter_batch
from dogbo_sim.dog import DogThresholds
from dogbo_sim.variants import ModelVariant

COLUMNS = ("phi", "m1", "m2", "m3", "m4", "cost_sim", "cost_hw", "fell", "x_fall", "distance", "duration", "steps",
           "speed_error", "transport")


def run_grid_chunk(
    space: str,
    points: Sequence[Sequence[float]],
    profile: str,
    seconds: float,
    variant: dict | None = None,
    thresholds: dict | None = None,
) -> dict[str, np.ndarray]:
    """Simulate every point; return one float array per column of ``COLUMNS`` (fell as 0/1, x_fall NaN
    when the run walked; steps, speed_error ||v_step - v_tgt|| and transport c_tr as the costs define
    them, whether or not the run walked)."""
    v = ModelVariant.model_validate(variant or {})
    th = DogThresholds.model_validate(thresholds or {})
    specs = [JobSpec(space=space, params=[float(x) for x in p], profile=profile, seconds=seconds, variant=v,
                     thresholds=th) for p in points]
    out = {c: np.empty(len(specs)) for c in COLUMNS}
    for i, r in enumerate(iter_batch(specs)):
        d, rec, c = r.dog, r.record, r.costs
        row = (d.phi, d.m1, d.m2, d.m3, d.m4, c.simulation, c.hardware, float(rec.fell),
               rec.x_fall if rec.x_fall is not None else np.nan, rec.distance, rec.duration, len(rec.steps),
               c.speed_error, c.transport)
        for col, value in zip(COLUMNS, row, strict=True):
            out[col][i] = value
    return out
