"""The paper's simulation experiments rerun on our simulator: DoG-BO against SE, random sampling and the
optimizers a lab would pick instead (paper Fig. 6 and section V), each started cold (no known controller)
and warm (the space's hand-tuned defaults as trial 1).

    python benchmarks/bo_experiments.py [--runs 50] [--trials 20] [--grid-9d 100000] [--grid-5d 20000]
                                        [--only a,b,c] [--starts cold,warm] [--methods ...] [--workers N]

(a) 9-D: a DoG table on the nominal model (5 s at 0.5 m/s); each run a new stand-in robot (masses and
    torso inertia perturbed by up to 15%), the speed-up-down profile for 30 s, cost eq. 2.
(b) 5-D: a table of 3.5 s at 0.5 m/s; the paper's 5-D profile on perturbed stand-ins.
(c) peers on (a)'s objective and budget, optimizing continuously over the 9-D box: Optuna's TPE and GP
    samplers, BoTorch's SE GP with log-EI optimized continuously, and Ax's default generation strategy.
    Warm: the defaults enqueued (Optuna), attached (Ax) or given as the first point (BoTorch).
(d) 50-D VNMC (paper section V-D): a table of 30 s after the switch at 0.5 m/s (``--window-50d``; the
    paper's: 7 s); each run a stand-in robot perturbed as in (a) whose start-up also starts from a perturbed
    state (hip height, pitch, forward speed), so that its state at the switch varies (the paper's robustness
    check); 30 s at 0.5 m/s after the switch, cost eq. 2. Methods on the grid, and Optuna TPE over the box.

For every method: walking by 1, 3, 5, 10, 20 trials (Wilson 95% CIs), the median best cost over all runs
at 5, 10 and 20 trials (a run that never walked counts with its best fall; bootstrap 95% CIs), and the
mean best walking cost. phi_hw is the robot's phi on the grid's window (``contract.window_phi``).

Resumable: grid chunks, every evaluation and every finished run's trace are cached under
benchmarks/results/ (a rerun replays the cache: the proposers are deterministic given the seed and the
history), so an experiment can be run in passes (``--starts cold``, then ``--starts warm``) and reported
whole by a last call with ``--starts cold,warm``. A change to a proposer needs its traces deleted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import cache
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from _report import write_section
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.neighbourhood import Neighbourhood, propose
from dogbo.proposers.registry import get_proposer
from dogbo_sim.contract import JobSpec, evaluate, window_phi
from dogbo_sim.grid_chunk import grid_row, run_grid_chunk
from dogbo_sim.landscape import sobol_points
from dogbo_sim.neighbourhood import DEFAULT_EVALUATIONS, NeighbourhoodJob, search
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import InitialOffsets, ModelVariant
from tqdm import tqdm

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
FIGURE = HERE / "figures" / "bo_walking_fraction.png"
FIGURE_VNMC = HERE / "figures" / "bo_vnmc.png"
GRID_METHODS = ("dog_cost", "dog_cost_grid", "dog", "dog_adjusted", "dog_ard", "se", "random")
PEERS = ("optuna_tpe", "optuna_gp", "botorch_se_continuous", "ax_default")
LABELS = {"dog_cost": "**DoG-cost (default)**", "dog_cost_grid": "DoG-cost, grid only", "dog": "DoG",
          "dog_adjusted": "adjusted DoG", "dog_ard": "DoG-ARD", "se": "SE (grid)", "random": "random (grid)",
          "optuna_tpe": "Optuna TPE", "optuna_gp": "Optuna GP", "botorch_se_continuous": "BoTorch SE, continuous",
          "ax_default": "Ax default strategy"}
EXPERIMENTS = {
    # name: space, grid seconds, trial profile, trial seconds, methods, variant seed offset
    "a": ("raibert9d", 5.0, "speed-up-down", 30.0, GRID_METHODS, 1000),
    "b": ("raibert5d", 3.5, "paper5d", 30.0, GRID_METHODS, 2000),
    "c": ("raibert9d", 5.0, "speed-up-down", 30.0, PEERS, 1000),
    "d": ("vnmc50", 30.0, "0.5", 30.0, (*GRID_METHODS, "optuna_tpe"), 3000),
}
# (d)'s window, from the switch: the trial's 30 s by default, since the VNMC's gaits in the box drift (most
# controllers that walk 7 s fall later on the nominal model itself); --window-50d 7 gives the paper's table.

CHUNK = 128
WALK_MARKS = (1, 3, 5, 10, 20)
COST_MARKS = (5, 10, 20)


# ------------------------------------------------------------------------------------------------ grids

def grid_path(space: str, n: int, seconds: float, variants: int = 0) -> Path:
    return RESULTS / f"grid_{space}_{n}_{seconds:g}s{f'_v{variants}' if variants else ''}.npz"


def build_grid(space: str, n: int, seconds: float, workers: int, variants: int = 0) -> dict[str, np.ndarray]:
    """The DoG table of ``n`` Sobol points (seed 0) on the nominal model, one cached file per chunk; with
    ``variants`` = K, a robust table (each nominal walker also run on K model variants, ``run_grid_chunk``)."""
    final = grid_path(space, n, seconds, variants)
    if final.exists():
        return dict(np.load(final))
    points = sobol_points(space, n, 0)
    folder = final.with_name(final.stem + "_chunks")
    folder.mkdir(parents=True, exist_ok=True)
    todo = [i for i in range(0, n, CHUNK) if not (folder / f"{i}.npz").exists()]
    with tqdm(total=n, initial=n - sum(min(CHUNK, n - i) for i in todo), desc=f"grid {space}", unit="pt") as bar, \
            ProcessPoolExecutor(workers) as pool:
        futures = {pool.submit(run_grid_chunk, space, points[i:i + CHUNK], "0.5", seconds, None, None, variants): i
                   for i in todo}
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
                 variant_seed: int | None, variant: ModelVariant | None = None) -> None:
        """``variant_seed`` None: the nominal model instead of a perturbed robot (or ``variant``, when given). For
        (d) the robot's start also varies (``start_offsets``)."""
        self.space, self.profile, self.seconds, self.grid_seconds = space, profile, seconds, grid_seconds
        self.variant = ModelVariant() if variant_seed is None else ModelVariant.perturbed(variant_seed)
        if variant is not None:
            self.variant = variant
        if exp == "d" and variant_seed is not None:
            self.variant = self.variant.model_copy(update={"initial": start_offsets(variant_seed)})
        self.path = RESULTS / f"exp_{exp}" / f"run_{run:03d}.jsonl"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.cache: dict[str, dict] = {}
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                if line.strip():
                    row = json.loads(line)
                    self.cache[row["key"]] = row

    def __call__(self, params: list[float]) -> dict:
        """The robot's cost, whether it fell, and ``phi_hw`` on this experiment's grid window. A cached row
        keeps phi_hw per window (a table of another length reuses the trial, rescoring only phi_hw)."""
        key = ",".join(f"{v:.10g}" for v in params)
        window = f"{self.grid_seconds:g}"
        row = self.cache.get(key)
        if row is None or window not in row["phi_hw"]:
            spec = JobSpec(space=self.space, params=params, profile=self.profile, seconds=self.seconds,
                           variant=self.variant, keep_log=True)
            r = evaluate(spec)
            known = row["phi_hw"] if row else {}
            row = {"key": key, "cost": r.costs.simulation, "fell": r.record.fell,
                   "phi_hw": {**known, window: window_phi(r.log, spec, self.grid_seconds, r.record)}}
            with self.path.open("a") as f:
                f.write(json.dumps(row) + "\n")
            self.cache[key] = row
        return {"cost": row["cost"], "fell": row["fell"], "phi_hw": row["phi_hw"][window]}


