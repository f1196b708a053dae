"""A chunk of a DoG grid: many controllers of one space, one short simulation each, compact results (a trial's
preview job is ``dogbo_sim.preview``).

This is what simulation workers run for grid builds; the arrays come back to the server, which stores
them. Pure function of its arguments: rerunning a chunk gives the same arrays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dogbo_sim.contract import JobResult, JobSpec, iter_batch
from dogbo_sim.dog import DogThresholds
from dogbo_sim.variants import ModelVariant, uncertain_variants

COLUMNS = ("phi", "m1", "m2", "m3", "m4", "cost_sim", "cost_hw", "fell", "x_fall", "distance", "duration", "steps",
           "speed_error", "transport")
# A robust table's extra columns (``variants`` > 0): how many of the model variants walked the grid's run,
# the K itself (the same on every row: a table file says how it was made), and phi's spread (standard
# deviation) and least value over them. A point that falls on the nominal model
# is not run on the variants (it counts as falling on all of them, its spread 0 and its least phi its own):
# so the variants cost about the nominal walkers' share (13% of the 9-D box) times K, not K whole tables.
ROBUST_COLUMNS = ("variants", "variants_walked", "phi_spread", "phi_low")


def run_grid_chunk(
    space: str,
    points: Sequence[Sequence[float]],
    profile: str,
    seconds: float,
    variant: dict | None = None,
    thresholds: dict | None = None,
    variants: int = 0,
    variants_seed: int = 0,
) -> dict[str, np.ndarray]:
    """Simulate every point; return one float array per column of ``COLUMNS`` (fell as 0/1, x_fall NaN
    when the run walked; steps, speed_error ||v_step - v_tgt|| and transport c_tr as the costs define
    them, whether or not the run walked). With ``variants`` = K > 0, also ``ROBUST_COLUMNS``: each nominal
    walker run again on the K variants of ``uncertain_variants(K, variants_seed)``."""
    v = ModelVariant.model_validate(variant or {})
    th = DogThresholds.model_validate(thresholds or {})
    params = [[float(x) for x in p] for p in points]
    specs = [JobSpec(space=space, params=p, profile=profile, seconds=seconds, variant=v, thresholds=th)
             for p in params]
    out = {c: np.empty(len(specs)) for c in COLUMNS}
    from dogbo_sim.simulation import Simulator  # loads pybullet: only where a run is made

    with Simulator() as sim:
        for i, r in enumerate(iter_batch(specs, sim)):
            for col, value in grid_row(r).items():
                out[col][i] = value
        if variants > 0:
            out.update(_robust_columns(space, params, profile, seconds, th, out, variants, variants_seed, sim))
    return out


def _robust_columns(space: str, params: list[list[float]], profile: str, seconds: float, th: DogThresholds,
                    nominal: dict[str, np.ndarray], k: int, seed: int, sim: object) -> dict[str, np.ndarray]:
    walkers = np.flatnonzero(nominal["fell"] == 0)
    phis = np.zeros((k, len(walkers)))
    walked = np.zeros((k, len(walkers)))
    for j, variant in enumerate(uncertain_variants(k, seed)):  # one variant at a time: its model is built once
        specs = [JobSpec(space=space, params=params[i], profile=profile, seconds=seconds, variant=variant,
                         thresholds=th) for i in walkers]
        for n, r in enumerate(iter_batch(specs, sim)):  # type: ignore[arg-type]
            phis[j, n], walked[j, n] = r.dog.phi, float(not r.record.fell)
    count = np.zeros(len(params))
    spread = np.zeros(len(params))
    low = nominal["phi"].copy()
    count[walkers] = walked.sum(axis=0)
    spread[walkers] = phis.std(axis=0)
    low[walkers] = phis.min(axis=0)
    return {"variants": np.full(len(params), float(k)), "variants_walked": count, "phi_spread": spread,
            "phi_low": low}


def grid_row(result: JobResult) -> dict[str, float]:
    """One grid row (every column of ``COLUMNS``) from a simulation of the grid's spec."""
    d, rec, c = result.dog, result.record, result.costs
    row = (d.phi, d.m1, d.m2, d.m3, d.m4, c.simulation, c.hardware, float(rec.fell),
           rec.x_fall if rec.x_fall is not None else np.nan, rec.distance, rec.duration, len(rec.steps),
           c.speed_error, c.transport)
    return {col: float(v) for col, v in zip(COLUMNS, row, strict=True)}
