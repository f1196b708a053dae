"""Why the default kernel is what it is: the measurements behind ``dog_cost`` and the grid start.

    python benchmarks/dog_cost_probe.py [--grid-9d 16384] [--runs 12] [--weights 0,1,3,6]

On experiment (a)'s robots (``bo_experiments.py``; its evaluation cache is reused and extended):
1. Spearman rho between each grid column and the trial cost, over the walking trials of the cached
   evaluations whose controller also walked in the grid: what ranks walkers.
2. First-trial rules on the first ``--runs`` robots: the grid's best-phi point against the grid walker
   with the lowest simulated cost, and the best predicted cost among the top 0.5% phi.
3. dog_cost's prior weight (``kernels.PRIOR_WEIGHT``), cold starts, median best cost at 10 and 20.
"""

from __future__ import annotations

import argparse
import glob
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import bo_experiments as bx
import numpy as np
from _report import write_section
from scipy.stats import spearmanr

SPACE, PROFILE, SECONDS, GRID_SECONDS, OFFSET = "raibert9d", "speed-up-down", 30.0, 5.0, 1000


def objective(run: int) -> bx.Objective:
    return bx.Objective("a", run, SPACE, PROFILE, SECONDS, GRID_SECONDS, OFFSET + run)


def ranking(table: dict[str, np.ndarray]) -> list[str]:
    key = {",".join(f"{v:.10g}" for v in p): i for i, p in enumerate(table["points"])}
    rows = [(key[r["key"]], r["cost"]) for f in glob.glob(str(bx.RESULTS / "exp_a" / "run_*.jsonl"))
            for r in map(json.loads, Path(f).read_text().splitlines()) if not r["fell"] and r["key"] in key]
    idx = np.array([i for i, _ in rows], dtype=int)
    cost = np.array([c for _, c in rows])
    keep = table["fell"][idx] == 0
    idx, cost = idx[keep], cost[keep]
    steps = np.maximum(table["steps"][idx], 1.0)
    columns = {"phi": table["phi"][idx], "RMS speed error per step": table["speed_error"][idx] / np.sqrt(steps),
               "transport per second": table["transport"][idx] / table["duration"][idx],
               "transport per step": table["transport"][idx] / steps, "grid cost (eq. 2)": table["cost_sim"][idx]}
    out = [f"Walking trials of grid walkers: {len(idx)} ({len(set(idx.tolist()))} controllers).", "",
           "| grid column | Spearman rho with the trial cost |", "|---|---|"]
    out += [f"| {name} | {spearmanr(v, cost).statistic:+.2f} |" for name, v in columns.items()]
    return out


def start_rules(table: dict[str, np.ndarray], runs: int) -> list[str]:
    walked = table["fell"] == 0
    steps = np.maximum(table["steps"], 1.0)
    predicted = np.sqrt(75) * table["speed_error"] / np.sqrt(steps) + 75 * table["transport"] / steps
    top = walked & (table["phi"] >= np.percentile(table["phi"], 99.5))
    rules = {"highest phi (the grid start)": int(np.argmax(table["phi"])),
             "lowest grid cost among grid walkers": int(np.argmin(np.where(walked, table["cost_sim"], np.inf))),
             "best predicted trial cost in the top 0.5% phi": int(np.argmin(np.where(top, predicted, np.inf)))}
    out = ["| first-trial rule | grid phi | walked | median cost |", "|---|---|---|---|"]
    for name, row in rules.items():
        res = [objective(r)(table["points"][row].tolist()) for r in range(runs)]
        out.append(f"| {name} | {table['phi'][row]:.1f} | {sum(not x['fell'] for x in res)}/{runs} "
                   f"| {np.median([x['cost'] for x in res]):.2f} |")
    return out


def _weight_run(args: tuple[float, int, str]) -> tuple[float, list[dict]]:
    import dogbo.proposers.kernels as kernels
    import torch

    torch.set_num_threads(1)
    weight, run, grid_path = args
    kernels.PRIOR_WEIGHT = weight
    table = dict(np.load(grid_path))
    return weight, bx.grid_loop("dog_cost", table, GRID_SECONDS, objective(run), 20, 10_000 + run, warm=False)


def weights(grid_path: str, runs: int, values: list[float], workers: int) -> list[str]:
    traces: dict[float, list[list[dict]]] = {}
    with ProcessPoolExecutor(workers) as pool:
        for w, trace in pool.map(_weight_run, [(w, r, grid_path) for w in values for r in range(runs)]):
            traces.setdefault(w, []).append(trace)
    out = ["| prior weight | median best cost at 10 (95% CI) | at 20 (95% CI) |", "|---|---|---|"]
    for w, runs_ in traces.items():
        cells = []
        for t in (10, 20):
            med, lo, hi = bx.bootstrap_median(bx.best_costs(runs_, t))
            cells.append(f"{med:.2f} ({lo:.2f}-{hi:.2f})")
        out.append(f"| {w:g} | " + " | ".join(cells) + " |")
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grid-9d", type=int, default=16384)
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--weights", default="0,1,3,6")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    table = bx.build_grid(SPACE, args.grid_9d, GRID_SECONDS, args.workers)
    grid_path = str(bx.RESULTS / f"grid_{SPACE}_{args.grid_9d}_{GRID_SECONDS:g}s.npz")
    body = ["## Why dog_cost (the default kernel) and the grid start", "",
            f"Command: `python benchmarks/dog_cost_probe.py --grid-9d {args.grid_9d} --runs {args.runs} "
            f"--weights {args.weights}` (experiment (a)'s robots and evaluation cache)", "",
            "**What ranks walkers** (phi finds walkers, but among them the cost rises with phi):", "",
            *ranking(table), "", f"**The first trial without a known controller** ({args.runs} robots):", "",
            *start_rules(table, args.runs), "", f"**dog_cost's prior weight** ({args.runs} cold runs):", "",
            *weights(grid_path, args.runs, [float(w) for w in args.weights.split(",")], args.workers)]
    write_section("dog-cost-probe", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