def start_offsets(seed: int) -> InitialOffsets:
    """(d)'s robots start their start-up from a perturbed state, so that the state at the VNMC's switch varies:
    hip height +-2 cm, pitch +-0.05 rad, forward speed +-0.1 m/s (uniform)."""
    rng = np.random.default_rng([seed, 1])
    h, p, v = rng.uniform(-1.0, 1.0, 3)
    return InitialOffsets(hip_height=0.02 * float(h), pitch=0.05 * float(p), forward_speed=0.1 * float(v))


@cache
def defaults_grid_row(space: str, grid_seconds: float) -> dict[str, float]:
    """The defaults simulated on the grid's own spec (nominal model, 0.5 m/s): what the service computes
    for an off-grid baseline trial (its preview job)."""
    r = evaluate(JobSpec(space=space, params="default", profile="0.5", seconds=grid_seconds))
    return grid_row(r)


# ------------------------------------------------------------------------------------------- optimizers

@cache
def defaults_neighbourhood(space: str, profile: str, seconds: float, grid_seconds: float,
                           variants: int = 0) -> list[dict]:
    """The simulator's search around the defaults (what the service runs for a baseline trial): the same
    for every robot (it runs on the nominal model), so computed once and cached. ``variants``: as on a robust
    table of that many variants (seed 0), its cheapest walkers also run on them."""
    suffix = f"_v{variants}" if variants else ""
    path = RESULTS / f"neighbourhood_{space}_{profile}_{seconds:g}s_{DEFAULT_EVALUATIONS}{suffix}.json"
    return neighbourhood_rows(space, profile, seconds, grid_seconds, get_space(space).defaults, variants, path)


