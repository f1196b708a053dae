"""What the study page's model plots cost: GET /studies/{id}/model's work beyond its database reads.

    python benchmarks/model_diagnostics.py [--repeats 7]

``studies.diagnostics.describe`` on a synthetic 9-D grid of 100,000 candidates with 20 and 50 scored trials:
the proposer's fit (hyperparameters refit: the observed costs span more than 50), the posterior mean and std
at every candidate in float64, first-order importance, a slice per parameter, the 2-D map and leave-one-out,
and the answer's models. Same grid, observations and clock as benchmarks/proposal_latency.py (the process's
CPU time, one thread per torch op pool as the server runs it).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import torch
from _report import write_section
from dogbo.proposers.base import GridTable, Observation
from dogbo.studies.diagnostics import describe
from dogbo.studies.models import Study
from dogbo.trials.models import Trial
from dogbo_sim.spaces import get_space
from proposal_latency import KERNELS, synthetic_table
from tqdm import tqdm

SIZE = 100_000
OBSERVATIONS = (20, 50)
GOAL_S = 1.0  # the study page waits for it once per new result


def one_call(kernel: str, grid: GridTable, rows: np.ndarray, trials: list[Trial], obs: list[Observation]) -> float:
    study = Study(id=1, space="raibert9d", kernel=kernel, acquisition="log_ei", hyper_policy="gated",
                  hyper_threshold=50.0, initial_random=0, seed=0)
    t0 = time.process_time()
    describe(study, grid, rows, trials, obs)
    return time.process_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    space = get_space("raibert9d")
    table = synthetic_table(SIZE)
    grid = GridTable.from_arrays(table, np.asarray(space.lower), np.asarray(space.upper), 5.0)
    out = []
    for n_obs in OBSERVATIONS:
        rng = np.random.default_rng(1)
        taken = rng.choice(SIZE, n_obs, replace=False)
        costs = np.where(np.arange(n_obs) % 2 == 0, 100 - rng.random(n_obs), 0.5 + 2.5 * rng.random(n_obs))
        obs = [Observation(int(r), table["points"][r].tolist(), float(c), float(table["phi"][r]) * 0.8)
               for r, c in zip(taken, costs, strict=True)]
        trials = [Trial(id=k + 1, number=k + 1, status="completed", params=o.params, cost=o.cost, fell=o.cost > 50)
                  for k, o in enumerate(obs)]
        rows = np.setdiff1d(np.arange(SIZE), taken)
        for kernel in KERNELS:
            one_call(kernel, grid, rows, trials, obs)  # warm-up
            times = [one_call(kernel, grid, rows, trials, obs)
                     for _ in tqdm(range(args.repeats), desc=f"{kernel} {n_obs}", unit="call")]
            p50, p95 = np.percentile(times, 50), np.percentile(times, 95)
            out.append(f"| {SIZE:,} | {n_obs} | {kernel} | {1000 * p50:.0f} ms | {1000 * p95:.0f} ms "
                       f"| p50 <= {GOAL_S:g} s {'met' if p50 <= GOAL_S else 'missed'} |")
    body = [
        "## Model plots (GET /studies/{id}/model)",
        "",
        f"Command: `python benchmarks/model_diagnostics.py --repeats {args.repeats}` ({platform.machine()}, one "
        f"process, torch {torch.__version__} with {torch.get_num_threads()} threads; 9-D synthetic grid as in "
        "proposal latency, every row a candidate but the trials'; the proposer's fit with hyperparameters refit, "
        "the float64 posterior at every candidate, importance, slices, the map, leave-one-out; CPU time of the "
        "process, database reads not included)",
        "",
        "| candidates | scored trials | kernel | p50 | p95 | goal |",
        "|---|---|---|---|---|---|",
        *out,
    ]
    write_section("model-diagnostics", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
