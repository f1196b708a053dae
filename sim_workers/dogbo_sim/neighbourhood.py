"""A search in simulation around a known controller: what the simulator says would improve on it.

A lab's hand-tuned controller sits where the grid is sparse: of the 100,000-point 9-D grid, the point
nearest the 9-D defaults is 0.27 away in the box scaled to [0, 1]^9 (16% of its farthest axis), and none
lies within 8% of every axis. No grid point is a small change of the controller. Near it, though, the
nominal model's cost of the trial's own run ranks controllers almost as the robot does (Spearman 0.97 over
40 points within 5% of each axis, benchmarks/warm_headroom.py), and CMA-ES on the nominal model finds
controllers that also cost the robots 8-12% less. So the search runs CMA-ES from the known controller on
the trial's run (nominal model), inside the study's safe box, and keeps every controller it simulated,
each with its grid-window row too (so that the optimizer's grid features exist for it).

With ``variants`` = K > 0 (a study on a robust table), the ``ROBUST_NEIGHBOURS`` cheapest neighbours that
walked are also run on the table's K model variants (``variants.uncertain_variants``), on the trial's own run:
how many walked is what the walk model knows of them (``proposers.walk_model``), as the table's share is for a
grid point.

Pure function of the job: the same job gives the same rows.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from dogbo_sim.contract import JobSpec, iter_batch
from dogbo_sim.costs import CostKind
from dogbo_sim.grid_chunk import grid_row
from dogbo_sim.variants import uncertain_variants

DEFAULT_EVALUATIONS = 120
DEFAULT_SIGMA = 0.08  # CMA-ES's initial step, a share of each axis of the safe box
# Neighbours run on the model variants: a study proposes a handful of them (2-3 a warm run in
# benchmarks/fewer_falls.py), always among the cheapest in simulation; 24 x K runs of the trial cost about
# 1.6x the search itself at K = 8.
ROBUST_NEIGHBOURS = 24


class NeighbourhoodJob(BaseModel):
    """Search around ``centre`` (its first simulation) with ``evaluations`` runs of ``trial``'s spec."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    centre: list[float]
    trial: JobSpec = Field(description="the trial's run on the nominal model (its params are replaced)")
    grid_window: JobSpec | None = Field(None, description="the grid's spec, for each point's grid row")
    lower: list[float]
    upper: list[float]
    evaluations: int = Field(DEFAULT_EVALUATIONS, ge=1, le=2000)
    sigma: float = Field(DEFAULT_SIGMA, gt=0.0, le=0.5)
    seed: int = Field(0, ge=0, lt=2**31)
    cost_kind: CostKind = "simulation"
    variants: int = Field(0, ge=0, le=64, description="model variants each of the cheapest walkers is also run on")
    variants_seed: int = Field(0, ge=0, le=2**53 - 1)

    @model_validator(mode="after")
    def _same_dimension(self) -> NeighbourhoodJob:
        if not len(self.centre) == len(self.lower) == len(self.upper):
            raise ValueError("centre, lower and upper must have one value per parameter")
        if any(hi <= lo for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise ValueError("each upper bound must exceed its lower bound")
        return self


class NeighbourRow(BaseModel):
    params: list[float]
    sim_cost: float  # the trial's cost (the study's kind) on the nominal model
    fell: bool
    grid_row: dict[str, float | None] | None = None
    variants_walked: int | None = None  # of ``variants`` runs on the model variants (None: not run on them)
    variants: int = 0


def search(job: NeighbourhoodJob) -> list[NeighbourRow]:
    """Every controller CMA-ES simulated, in order; the first is the centre itself."""
    lo, hi = np.asarray(job.lower, dtype=float), np.asarray(job.upper, dtype=float)
    centre = np.clip((np.asarray(job.centre, dtype=float) - lo) / (hi - lo), 0.0, 1.0)
    rows: list[NeighbourRow] = []
    from dogbo_sim.simulation import Simulator  # loads pybullet: only where a run is made

    with Simulator() as sim:
        def run(unit: np.ndarray, exact: list[float] | None = None) -> float:
            params = exact or [float(v) for v in lo + np.clip(unit, 0.0, 1.0) * (hi - lo)]
            specs = [job.trial.model_copy(update={"params": params})]
            if job.grid_window is not None:
                specs.append(job.grid_window.model_copy(update={"params": params}))
            results = list(iter_batch(specs, sim))
            row = None
            if job.grid_window is not None:
                row = {k: (None if np.isnan(v) else v) for k, v in grid_row(results[1]).items()}
            cost = results[0].costs.of_kind(job.cost_kind)
            rows.append(NeighbourRow(params=params, sim_cost=cost, fell=results[0].record.fell, grid_row=row))
            return cost

        run(centre, [float(min(max(v, a), b)) for v, a, b in zip(job.centre, job.lower, job.upper, strict=True)])
        import cma  # here: the API's schemas read this module's defaults, and the client should not load CMA-ES

        es = cma.CMAEvolutionStrategy(centre, job.sigma, {"bounds": [0.0, 1.0], "seed": job.seed + 1,
                                                          "verbose": -9})
        while len(rows) < job.evaluations:
            xs = es.ask()
            values = [run(np.asarray(x)) for x in xs[: job.evaluations - len(rows)]]
            if len(values) < len(xs):
                break
            es.tell(xs, values)
        if job.variants > 0:
            _run_on_variants(job, rows, sim)
    return rows


def _run_on_variants(job: NeighbourhoodJob, rows: list[NeighbourRow], sim: object) -> None:
    """The cheapest walkers (not the centre, which the robot runs first) on the model variants."""
    walkers = sorted((i for i, r in enumerate(rows) if i > 0 and not r.fell), key=lambda i: rows[i].sim_cost)
    chosen = walkers[:ROBUST_NEIGHBOURS]
    walked = dict.fromkeys(chosen, 0)
    for variant in uncertain_variants(job.variants, job.variants_seed):
        specs = [job.trial.model_copy(update={"params": rows[i].params, "variant": variant, "keep_log": False,
                                              "trajectory_hz": None}) for i in chosen]
        for i, result in zip(chosen, iter_batch(specs, sim), strict=True):  # type: ignore[arg-type]
            walked[i] += int(not result.record.fell)
    for i in chosen:
        rows[i] = rows[i].model_copy(update={"variants_walked": walked[i], "variants": job.variants})


def run_neighbourhood_json(job_json: str) -> str:
    """``NeighbourhoodJob`` JSON in, a JSON list of ``NeighbourRow`` out (what workers run)."""
    rows = search(NeighbourhoodJob.model_validate_json(job_json))
    return "[" + ",".join(r.model_dump_json() for r in rows) + "]"
