"""Time to propose: one BO proposal with 20 and 50 observations on 100,000- and 250,000-point grids, for each
kernel and for the service's default (dog_cost@0.1: dog_cost, the walk model over a robust table, a 10% fall
risk).

    python benchmarks/proposal_latency.py [--repeats 15]

What a proposal costs in the service once the grid file is loaded: the grid's table and candidate mask,
the kernel's features (for adjusted DoG, the mismatch GP over every row), the GP fit (the observed costs
span more than 50, so the gated policy refits every time: the worst case), and log-EI on every
candidate (the posterior screened in float32, and recomputed in float64 wherever the rounding could change
the pick). The grid's values are synthetic (latency depends on them only through how many candidates the
screen leaves to recompute in float64: 1 to 95 of them here); one process, one thread
per torch op pool as the server runs it. The clock is the process's CPU time (this machine is shared).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import torch
from _report import write_section
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.registry import get_proposer
from dogbo_sim.landscape import sobol_points
from dogbo_sim.spaces import get_space
from tqdm import tqdm

SIZES = (100_000, 250_000)
# "dog_cost@0.1": the service's default, dog_cost with the walk model and a 10% fall risk (a robust table).
KERNELS = ("dog_cost@0.1", "dog_cost", "dog", "dog_adjusted", "dog_ard", "se")
OBSERVATIONS = (20, 50)
GOALS = {(100_000, 50): 0.3, (100_000, 20): 0.5, (250_000, 20): 1.5, (250_000, 50): 1.5}
# Issue 11, goal 4: tighter for dog and dog_adjusted at 100,000 points and 50 observations.
KERNEL_GOALS = {(100_000, 50, "dog"): 0.2, (100_000, 50, "dog_adjusted"): 0.4}


def synthetic_table(n: int) -> dict[str, np.ndarray]:
    points = sobol_points("raibert9d", n, 0)
    rng = np.random.default_rng(0)
    walked = rng.random(n) < 0.15
    phi = np.where(walked, rng.uniform(20, 60, n), rng.uniform(-5, 5, n))
    return {"points": points, "phi": phi, "duration": np.where(walked, 5.0, rng.uniform(0.2, 5.0, n)),
            "fell": (~walked).astype(float), "steps": rng.integers(1, 25, n).astype(float),
            "speed_error": rng.uniform(0.2, 3.0, n), "transport": rng.uniform(0.2, 2.0, n),
            **{m: phi / 4 + rng.normal(0, 1, n) for m in ("m1", "m2", "m3", "m4")},
            # a robust table of 8 variants: a walker's share of walking variants
            "variants": np.full(n, 8.0), "variants_walked": np.where(walked, rng.integers(0, 9, n), 0).astype(float),
            "phi_spread": np.where(walked, rng.uniform(0, 20, n), 0.0), "phi_low": phi - 10 * walked}


def one_proposal(kernel: str, table: dict[str, np.ndarray], taken: np.ndarray, obs: list[Observation],
                 seed: int) -> float:
    space = get_space("raibert9d")
    t0 = time.process_time()
    grid = GridTable.from_arrays(table, np.asarray(space.lower), np.asarray(space.upper), 5.0)
    free = np.ones(len(grid.phi), dtype=bool)
    free[taken] = False
    name, _, risk = kernel.partition("@")
    proposer = get_proposer(name, fall_risk=float(risk) if risk else 1.0)
    proposer.propose(grid, np.flatnonzero(free), obs, [], 1, np.random.default_rng(seed))
    return time.process_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    rows = []
    for n in SIZES:
        table = synthetic_table(n)
        for n_obs in OBSERVATIONS:
            rng = np.random.default_rng(1)
            taken = rng.choice(n, n_obs, replace=False)
            # Half fell (cost near 100), half walked (cost 0.5-3): the costs span more than 50.
            costs = np.where(np.arange(n_obs) % 2 == 0, 100 - rng.random(n_obs), 0.5 + 2.5 * rng.random(n_obs))
            obs = [Observation(int(r), table["points"][r].tolist(), float(c), float(table["phi"][r]) * 0.8)
                   for r, c in zip(taken, costs, strict=True)]
            for kernel in KERNELS:
                one_proposal(kernel, table, taken, obs, 0)  # warm-up: imports, first allocations
                times = [one_proposal(kernel, table, taken, obs, s)
                         for s in tqdm(range(args.repeats), desc=f"{kernel} {n} {n_obs}", unit="call")]
                p50, p95 = np.percentile(times, 50), np.percentile(times, 95)
                goal = KERNEL_GOALS.get((n, n_obs, kernel), GOALS[(n, n_obs)])
                rows.append(f"| {n:,} | {n_obs} | {kernel} | {1000 * p50:.0f} ms | {1000 * p95:.0f} ms "
                            f"| p50 <= {goal:g} s {'met' if p50 <= goal else 'missed'} |")
    body = [
        "## Proposal latency",
        "",
        f"Command: `python benchmarks/proposal_latency.py --repeats {args.repeats}` ({platform.machine()}, "
        f"one process, torch {torch.__version__} with {torch.get_num_threads()} threads; 9-D grid, "
        "hyperparameters refit every call; CPU time of the process; the posterior over the candidates in float32 "
        "blocks of 2,048 rows, recomputed in float64 wherever its rounding bounds could change the pick)",
        "",
        "| grid points | observations | kernel | p50 | p95 | goal |",
        "|---|---|---|---|---|---|",
        *rows,
    ]
    write_section("proposal-latency", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