def neighbourhood_rows(space: str, profile: str, seconds: float, grid_seconds: float, centre: list[float],
                       variants: int, path: Path) -> list[dict]:
    """The simulator's search around ``centre`` over the whole box (``dogbo_sim.neighbourhood``), cached in
    ``path``: it runs on the nominal model (and the table's variants), so it is the same for every robot."""
    if not path.exists():
        s = get_space(space)
        job = NeighbourhoodJob(centre=centre, trial=JobSpec(space=space, profile=profile, seconds=seconds),
                               grid_window=JobSpec(space=space, profile="0.5", seconds=grid_seconds),
                               lower=list(s.lower), upper=list(s.upper), variants=variants)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps([r.model_dump() for r in search(job)]))
    return json.loads(path.read_text())


def grid_loop(kernel: str, table: dict[str, np.ndarray], grid_seconds: float, objective: Objective, trials: int,
              seed: int, warm: bool, stop_at_walk: bool = False) -> list[dict]:
    """One study on the grid. ``dog_cost`` is the service's default study: with a known controller, also the
    simulator's search around it (``proposers.neighbourhood``); ``dog_cost_grid`` the same kernel without."""
    space = get_space(objective.space)
    grid = GridTable.from_arrays(table, np.asarray(space.lower), np.asarray(space.upper), grid_seconds)
    proposer = get_proposer(kernel.removesuffix("_grid"))
    candidates = np.arange(len(grid.phi))
    obs: list[Observation] = []
    out = []
    nb = None
    if warm:
        r = objective(space.defaults)
        obs.append(Observation(None, space.defaults, r["cost"], r["phi_hw"],
                               defaults_grid_row(objective.space, grid_seconds)))
        out.append({"cost": r["cost"], "fell": r["fell"], "origin": "baseline"})
        if kernel == "dog_cost":
            rows = defaults_neighbourhood(objective.space, objective.profile, objective.seconds, grid_seconds)
            nb = Neighbourhood.from_rows(rows, [space.defaults])
    for t in range(len(out), trials):
        if stop_at_walk and out and not out[-1]["fell"]:
            break
        (p,) = propose(proposer, grid, candidates, obs, [], 1, np.random.default_rng([seed, t]), nb)
        r = objective(p.params)
        if p.grid_index is None:  # a neighbour: off the grid, with its own grid-window row
            nb = nb.with_tried([p.params])
            row = nb.grid_rows[nb.index_of(p.params)]
            obs.append(Observation(None, p.params, r["cost"], r["phi_hw"], row))
        else:
            candidates = candidates[candidates != p.grid_index]
            obs.append(Observation(p.grid_index, p.params, r["cost"], r["phi_hw"]))
        out.append({"cost": r["cost"], "fell": r["fell"], "origin": p.origin})
    return out


