"""A chunk of a DoG grid: many controllers of one space, one short simulation each, compact results;
and a trial's preview job, which adds its grid row when the trial is off the grid.

This is what simulation workers run for grid builds; the arrays come back to the server, which stores
them. Pure function of its arguments: rerunning a chunk gives the same arrays.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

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


class PreviewJob(BaseModel):
    """A trial's preview (the full-length run, trajectory kept) and, for a trial off the grid, the grid's
    own spec for its parameters, so the optimizer sees that controller's grid row.

    ``variants`` = K > 0 makes it a robust preview: the same run (no trajectory) also on the K model variants of
    a robust table (``uncertain_variants(K, variants_seed)``, the table's own). The table's 5 s window at one
    speed cannot tell a fragile walker from a robust one; the trial's whole profile on the variants can
    (benchmarks/robust_preview_probe.py: AUC 0.81 for the robots' outcomes against 0.67 for the nominal run)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    preview: JobSpec
    grid_window: JobSpec | None = None
    variants: int = Field(0, ge=0, le=64)
    variants_seed: int = Field(0, ge=0, le=2**53 - 1)


class PreviewOutcome(BaseModel):
    preview: JobResult
    grid_row: dict[str, float | None] | None = None
    variants_walked: list[bool] = []  # per variant of a robust preview, in order: did the trial's run walk


def run_preview_json(job_json: str) -> str:
    """``PreviewJob`` JSON in, ``PreviewOutcome`` JSON out (what workers run for previews)."""
    job = PreviewJob.model_validate_json(job_json)
    from dogbo_sim.simulation import Simulator  # loads pybullet: only where a run is made

    with Simulator() as sim:
        results = list(iter_batch([job.preview] + ([job.grid_window] if job.grid_window else []), sim))
        plain = job.preview.model_copy(update={"trajectory_hz": None, "keep_log": False})
        runs = [plain.model_copy(update={"variant": v}) for v in uncertain_variants(job.variants, job.variants_seed)]
        walked = [not r.record.fell for r in iter_batch(runs, sim)]
    row = None
    if job.grid_window is not None:
        row = {k: (None if np.isnan(v) else v) for k, v in grid_row(results[1]).items()}
    return PreviewOutcome(preview=results[0], grid_row=row, variants_walked=walked).model_dump_json()
