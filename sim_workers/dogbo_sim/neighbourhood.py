"""A search in simulation around a known controller: what the simulator says would improve on it.

A lab's hand-tuned controller sits where the grid is sparse: of the 100,000-point 9-D grid, the point
nearest the 9-D defaults is 0.27 away in the box scaled to [0, 1]^9 (16% of its farthest axis), and none
lies within 8% of every axis. No grid point is a small change of the controller. Near it, though, the
nominal model's cost of the trial's own run ranks controllers almost as the robot does (Spearman 0.97 over
40 points within 5% of each axis, benchmarks/warm_headroom.py), and CMA-ES on the nominal model finds
controllers that also cost the robots 8-12% less. So the search runs CMA-ES from the known controller on
the trial's run (nominal model), inside the study's safe box, and keeps every controller it simulated,
each with its grid-window row too (so that the optimizer's grid features exist for it).

Pure function of the job: the same job gives the same rows.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from dogbo_sim.contract import JobSpec, iter_batch
from dogbo_sim.costs import CostKind
from dogbo_sim.grid_chunk import grid_row

DEFAULT_EVALUATIONS = 120
DEFAULT_SIGMA = 0.08  # CMA-ES's initial step, a share of each axis of the safe box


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
    return rows


def run_neighbourhood_json(job_json: str) -> str:
    """``NeighbourhoodJob`` JSON in, a JSON list of ``NeighbourRow`` out (what workers run)."""
    rows = search(NeighbourhoodJob.model_validate_json(job_json))
    return "[" + ",".join(r.model_dump_json() for r in rows) + "]"