def optuna_loop(sampler_name: str, objective: Objective, trials: int, seed: int, warm: bool,
                constrained: bool = False) -> list[dict]:
    """``constrained``: the sampler is told about falls (``constraints_func``: 1 for a fall, infeasible; -1 for a
    walk)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = get_space(objective.space)
    constraints = {"constraints_func": lambda t: [t.user_attrs["fell"]]} if constrained else {}
    sampler = (optuna.samplers.TPESampler(seed=seed, **constraints) if sampler_name == "tpe"
               else optuna.samplers.GPSampler(seed=seed, **constraints))
    study = optuna.create_study(sampler=sampler, direction="minimize")
    if warm:
        study.enqueue_trial(dict(zip(space.names, space.defaults, strict=True)))
    out = []
    for _ in range(trials):
        trial = study.ask()
        params = [trial.suggest_float(p.name, p.low, p.high) for p in space.parameters]
        r = objective(params)
        trial.set_user_attr("fell", 1.0 if r["fell"] else -1.0)
        study.tell(trial, r["cost"])
        out.append({"cost": r["cost"], "fell": r["fell"]})
    return out


def ax_loop(objective: Objective, trials: int, seed: int, warm: bool) -> list[dict]:
    """Ax's default generation strategy (Sobol, then its BoTorch model), as a lab would call it."""
    from ax.api.client import Client
    from ax.api.configs import RangeParameterConfig

    space = get_space(objective.space)
    client = Client(random_seed=seed)
    client.configure_experiment(parameters=[RangeParameterConfig(name=p.name, parameter_type="float",
                                                                 bounds=(p.low, p.high)) for p in space.parameters])
    client.configure_optimization(objective="-cost")
    out = []
    if warm:
        r = objective(space.defaults)
        index = client.attach_trial(parameters=dict(zip(space.names, space.defaults, strict=True)))
        client.complete_trial(trial_index=index, raw_data={"cost": r["cost"]})
        out.append({"cost": r["cost"], "fell": r["fell"]})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        while len(out) < trials:
            for index, values in client.get_next_trials(max_trials=1).items():
                params = [float(np.clip(values[p.name], p.low, p.high)) for p in space.parameters]
                r = objective(params)
                client.complete_trial(trial_index=index, raw_data={"cost": r["cost"]})
                out.append({"cost": r["cost"], "fell": r["fell"]})
    return out


def botorch_continuous_loop(objective: Objective, trials: int, seed: int, warm: bool, initial: int = 2) -> list[dict]:
    """What a BoTorch user would write: SingleTaskGP (its default SE-family kernel, ARD), log-EI,
    optimize_acqf over the unit box; warm: the defaults are the first point."""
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
        if warm and t == 0:
            u = space.to_unit(np.asarray(space.defaults))
        elif t < initial:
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


def run_task(exp: str, run: int, grid_path: str | None, grid_seconds: float, trials: int, methods: tuple[str, ...],
             starts: tuple[str, ...], warm_methods: tuple[str, ...]) -> dict[str, list[dict]]:
    import torch

    torch.set_num_threads(1)
    space, _, profile, seconds, exp_methods, offset = EXPERIMENTS[exp]
    objective = Objective(exp if exp != "c" else "a", run, space, profile, seconds, grid_seconds, offset + run)
    table = dict(np.load(grid_path)) if grid_path else None
    seed = 10_000 + run
    # Finished traces are kept too, so that a report over runs made in several passes (cold, then warm)
    # replays them without recomputing every proposal. They depend on the grid: one folder per table.
    traces = RESULTS / f"exp_{exp}" / f"traces_{Path(grid_path).stem if grid_path else 'continuous'}"
    traces.mkdir(parents=True, exist_ok=True)
    results = {}
    for start in starts:
        warm = start == "warm"
        for m in (m for m in exp_methods if m in (warm_methods if warm else methods)):
            if m == "dog_cost_grid" and not warm:  # without a known controller it is dog_cost exactly
                continue
            kept = traces / f"{m}_{start}_{trials}_{run:03d}.json"
            if kept.exists():
                results[f"{m}|{start}"] = json.loads(kept.read_text())
                continue
            if m in GRID_METHODS:
                trace = grid_loop(m, table, grid_seconds, objective, trials, seed, warm, stop_at_walk=exp == "b")
            elif m in ("optuna_tpe", "optuna_gp"):
                trace = optuna_loop(m.removeprefix("optuna_"), objective, trials, seed, warm)
            elif m == "ax_default":
                trace = ax_loop(objective, trials, seed, warm)
            else:
                trace = botorch_continuous_loop(objective, trials, seed, warm)
            kept.write_text(json.dumps(trace))
            results[f"{m}|{start}"] = trace
    return results


