"""How much better than the hand-tuned defaults can a controller be on experiment (a)'s robots?

    python benchmarks/warm_headroom.py [--robots 3] [--evaluations 150] [--sigma 0.08]

The warm goal of the BO experiments asks for a best cost of at most 0.9x the defaults' own within 20
trials. This measures the room there is, two ways, with far more trials than a lab has:

- on the robot: CMA-ES started at the defaults on the robot's own 30 s cost (experiment (a)'s objective,
  evaluated exactly, no model). If it cannot get to 0.9x in 150 trials, no optimizer will in 20;
- in simulation: CMA-ES from the defaults on the nominal model's cost of the same run, its best controller
  then tried on each robot: how much of the simulator's improvement carries over.

It also splits the defaults' cost into its speed-tracking and transport parts (where any gain must come from),
and measures how well the simulator ranks controllers near the defaults for the robot (why the service's
search around a known controller runs on the nominal model's trial run, ``dogbo_sim.neighbourhood``).
"""

from __future__ import annotations

import argparse

import cma
import numpy as np
from _report import write_section
from bo_experiments import EXPERIMENTS, Objective
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.grid_chunk import grid_row
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant
from scipy.stats import spearmanr
from tqdm import tqdm

SPACE, GRID_SECONDS, PROFILE, SECONDS, _, SEED_OFFSET = EXPERIMENTS["a"]


def cma_from_defaults(objective: Objective, evaluations: int, sigma: float, seed: int,
                      label: str) -> list[tuple[list[float], float]]:
    """Every (params, cost) CMA-ES tried, in order, starting at the defaults (the first entry)."""
    space = get_space(SPACE)
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    history = [(list(space.defaults), objective(list(space.defaults))["cost"])]
    es = cma.CMAEvolutionStrategy((np.asarray(space.defaults) - lo) / (hi - lo), sigma,
                                  {"bounds": [0.0, 1.0], "seed": seed, "verbose": -9})
    with tqdm(total=evaluations, desc=label, unit="eval", leave=False) as bar:
        while len(history) <= evaluations:
            xs = es.ask()
            values = []
            for x in xs:
                params = [float(v) for v in lo + np.clip(x, 0, 1) * (hi - lo)]
                values.append(objective(params)["cost"])
                history.append((params, values[-1]))
                bar.update()
            es.tell(xs, values)
    return history[:evaluations + 1]


def local_ranks(points: int, sigma: float) -> dict[str, float]:
    """Near the defaults, how well do the simulator's numbers rank controllers for robot 0? ``points``
    Gaussian draws around the defaults (``sigma`` a share of each axis), each run on the robot and on the
    nominal model (the trial's 30 s run, and the grid's 5 s window): Spearman rho of the robot's cost
    against each, over the draws that walked on the robot."""
    space = get_space(SPACE)
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    centre = (np.asarray(space.defaults) - lo) / (hi - lo)
    robot = ModelVariant.perturbed(SEED_OFFSET)
    rng = np.random.default_rng(0)
    rows = []
    for _ in tqdm(range(points), desc="local ranks", unit="point", leave=False):
        p = [float(v) for v in lo + np.clip(centre + sigma * rng.standard_normal(space.dim), 0, 1) * (hi - lo)]
        on_robot = evaluate(JobSpec(space=SPACE, params=p, profile=PROFILE, seconds=SECONDS, variant=robot))
        nominal = evaluate(JobSpec(space=SPACE, params=p, profile=PROFILE, seconds=SECONDS))
        window = grid_row(evaluate(JobSpec(space=SPACE, params=p, profile="0.5", seconds=GRID_SECONDS)))
        rows.append((on_robot.costs.simulation, nominal.costs.simulation, window["phi"],
                     window["transport"] / max(window["steps"], 1.0)))
    a = np.array(rows)
    walked = a[:, 0] < 50
    return {"points": points, "walked": int(walked.sum()),
            **{k: float(spearmanr(a[walked, 0], a[walked, j])[0])
               for j, k in ((1, "nominal_run"), (2, "grid_phi"), (3, "grid_transport_per_step"))}}


def first_reaching(history: list[tuple[list[float], float]], target: float) -> str:
    hits = [i for i, (_, c) in enumerate(history) if c <= target]
    return str(hits[0]) if hits else "never"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--robots", type=int, default=3)
    parser.add_argument("--evaluations", type=int, default=150)
    parser.add_argument("--sigma", type=float, default=0.08, help="CMA-ES step size, share of each axis")
    parser.add_argument("--rank-points", type=int, default=40, help="draws around the defaults for the ranks")
    parser.add_argument("--rank-sigma", type=float, default=0.05)
    args = parser.parse_args()
    ranks = local_ranks(args.rank_points, args.rank_sigma)
    nominal = Objective("a_nominal", 0, SPACE, PROFILE, SECONDS, GRID_SECONDS, None)
    in_sim = cma_from_defaults(nominal, args.evaluations, args.sigma, 1, "nominal model")
    sim_best, sim_cost = min(in_sim[1:], key=lambda h: h[1])
    rows = []
    for run in range(args.robots):
        robot = Objective("a", run, SPACE, PROFILE, SECONDS, GRID_SECONDS, SEED_OFFSET + run)
        history = cma_from_defaults(robot, args.evaluations, args.sigma, run + 1, f"robot {run}")
        defaults = history[0][1]
        split = evaluate(JobSpec(space=SPACE, params="default", profile=PROFILE, seconds=SECONDS,
                                 variant=ModelVariant.perturbed(SEED_OFFSET + run))).costs
        best = min(c for _, c in history)
        best_20 = min(c for _, c in history[:20])
        rows.append(f"| {run} | {defaults:.2f} | {split.speed_error:.2f} | {split.transport:.2f} | "
                    f"{best_20 / defaults:.2f} | {best / defaults:.2f} | {first_reaching(history, 0.95 * defaults)} | "
                    f"{first_reaching(history, 0.9 * defaults)} | {robot(sim_best)['cost'] / defaults:.2f} |")
    lines = [
        "## Headroom above the defaults (the warm goal)",
        "",
        f"Command: `python benchmarks/warm_headroom.py --robots {args.robots} --evaluations {args.evaluations} "
        f"--sigma {args.sigma:g} --rank-points {args.rank_points} --rank-sigma {args.rank_sigma:g}` "
        "(experiment (a)'s first robots and objective; CMA-ES from the 9-D defaults, "
        "step size a share of each axis)",
        "",
        f"In simulation (nominal model, the same 30 s run): the defaults cost {in_sim[0][1]:.2f}, CMA-ES's best "
        f"of {args.evaluations} {sim_cost:.2f} ({sim_cost / in_sim[0][1]:.2f}x).",
        "",
        f"Near the defaults ({ranks['points']} Gaussian draws, {args.rank_sigma:g} of each axis; "
        f"{ranks['walked']} walked "
        f"on robot 0), Spearman rho of robot 0's cost with the nominal model's cost of the same 30 s run: "
        f"{ranks['nominal_run']:+.2f}; with the grid window's phi {ranks['grid_phi']:+.2f} and its transport per step "
        f"{ranks['grid_transport_per_step']:+.2f}.",
        "",
        "| robot | defaults' cost | of which speed error | of which transport | CMA-ES on the robot, best of 20 "
        f"/ defaults | best of {args.evaluations} / defaults | trials to 0.95x | trials to 0.9x "
        "| the simulator's best on this robot / defaults |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    write_section("warm-headroom", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
