"""The paper's simulation experiments rerun on our simulator: DoG-BO against SE, random sampling and the
optimizers a lab would pick instead (paper Fig. 6 and section V).

    python benchmarks/bo_experiments.py [--runs 50] [--trials 20] [--grid-9d 16384] [--grid-5d 20000]
                                        [--only a,b,c] [--workers N]

(a) 9-D: a DoG table on the nominal model (5 s at 0.5 m/s); each run a new stand-in robot (masses and
    torso inertia perturbed by up to 15%), the speed-up-down profile for 30 s, cost eq. 2. For each of
    DoG, adjusted DoG, DoG-ARD, SE and random: the fraction of runs with a walking point after each trial.
(b) 5-D: a table of 3.5 s at 0.5 m/s; the paper's 5-D profile on perturbed stand-ins; trials until the
    first walking point.
(c) peers on (a)'s objective and budget: Optuna's TPE and GP samplers, and BoTorch's SE GP with log-EI
    optimized continuously over the box.

Resumable: grid chunks and every evaluation are cached under benchmarks/results/ (a rerun replays the
cache: the proposers are deterministic given the seed and the history).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from _report import write_section
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.registry import get_proposer
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.grid_chunk import run_grid_chunk
from dogbo_sim.landscape import sobol_points
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant
from tqdm import tqdm

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
FIGURE = HERE / "figures" / "bo_walking_fraction.png"
GRID_METHODS = ("dog", "dog_adjusted", "dog_ard", "se", "random")
PEERS = ("optuna_tpe", "optuna_gp", "botorch_se_continuous")
LABELS = {"dog": "DoG", "dog_adjusted": "adjusted DoG", "dog_ard": "DoG-ARD", "se": "SE (grid)",
          "random": "random (grid)", "optuna_tpe": "Optuna TPE", "optuna_gp": "Optuna GP",
          "botorch_se_continuous": "BoTorch SE, continuous"}
EXPERIMENTS = {
    # name: space, grid seconds, trial profile, trial seconds, methods, variant seed offset
    "a": ("raibert9d", 5.0, "speed-up-down", 30.0, GRID_METHODS, 1000),
    "b": ("raibert5d", 3.5, "paper5d", 30.0, GRID_METHODS, 2000),
    "c": ("raibert9d", 5.0, "speed-up-down", 30.0, PEERS, 1000),
}
CHUNK = 128


# ------------------------------------------------------------------------------------------------ grids

def build_grid(space: str, n: int, seconds: float, workers: int) -> dict[str, np.ndarray]:
    """The DoG table of ``n`` Sobol points (seed 0) on the nominal model, one cached file per chunk."""
    final = RESULTS / f"grid_{space}_{n}_{seconds:g}s.npz"
    if final.exists():
        return dict(np.load(final))
    points = sobol_points(space, n, 0)
    folder = RESULTS / f"grid_{space}_{n}_{seconds:g}s_chunks"
    folder.mkdir(parents=True, exist_ok=True)
    todo = [i for i in range(0, n, CHUNK) if not (folder / f"{i}.npz").exists()]
    with tqdm(total=n, initial=n - sum(min(CHUNK, n - i) for i in todo), desc=f"grid {space}", unit="pt") as bar, \
            ProcessPoolExecutor(workers) as pool:
        futures = {pool.submit(run_grid_chunk, space, points[i:i + CHUNK], "0.5", seconds): i for i in todo}
        for fut in as_completed(futures):
            i = futures[fut]
            np.savez(folder / f"{i}.npz", **fut.result())
            bar.update(min(CHUNK, n - i))
    parts = [dict(np.load(folder / f"{i}.npz")) for i in range(0, n, CHUNK)]
    table = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    table["points"] = points
    np.savez(final, **table)
    return table


# ------------------------------------------------------------------------------------------- objective

class Objective:
    """One stand-in robot: evaluations cached in a JSON-lines file (shared by every method of a run)."""

    def __init__(self, exp: str, run: int, space: str, profile: str, seconds: float, grid_seconds: float,
                 variant_seed: int) -> None:
        self.space, self.profile, self.seconds, self.grid_seconds = space, profile, seconds, grid_seconds
        self.variant = ModelVariant.perturbed(variant_seed)
        self.path = RESULTS / f"exp_{exp}" / f"run_{run:03d}.jsonl"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.cache: dict[str, dict] = {}
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                if line.strip():
                    row = json.loads(line)
                    self.cache[row["key"]] = row

    def __call__(self, params: list[float]) -> dict:
        key = ",".join(f"{v:.10g}" for v in params)
        if key not in self.cache:
            r = evaluate(JobSpec(space=self.space, params=params, profile=self.profile, seconds=self.seconds,
                                 variant=self.variant))
            row = {"key": key, "cost": r.costs.simulation, "fell": r.record.fell,
                   "phi_hw": r.dog.phi * self.grid_seconds / self.seconds}
            with self.path.open("a") as f:
                f.write(json.dumps(row) + "\n")
            self.cache[key] = row
        return self.cache[key]


# ------------------------------------------------------------------------------------------- optimizers

def grid_loop(kernel: str, table: dict[str, np.ndarray], grid_seconds: float, objective: Objective, trials: int,
              seed: int, stop_at_walk: bool = False) -> list[dict]:
    space = get_space(objective.space)
    grid = GridTable.from_arrays(table, np.asarray(space.lower), np.asarray(space.upper), grid_seconds)
    proposer = get_proposer(kernel)
    candidates = np.arange(len(grid.phi))
    obs: list[Observation] = []
    out = []
    for t in range(trials):
        (p,) = proposer.propose(grid, candidates, obs, [], 1, np.random.default_rng([seed, t]))
        candidates = candidates[candidates != p.grid_index]
        r = objective(p.params)
        obs.append(Observation(p.grid_index, p.params, r["cost"], r["phi_hw"]))
        out.append({"cost": r["cost"], "fell": r["fell"]})
        if stop_at_walk and not r["fell"]:
            break
    return out


def optuna_loop(sampler_name: str, objective: Objective, trials: int, seed: int) -> list[dict]:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = get_space(objective.space)
    sampler = (optuna.samplers.TPESampler(seed=seed) if sampler_name == "tpe"
               else optuna.samplers.GPSampler(seed=seed))
    study = optuna.create_study(sampler=sampler, direction="minimize")
    out = []
    for _ in range(trials):
        trial = study.ask()
        params = [trial.suggest_float(p.name, p.low, p.high) for p in space.parameters]
        r = objective(params)
        study.tell(trial, r["cost"])
        out.append({"cost": r["cost"], "fell": r["fell"]})
    return out


def botorch_continuous_loop(objective: Objective, trials: int, seed: int, initial: int = 2) -> list[dict]:
    """What a BoTorch user would write: SingleTaskGP (its default SE-family kernel, ARD), log-EI,
    optimize_acqf over the unit box."""
    import torch
    from botorch.acquisition import LogExpectedImprovement
    from botorch.fit import fit_gpytorch_mll
    from botorch.models import SingleTaskGP
    from botorch.models.transforms import Standardize
    from botorch.optim import optimize_acqf
    from gpytorch.kernels import RBFKernel, ScaleKernel
    from gpytorch.mlls import ExactMarginalLogLikelihood

    space = get_space(objective.space)
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    xs: list[np.ndarray] = []
    ys: list[float] = []
    out = []
    bounds = torch.stack([torch.zeros(space.dim), torch.ones(space.dim)]).double()
    for t in range(trials):
        if t < initial:
            u = rng.random(space.dim)
        else:
            x = torch.tensor(np.array(xs)).double()
            y = torch.tensor(ys).double().unsqueeze(-1)
            gp = SingleTaskGP(x, -y, covar_module=ScaleKernel(RBFKernel(ard_num_dims=space.dim)),
                              outcome_transform=Standardize(m=1))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                # On a failed fit keep the initial hyperparameters, as a user's loop would carry on.
                with contextlib.suppress(Exception):
                    fit_gpytorch_mll(ExactMarginalLogLikelihood(gp.likelihood, gp))
                acq = LogExpectedImprovement(gp, best_f=float((-y).max()))
                cand, _ = optimize_acqf(acq, bounds=bounds, q=1, num_restarts=8, raw_samples=256)
            u = cand.detach().numpy().reshape(-1)
        params = [float(v) for v in np.clip(lo + u * (hi - lo), lo, hi)]
        r = objective(params)
        xs.append(np.clip(u, 0, 1))
        ys.append(r["cost"])
        out.append({"cost": r["cost"], "fell": r["fell"]})
    return out


def run_task(exp: str, run: int, grid_path: str | None, trials: int) -> dict[str, list[dict]]:
    import torch

    torch.set_num_threads(1)
    space, grid_seconds, profile, seconds, methods, offset = EXPERIMENTS[exp]
    objective = Objective(exp if exp != "c" else "a", run, space, profile, seconds, grid_seconds, offset + run)
    table = dict(np.load(grid_path)) if grid_path else None
    seed = 10_000 + run
    results = {}
    for m in methods:
        if m in GRID_METHODS:
            results[m] = grid_loop(m, table, grid_seconds, objective, trials, seed, stop_at_walk=exp == "b")
        elif m == "optuna_tpe":
            results[m] = optuna_loop("tpe", objective, trials, seed)
        elif m == "optuna_gp":
            results[m] = optuna_loop("gp", objective, trials, seed)
        else:
            results[m] = botorch_continuous_loop(objective, trials, seed)
    return results


# --------------------------------------------------------------------------------------------- reporting

def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def walking_curve(runs: list[list[dict]], trials: int) -> np.ndarray:
    """Fraction of runs with a walking point among their first t trials, t = 1..trials."""
    first = [next((i for i, r in enumerate(run) if not r["fell"]), trials) for run in runs]
    return np.array([[f < t for f in first] for t in range(1, trials + 1)]).mean(axis=1)


def summarize(results: dict[str, list[list[dict]]], trials: int) -> list[str]:
    rows = []
    for m, runs in results.items():
        n = len(runs)
        curve = walking_curve(runs, trials)
        k_end = round(curve[-1] * n)
        lo, hi = wilson(k_end, n)
        best_walking = [min(r["cost"] for r in run if not r["fell"]) for run in runs
                        if any(not r["fell"] for r in run)]
        first = [next((i + 1 for i, r in enumerate(run) if not r["fell"]), None) for run in runs]
        found = [f for f in first if f is not None]
        marks = [t for t in (3, 5, 10) if t <= trials]
        rows.append(
            f"| {LABELS[m]} | {n} | " + " | ".join(f"{100 * curve[t - 1]:.0f}%" for t in marks)
            + f" | **{100 * curve[-1]:.0f}%** ({100 * lo:.0f}-{100 * hi:.0f}%) "
            f"| {np.median(found) if found else float('nan'):.0f} "
            f"| {np.mean(best_walking) if best_walking else float('nan'):.2f} |"
        )
    return rows


def plot(all_results: dict[str, dict[str, list[list[dict]]]], trials: int) -> None:
    panels = [e for e in ("a", "b") if e in all_results]
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.2), squeeze=False)
    for ax, exp in zip(axes[0], panels, strict=True):
        merged = {**all_results[exp], **(all_results.get("c", {}) if exp == "a" else {})}
        t = np.arange(1, trials + 1)
        for m, runs in merged.items():
            curve = walking_curve(runs, trials)
            n = len(runs)
            ci = np.array([wilson(round(c * n), n) for c in curve])
            ax.plot(t, 100 * curve, label=LABELS[m], linestyle="--" if m in PEERS else "-")
            ax.fill_between(t, 100 * ci[:, 0], 100 * ci[:, 1], alpha=0.12)
        space, _, profile, _, _, _ = EXPERIMENTS[exp]
        ax.set_title(f"({exp}) {space}, {profile}, perturbed stand-ins")
        ax.set_xlabel("trial")
        ax.set_ylabel("runs with a walking point (%)")
        ax.set_ylim(0, 102)
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    FIGURE.parent.mkdir(exist_ok=True)
    fig.savefig(FIGURE, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--runs-b", type=int, default=None, help="runs of (b); default: --runs")
    parser.add_argument("--runs-c", type=int, default=None, help="runs of (c); default: --runs")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--grid-9d", type=int, default=16384)
    parser.add_argument("--grid-5d", type=int, default=20000)
    parser.add_argument("--only", default="a,b,c")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    wanted = [e.strip() for e in args.only.split(",") if e.strip()]
    runs = {"a": args.runs, "b": args.runs_b or args.runs, "c": args.runs_c or args.runs}
    sizes = {"raibert9d": args.grid_9d, "raibert5d": args.grid_5d}
    grid_paths: dict[str, str] = {}
    for exp in wanted:
        space, grid_seconds, *_ = EXPERIMENTS[exp]
        if exp != "c" and space not in grid_paths:
            build_grid(space, sizes[space], grid_seconds, args.workers)
            grid_paths[space] = str(RESULTS / f"grid_{space}_{sizes[space]}_{grid_seconds:g}s.npz")
    all_results: dict[str, dict[str, list[list[dict]]]] = {}
    tasks = [(exp, r) for exp in wanted for r in range(runs[exp])]
    with tqdm(total=len(tasks), desc="runs", unit="run") as bar, ProcessPoolExecutor(args.workers) as pool:
        futures = {pool.submit(run_task, exp, r, grid_paths.get(EXPERIMENTS[exp][0]) if exp != "c" else None,
                               args.trials): (exp, r) for exp, r in tasks}
        done: dict[tuple[str, int], dict[str, list[dict]]] = {}
        for fut in as_completed(futures):
            done[futures[fut]] = fut.result()
            bar.update()
    for exp, r in tasks:
        for m, trace in done[(exp, r)].items():
            all_results.setdefault(exp, {}).setdefault(m, []).append(trace)
    plot(all_results, args.trials)
    marks = [t for t in (3, 5, 10) if t <= args.trials]
    header = ("| method | runs | " + " | ".join(f"walking by {t}" for t in marks)
              + f" | walking by {args.trials} (95% CI) | median trials to walk | mean best walking cost |\n"
              + "|---" * (len(marks) + 5) + "|")
    body = [f"Command: `python benchmarks/bo_experiments.py --runs {args.runs} --trials {args.trials} "
            f"--grid-9d {args.grid_9d} --grid-5d {args.grid_5d} --only {args.only}"
            + (f" --runs-b {args.runs_b}" if args.runs_b else "") + (f" --runs-c {args.runs_c}" if args.runs_c else "")
            + "` (2 worker processes; each run a stand-in robot `ModelVariant.perturbed(seed)`, a new seed per "
            "run, the same robot for every method of that run)", ""]
    titles = {"a": f"(a) 9-D: DoG table of {args.grid_9d} points on the nominal model (5 s at 0.5 m/s); "
                   "speed-up-down profile, 30 s, cost eq. 2. Paper: DoG 96%, SE 56% after 20 trials",
              "b": f"(b) 5-D: table of {args.grid_5d} points (3.5 s at 0.5 m/s); the paper's 5-D profile. "
                   "Paper (hardware): DoG walking within 3 trials in 5/5 runs; SE 4/5 by 20",
              "c": "(c) peers on (a)'s objective and budget, optimizing continuously over the 9-D box"}
    for exp in wanted:
        body += [f"**{titles[exp]}**", "", header, *summarize(all_results[exp], args.trials), ""]
    body.append("![runs with a walking point against trials](benchmarks/figures/bo_walking_fraction.png)")
    write_section("bo-experiments", "## DoG-BO against SE, random and peers (paper Fig. 6)\n\n" + "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