# --------------------------------------------------------------------------------------------- reporting

def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return float("nan"), float("nan")
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def walking_curve(runs: list[list[dict]], trials: int) -> np.ndarray:
    """Fraction of runs with a walking point among their first t trials, t = 1..trials."""
    first = [next((i for i, r in enumerate(run) if not r["fell"]), trials) for run in runs]
    return np.array([[f < t for f in first] for t in range(1, trials + 1)]).mean(axis=1)


def best_costs(runs: list[list[dict]], t: int) -> np.ndarray:
    """Each run's best cost over its first t trials, falls included."""
    return np.array([min(r["cost"] for r in run[:t]) for run in runs])


def bootstrap_median(values: np.ndarray, n: int = 4000, seed: int = 0) -> tuple[float, float, float]:
    rng = np.random.default_rng(seed)
    boots = np.median(rng.choice(values, size=(n, len(values)), replace=True), axis=1)
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return float(np.median(values)), float(lo), float(hi)


def summarize(results: dict[str, list[list[dict]]], trials: int, defaults_cost: np.ndarray | None) -> list[str]:
    rows = []
    for key, runs in results.items():
        m, start = key.split("|")
        n = len(runs)
        curve = walking_curve(runs, trials)
        cells = []
        for t in (t for t in WALK_MARKS if t <= trials):
            lo, hi = wilson(round(curve[t - 1] * n), n)
            cells.append(f"{100 * curve[t - 1]:.0f}% ({100 * lo:.0f}-{100 * hi:.0f})")
        for t in (t for t in COST_MARKS if t <= trials):
            med, lo, hi = bootstrap_median(best_costs(runs, t))
            cells.append(f"{med:.2f} ({lo:.2f}-{hi:.2f})")
        walking = [min(r["cost"] for r in run if not r["fell"]) for run in runs if any(not r["fell"] for r in run)]
        cells.append(f"{np.mean(walking):.2f}" if walking else "-")
        cells.append(f"{np.mean([sum(r['fell'] for r in run[:trials]) for run in runs]):.1f}")
        if defaults_cost is not None and start == "warm":
            ratio = best_costs(runs, trials) / defaults_cost[:n]
            cells.append(f"{np.median(ratio):.2f}")
        elif defaults_cost is not None:
            cells.append("")
        rows.append(f"| {LABELS[m]} | {start} | {n} | " + " | ".join(cells) + " |")
    return rows


def plot(all_results: dict[str, dict[str, list[list[dict]]]], trials: int) -> None:
    """(a) with its peers (c) in one figure, (d) in its own."""
    figures = {FIGURE: ("(a) 9-D, speed-up-down", {**all_results.get("a", {}), **all_results.get("c", {})}),
               FIGURE_VNMC: ("(d) 50-D VNMC, 0.5 m/s", all_results.get("d", {}))}
    for path, (title, merged) in figures.items():
        if merged:
            _plot(merged, trials, title, path)


def _plot(merged: dict[str, list[list[dict]]], trials: int, title: str, path: Path) -> None:
    starts = sorted({k.split("|")[1] for k in merged})
    fig, axes = plt.subplots(2, len(starts), figsize=(6 * len(starts), 8), squeeze=False)
    t = np.arange(1, trials + 1)
    for col, start in enumerate(starts):
        for key, runs in merged.items():
            m, s_ = key.split("|")
            if s_ != start:
                continue
            style = "--" if m in PEERS else "-"
            curve = walking_curve(runs, trials)
            axes[0, col].plot(t, 100 * curve, label=LABELS[m].strip("*"), linestyle=style)
            med = [np.median(best_costs(runs, k)) for k in t]
            axes[1, col].plot(t, med, label=LABELS[m].strip("*"), linestyle=style)
        axes[0, col].set_title(f"{title}, {start} start")
        axes[0, col].set_ylabel("runs with a walking point (%)")
        axes[0, col].set_ylim(0, 102)
        axes[1, col].set_ylabel("median best cost (falls included)")
        axes[1, col].set_yscale("log")
        for ax in axes[:, col]:
            ax.set_xlabel("trial")
            ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(exist_ok=True)
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--runs-b", type=int, default=None, help="runs of (b); default: --runs")
    parser.add_argument("--runs-c", type=int, default=None, help="runs of (c); default: --runs")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--grid-9d", type=int, default=100000)
    parser.add_argument("--grid-5d", type=int, default=20000)
    parser.add_argument("--grid-50d", type=int, default=10000)
    parser.add_argument("--window-50d", type=float, default=EXPERIMENTS["d"][1],
                        help="seconds after the switch of (d)'s table (the paper's: 7)")
    parser.add_argument("--only", default="a,b,c")
    parser.add_argument("--starts", default="cold,warm")
    parser.add_argument("--methods", default=",".join(GRID_METHODS + PEERS))
    parser.add_argument("--warm-methods", default=None, help="methods of the warm starts; default: --methods")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--no-report", action="store_true", help="print the tables, leave BENCHMARKS.md alone")
    parser.add_argument("--common", type=int, default=0,
                        help="also report the median best costs over the first N runs (to compare with a smaller "
                             "experiment on the same robots)")
    args = parser.parse_args()
    wanted = [e.strip() for e in args.only.split(",") if e.strip()]
    starts = tuple(s.strip() for s in args.starts.split(",") if s.strip())
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    warm_methods = tuple(m.strip() for m in (args.warm_methods or args.methods).split(",") if m.strip())
    runs = {"a": args.runs, "b": args.runs_b or args.runs, "c": args.runs_c or args.runs, "d": args.runs}
    sizes = {"raibert9d": args.grid_9d, "raibert5d": args.grid_5d, "vnmc50": args.grid_50d}
    windows = {exp: args.window_50d if exp == "d" else EXPERIMENTS[exp][1] for exp in EXPERIMENTS}
    grid_paths: dict[str, str] = {}
    for exp in wanted:
        space, grid_seconds = EXPERIMENTS[exp][0], windows[exp]
        if exp != "c" and space not in grid_paths:
            build_grid(space, sizes[space], grid_seconds, args.workers)
            grid_paths[space] = str(grid_path(space, sizes[space], grid_seconds))
    all_results: dict[str, dict[str, list[list[dict]]]] = {}
    tasks = [(exp, r) for exp in wanted for r in range(runs[exp])]
    with tqdm(total=len(tasks), desc="runs", unit="run") as bar, ProcessPoolExecutor(args.workers) as pool:
        futures = {pool.submit(run_task, exp, r, grid_paths.get(EXPERIMENTS[exp][0]) if exp != "c" else None,
                               windows[exp], args.trials, methods, starts, warm_methods): (exp, r)
                   for exp, r in tasks}
        done: dict[tuple[str, int], dict[str, list[dict]]] = {}
        for fut in as_completed(futures):
            done[futures[fut]] = fut.result()
            bar.update()
    for exp, r in tasks:
        for m, trace in done[(exp, r)].items():
            all_results.setdefault(exp, {}).setdefault(m, []).append(trace)
    # The defaults' own cost on each robot (trial 1 of every warm run), for the warm ratio column.
    defaults_cost = {}
    for exp in wanted:
        space, _, profile, seconds, _, offset = EXPERIMENTS[exp]
        grid_seconds = windows[exp]
        if "warm" in starts:
            defaults_cost[exp] = np.array([Objective(exp if exp != "c" else "a", r, space, profile, seconds,
                                                     grid_seconds, offset + r)(get_space(space).defaults)["cost"]
                                           for r in range(runs[exp])])
    plot(all_results, args.trials)
    walk_cols = [t for t in WALK_MARKS if t <= args.trials]
    cost_cols = [t for t in COST_MARKS if t <= args.trials]
    ratio = "warm" in starts
    header = ("| method | start | runs | " + " | ".join(f"walking by {t} (95% CI)" for t in walk_cols) + " | "
              + " | ".join(f"median best cost at {t} (95% CI)" for t in cost_cols) + " | mean best walking cost"
              + " | falls a run (mean)" + (" | median best at 20 / defaults' cost |" if ratio else " |") + "\n"
              + "|---" * (3 + len(walk_cols) + len(cost_cols) + 2 + int(ratio)) + "|")
    sizes_flag = {"a": f" --grid-9d {args.grid_9d}", "b": f" --grid-5d {args.grid_5d}", "c": "",
                  "d": f" --grid-50d {args.grid_50d} --window-50d {args.window_50d:g}"}
    titles = {"a": f"(a) 9-D: DoG table of {args.grid_9d:,} points on the nominal model (5 s at 0.5 m/s); "
                   "speed-up-down profile (0.4, 0.6, 1.0, 0.6, 0.2 m/s, 15 steps each), 30 s, cost eq. 2. "
                   "Paper: DoG 96%, SE 56% walking after 20 trials",
              "b": f"(b) 5-D: table of {args.grid_5d:,} points (3.5 s at 0.5 m/s); the paper's 5-D profile; "
                   "a run stops at its first walking trial (the paper's figure)",
              "c": "(c) peers on (a)'s objective and budget, optimizing continuously over the 9-D box",
              "d": f"(d) 50-D VNMC: table of {args.grid_50d:,} points ({args.window_50d:g} s after the switch at "
                   "0.5 m/s, nominal model); robots perturbed as in (a), their start-up from a perturbed state; "
                   "30 s at 0.5 m/s after the switch, cost eq. 2. Paper: DoG walking in 100% of runs by 20 trials"}
    for exp in wanted:
        body = [f"**{titles[exp]}**", "",
                f"Command: `python benchmarks/bo_experiments.py --only {exp} --runs {runs[exp]} --trials {args.trials}"
                f"{sizes_flag[exp]} --starts {args.starts} --methods {args.methods}"
                + (f" --warm-methods {args.warm_methods}" if args.warm_methods else "")
                + f"` ({args.workers} worker processes)",
                "", header, *summarize(all_results[exp], args.trials, defaults_cost.get(exp)), ""]
        if exp in defaults_cost:
            med, lo, hi = bootstrap_median(defaults_cost[exp])
            body += [f"The defaults' own cost on these robots: median {med:.2f} ({lo:.2f}-{hi:.2f}).", ""]
        if args.common and runs[exp] > args.common:
            body += [f"On the first {args.common} robots only (those of a smaller experiment), median best cost at "
                     "10 / 20 trials:", ""]
            for key, traces in all_results[exp].items():
                m, start = key.split("|")
                at = [bootstrap_median(best_costs(traces[:args.common], t)) for t in (10, 20)]
                cells = " / ".join(f"{v:.2f} ({lo:.2f}-{hi:.2f})" for v, lo, hi in at)
                body.append(f"- {LABELS[m]}, {start}: {cells}")
            body.append("")
        text = "\n".join(body)
        if not args.no_report:
            write_section(f"bo-experiments-{exp}", text)
        print(text)


if __name__ == "__main__":
    main()
