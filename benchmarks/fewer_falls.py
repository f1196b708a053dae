"""Fewer falls on the robot: the walk model and risk-limited proposals (the service's default) against today's
dog_cost, DoG, SE, and peers given "fell" as a constraint, on two families of stand-in robots.

    python benchmarks/fewer_falls.py [--grid-9d 16384] [--variants 8] [--runs-a 50] [--runs-unlike 20]
                                     [--trials 20] [--methods ...] [--starts cold,warm] [--workers 2]

- (a): experiment (a)'s robots (``ModelVariant.perturbed(1000 + run)``: masses and torso inertia within 15%).
  The walk model's settings were chosen on these.
- unlike: a held-out family never tuned on (``dogbo_sim.variants.unlike_robot(5000 + run)``, UNLIKE_RANGES):
  weaker motors (60-90% of the torque limit), slipperier floors (friction 0.6-0.9), sensor noise 0.2-1.2 mrad
  and 2-11 ms of control delay, masses, inertia and SEA stiffness within 15%; partly outside the ranges the
  robust table's variants span.

The default, as the service, withdraws a proposal whose simulated preview (the nominal model on the trial's own
profile) fell and took its P(walk) under the limit, and proposes again (``trials.withdrawal``; at most 8 in a
row, then the next stays near a walker if it can); a withdrawn proposal is no robot trial. A proposal the walk
model still puts under the floor of a new controller (``proposers.repeat.floor``: 80% P(walk) at a 10% fall risk)
then is withdrawn too, and the study's best walker so far is run again in its place (``proposers.repeat``). A cold
study of the default gets the simulator's search around its first walker, as the service's.

Every method runs on the same robust table (``--variants`` model variants per nominal walker; the methods
other than the default ignore its extra columns, so for them it is the nominal table) and the same 30 s
speed-up-down trial, cost eq. 2, 20 trials. Warm: the 9-D defaults are trial 1, and the default and dog_cost
also search around them in simulation (the service's default study). Each proposal of the grid methods
carries the walk model's P(walk) (the default uses it; the others only report it), and each trial of the
default and of dog_cost is also run on the nominal model (its simulated preview), for the walk model's
calibration (Brier scores and a reliability diagram on the held-out robots' trials).

Resumable: evaluations and finished traces are cached under benchmarks/results/ (delete a method's traces
after changing it).
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import os
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from _report import write_section
from bo_experiments import (
    RESULTS,
    Objective,
    bootstrap_median,
    build_grid,
    defaults_grid_row,
    defaults_neighbourhood,
    neighbourhood_rows,
    optuna_loop,
)
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.neighbourhood import Neighbourhood, propose
from dogbo.proposers.registry import get_proposer
from dogbo.proposers.repeat import best_walker, under_floor
from dogbo.proposers.walk_model import fold_preview, offered_walk
from dogbo.statuses import TrialOrigin
from dogbo.trials.withdrawal import MAX_IN_A_ROW, lowered_under_limit
from dogbo_sim.neighbourhood import DEFAULT_EVALUATIONS
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant, uncertain_variants, unlike_robot
from tqdm import tqdm

SPACE, GRID_SECONDS, PROFILE, SECONDS = "raibert9d", 5.0, "speed-up-down", 30.0
FAMILIES = {"a": ("a", lambda r: ModelVariant.perturbed(1000 + r)), "unlike": ("u", lambda r: unlike_robot(5000 + r))}
GRID_METHODS = ("default", "default_nominal_preview", "dog_cost", "dog", "se")
METHODS = (*GRID_METHODS, "optuna_tpe_c", "ax_c")
WALK_METHODS = ("default", "default_nominal_preview")  # risk-limited, withdrawing proposals by their preview
LABELS = {"default": "**walk model, fall risk 10%, robust preview (new default)**",
          "default_nominal_preview": "walk model, fall risk 10%, nominal preview only",
          "dog_cost": "dog_cost (before the walk model)",
          "dog": "DoG", "se": "SE (grid)", "optuna_tpe_c": "Optuna TPE, constraints_func=fell",
          "ax_c": "Ax, outcome constraint fell <= 0.5"}
DEFAULT_FALL_RISK = 0.1
FIGURE = Path(__file__).resolve().parent / "figures" / "walk_model_reliability.png"


def grid_study(method: str, grid: GridTable, robot: Objective, previews: list[Objective], trials: int, seed: int,
               warm: bool) -> list[dict]:
    """``previews``: the nominal model, then the robust table's variants, on the trial's own profile (the robust
    preview; the other methods run the nominal one only)."""
    walk_limited = method in WALK_METHODS
    kernel = "dog_cost" if walk_limited else method
    proposer = get_proposer(kernel, fall_risk=DEFAULT_FALL_RISK if walk_limited else 1.0)
    space = get_space(SPACE)
    candidates = np.arange(len(grid))
    obs: list[Observation] = []
    out: list[dict] = []
    nb = None
    if warm:
        r = robot(space.defaults)
        obs.append(Observation(None, space.defaults, r["cost"], r["phi_hw"], defaults_grid_row(SPACE, GRID_SECONDS)))
        out.append({"cost": r["cost"], "fell": r["fell"], "origin": "baseline"})
        # A baseline that fell on the robot is no controller to search around (as the service: trials.neighbourhoods);
        # the study searches around its first walker, as a cold one.
        if method in (*WALK_METHODS, "dog_cost") and not (walk_limited and r["fell"]):
            k = int(np.nanmax(grid.columns["variants"])) if walk_limited and "variants" in grid.columns else 0
            rows = defaults_neighbourhood(SPACE, PROFILE, SECONDS, GRID_SECONDS, k)
            nb = Neighbourhood.from_rows(rows, [space.defaults])
    for t in range(len(out), trials):
        if walk_limited and nb is None and out and not out[-1]["fell"]:
            # A cold study's first walker: the simulator searches around it (trials.neighbourhoods), as the service.
            k = int(np.nanmax(grid.columns["variants"])) if "variants" in grid.columns else 0
            nb = Neighbourhood.from_rows(walker_neighbourhood(obs[-1].params, k), [o.params for o in obs])
        b = best_walker([o.params for o in obs], [o.cost for o in obs]) if walk_limited else None
        withdrawn = 0
        streak: list[tuple] = []  # this streak's withdrawn proposals: (proposal, card, card with the preview, runs)
        while True:  # the default withdraws a proposal whose preview fell under the limit, as the service does
            # After as many withdrawals in a row as the server makes, the next stays near a walker if it can.
            (p,) = propose(proposer, grid, candidates, obs, [], 1, np.random.default_rng([seed, t, withdrawn]), nb,
                           stay_near=walk_limited and withdrawn >= MAX_IN_A_ROW)
            walk = p.seen.get("walk")
            # Previews (for the withdrawals and the calibration figures) of the walk-limited methods' and dog_cost's
            # proposals; a neighbour's card holds its trial runs already.
            sim = None
            if walk is not None and method in (*WALK_METHODS, "dog_cost"):
                models = previews if method == "default" and walk.get("preview") is None else previews[:1]
                sim = [not m(p.params)["fell"] for m in models]
            after = walk if sim is None or walk.get("preview") else fold_preview(walk, sim)
            if walk_limited and p.grid_index is not None and lowered_under_limit(after) and withdrawn < MAX_IN_A_ROW:
                candidates = candidates[candidates != p.grid_index]
                streak.append((p, walk, after, sim))
                withdrawn += 1
                continue
            if streak and b is None:  # no walker to run again: the likeliest of the streak (as trials.reoffers)
                last = p  # a tie keeps the last one, as the service
                p, walk, after, sim = max([(p, walk, after, sim), *streak], key=lambda c: c[2]["probability"])
                if p is not last:  # the last one is withdrawn in the other's place: its point is used up
                    if last.grid_index is None:
                        nb = nb.with_tried([last.params])
                    else:
                        candidates = candidates[candidates != last.grid_index]
            break
        if b is not None and under_floor(after):  # the best walker again, the new one withdrawn (as the service)
            if p.grid_index is None:
                nb = nb.with_tried([p.params])
            else:
                candidates = candidates[candidates != p.grid_index]
            best = obs[b]
            r = robot(best.params)
            out.append({"cost": r["cost"], "fell": r["fell"], "origin": TrialOrigin.REPEAT.value,
                        "withdrawn_before": withdrawn, "skipped_p_walk": after["probability"]})
            obs.append(Observation(best.grid_index, best.params, r["cost"], r["phi_hw"], best.grid_row,
                                   best.trial_runs, TrialOrigin.REPEAT))
            continue
        r = robot(p.params)
        row = {"cost": r["cost"], "fell": r["fell"], "origin": p.origin, "withdrawn_before": withdrawn}
        if walk is not None:
            row |= {"p_walk": walk["probability"], "over_limit": bool(walk["over_limit"]),
                    "phi": float(grid.phi[p.grid_index]) if p.grid_index is not None else None}
        if sim is not None:
            row |= {"p_walk_preview": after["probability"], "preview_fell": not sim[0],
                    "trial_runs": after.get("trial_runs")}
        runs = (after or {}).get("trial_runs")
        runs = (runs["walked"], runs["of"]) if runs and runs["of"] > 1 else None
        offered = offered_walk(after) if after else None
        if p.grid_index is None:  # a neighbour: off the grid, with its own grid-window row
            nb = nb.with_tried([p.params])
            obs.append(Observation(None, p.params, r["cost"], r["phi_hw"], nb.grid_rows[nb.index_of(p.params)], runs,
                                   p.origin, offered))
        else:
            candidates = candidates[candidates != p.grid_index]
            obs.append(Observation(p.grid_index, p.params, r["cost"], r["phi_hw"], None, runs, p.origin, offered))
        out.append(row)
    return out


def walker_neighbourhood(centre: list[float], variants: int) -> list[dict]:
    """The simulator's search around a cold study's first walker (the service's, ``trials.neighbourhoods``); cached
    by the centre."""
    key = hashlib.sha1(json.dumps([round(v, 12) for v in centre]).encode()).hexdigest()[:16]
    path = RESULTS / "neighbourhoods" / f"{SPACE}_{PROFILE}_{SECONDS:g}s_{DEFAULT_EVALUATIONS}_v{variants}_{key}.json"
    return neighbourhood_rows(SPACE, PROFILE, SECONDS, GRID_SECONDS, centre, variants, path)


def ax_constrained(robot: Objective, trials: int, seed: int, warm: bool) -> list[dict]:
    """Ax's default generation strategy with an outcome constraint on the fall indicator."""
    from ax.api.client import Client
    from ax.api.configs import RangeParameterConfig

    space = get_space(SPACE)
    client = Client(random_seed=seed)
    client.configure_experiment(parameters=[RangeParameterConfig(name=p.name, parameter_type="float",
                                                                 bounds=(p.low, p.high)) for p in space.parameters])
    client.configure_optimization(objective="-cost", outcome_constraints=["fell <= 0.5"])
    out = []

    def tell(index: int, r: dict) -> None:
        client.complete_trial(trial_index=index, raw_data={"cost": r["cost"], "fell": float(r["fell"])})
        out.append({"cost": r["cost"], "fell": r["fell"]})

    if warm:
        r = robot(space.defaults)
        tell(client.attach_trial(parameters=dict(zip(space.names, space.defaults, strict=True))), r)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        while len(out) < trials:
            for index, values in client.get_next_trials(max_trials=1).items():
                tell(index, robot([float(np.clip(values[p.name], p.low, p.high)) for p in space.parameters]))
    return out


def run_task(family: str, run: int, grid_path: str, trials: int, methods: tuple[str, ...],
             starts: tuple[str, ...]) -> dict[str, list[dict]]:
    import torch

    torch.set_num_threads(1)
    cache_name, make = FAMILIES[family]
    robot = Objective(cache_name, run, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, make(run))
    table = dict(np.load(grid_path))
    k = int(np.nanmax(table["variants"])) if "variants" in table else 0
    previews = [Objective("nominal", 0, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, ModelVariant())]
    previews += [Objective(f"rp{j}", 0, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, v)  # the table's, seed 0
                 for j, v in enumerate(uncertain_variants(k, 0))]
    space = get_space(SPACE)
    grid = GridTable.from_arrays(table, np.asarray(space.lower), np.asarray(space.upper), GRID_SECONDS)
    traces = RESULTS / "fewer_falls" / f"{family}_{Path(grid_path).stem}"
    traces.mkdir(parents=True, exist_ok=True)
    seed = 10_000 + run
    results = {}
    for start in starts:
        for m in methods:
            kept = traces / f"{m}_{start}_{trials}_{run:03d}.json"
            if kept.exists():
                results[f"{m}|{start}"] = json.loads(kept.read_text())
                continue
            warm = start == "warm"
            if m in GRID_METHODS:
                trace = grid_study(m, grid, robot, previews, trials, seed, warm)
            elif m == "optuna_tpe_c":
                trace = optuna_loop("tpe", robot, trials, seed, warm, constrained=True)
            else:
                trace = ax_constrained(robot, trials, seed, warm)
            kept.write_text(json.dumps(trace))
            results[f"{m}|{start}"] = trace
    return results


# --------------------------------------------------------------------------------------------- reporting

def bootstrap_mean(values: np.ndarray, n: int = 4000, seed: int = 0) -> tuple[float, float, float]:
    rng = np.random.default_rng(seed)
    boots = rng.choice(values, size=(n, len(values)), replace=True).mean(axis=1)
    lo, hi = np.percentile(boots, [2.5, 97.5])
    return float(values.mean()), float(lo), float(hi)


def table_rows(results: dict[str, list[list[dict]]], trials: int, defaults: np.ndarray | None) -> list[str]:
    rows = []
    for key, runs in results.items():
        m, start = key.split("|")
        falls = np.array([sum(r["fell"] for r in run[:trials]) for run in runs], dtype=float)
        mean, lo, hi = bootstrap_mean(falls)
        first = [next((i for i, r in enumerate(run) if not r["fell"]), trials) for run in runs]
        walk = [f"{100 * np.mean([f < t for f in first]):.0f}%" for t in (1, 3, 5)]
        best = [bootstrap_median(np.array([min(r["cost"] for r in run[:t]) for run in runs])) for t in (10, 20)]
        cells = [f"**{mean:.2f}** ({lo:.2f}-{hi:.2f})", *walk, *(f"{v:.2f} ({a:.2f}-{b:.2f})" for v, a, b in best)]
        over = [r.get("over_limit", False) for run in runs for r in run]
        cells.append(f"{100 * np.mean(over):.0f}%" if m in WALK_METHODS else "")
        if defaults is not None and start == "warm":
            ratio = np.array([min(r["cost"] for r in run[:trials]) for run in runs]) / defaults[:len(runs)]
            cells.append(f"{np.median(ratio):.2f}")
        else:
            cells.append("")
        rows.append(f"| {LABELS[m]} | {start} | {len(runs)} | " + " | ".join(cells) + " |")
    return rows


def origin_rows(results: dict[str, list[list[dict]]], family: str, trials: int) -> list[str]:
    """The walk-limited methods' robot trials by what proposed them: how many, how many fell, and the P(walk) their
    cards offered (the preview folded in; for the best walker run again, that of the new controller it replaced)."""
    rows = []
    for key, runs in results.items():
        m, start = key.split("|")
        if m not in WALK_METHODS:
            continue
        for origin in (TrialOrigin.NEIGHBOURHOOD, TrialOrigin.BO, TrialOrigin.GRID, TrialOrigin.REPEAT):
            kept = [r for run in runs for r in run[:trials] if r["origin"] == origin
                    and ("p_walk" in r or "skipped_p_walk" in r)]
            if kept:
                offered = np.mean([r.get("skipped_p_walk", r.get("p_walk_preview", r.get("p_walk"))) for r in kept])
                rows.append(f"| {family} | {start} | {origin} | {len(kept)} | {sum(r['fell'] for r in kept)} | "
                            f"{100 * np.mean([not r['fell'] for r in kept]):.0f}% | {offered:.2f} |")
    return rows


def brier(p: np.ndarray, y: np.ndarray) -> float:
    return float(np.mean((p - y) ** 2))


def fitted_rate(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray) -> np.ndarray:
    """A one-feature logistic regression fitted on (a)'s trials (how a lab would turn a score into a
    probability), evaluated on the held-out ones."""
    from dogbo.proposers.walk_model import _sigmoid

    x = np.stack([np.ones(len(x_train)), x_train], axis=1)
    theta = np.zeros(2)
    for _ in range(50):
        p = _sigmoid(x @ theta)
        grad = x.T @ (y_train - p) - 1e-3 * theta
        hess = -(x.T * (p * (1 - p))) @ x - 1e-3 * np.eye(2)
        theta -= np.linalg.solve(hess, grad)
    return _sigmoid(theta[0] + theta[1] * x_test)


def calibration(all_results: dict[str, dict[str, list[list[dict]]]]) -> tuple[list[str], dict]:
    """Brier scores on the held-out robots' grid trials (every grid method's, cold and warm), and the
    reliability diagram's bins."""
    def trials_of(family: str) -> list[dict]:
        return [r for key, runs in all_results.get(family, {}).items() if key.split("|")[0] in GRID_METHODS
                for run in runs for r in run if "preview_fell" in r and r.get("phi") is not None]

    train, test = trials_of("a"), trials_of("unlike")
    if not train or not test:
        return [], {}
    y_tr = np.array([not r["fell"] for r in train], dtype=float)
    y = np.array([not r["fell"] for r in test], dtype=float)
    prev_tr = np.array([not r["preview_fell"] for r in train], dtype=float)
    prev = np.array([not r["preview_fell"] for r in test], dtype=float)
    phi_tr = np.array([r["phi"] for r in train])
    phi = np.array([r["phi"] for r in test])
    scores = {
        "walk model (before the preview)": np.array([r["p_walk"] for r in test]),
        "walk model with the preview folded in": np.array([r["p_walk_preview"] for r in test]),
        "the preview walked (its walk rate on (a)'s trials)": fitted_rate(prev_tr, y_tr, prev),
        "the grid's phi (logistic fit on (a)'s trials)": fitted_rate(phi_tr, y_tr, phi),
        "base rate of (a)'s trials": np.full(len(y), y_tr.mean()),
    }
    p_tr = np.array([r["p_walk"] for r in train])
    pp_tr = np.array([r["p_walk_preview"] for r in train])
    lines = [f"Held-out robots' grid trials: {len(test)} ({int(y.sum())} walked); (a)'s: {len(train)} "
             f"({int(y_tr.sum())} walked), on which the walk model's Brier score is {brier(p_tr, y_tr):.3f}, "
             f"{brier(pp_tr, y_tr):.3f} with the preview folded in (the preview's walk rate, fitted there: "
             f"{brier(fitted_rate(prev_tr, y_tr, prev_tr), y_tr):.3f}).", "",
             "| predictor of walking | Brier score (lower is better) |", "|---|---|"]
    lines += [f"| {name} | {brier(p, y):.3f} |" for name, p in scores.items()]
    bins = _bins(scores["walk model (before the preview)"], y)
    lines += ["", "Reliability (walk model before the preview, held-out robots):", "",
              "| predicted P(walk) | trials | mean predicted | walked |", "|---|---|---|---|"]
    lines += [f"| {lo:.1f}-{hi:.1f} | {n} | {mp:.2f} | {fy:.2f} |" for lo, hi, n, mp, fy in bins]
    return lines, {"bins": bins, "train_bins": _bins(p_tr, y_tr)}


def _bins(p: np.ndarray, y: np.ndarray) -> list[tuple]:
    edges = np.linspace(0, 1, 11)
    out = []
    for lo, hi in itertools.pairwise(edges):
        inside = (p >= lo) & ((p < hi) | (hi == 1.0))
        if inside.any():
            out.append((lo, hi, int(inside.sum()), float(p[inside].mean()), float(y[inside].mean())))
    return out


def plot_reliability(bins: list[tuple], train_bins: list[tuple]) -> None:
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot([0, 1], [0, 1], "k:", label="perfect calibration")
    ax.plot([b[3] for b in bins], [b[4] for b in bins], "o-", label="held-out robots")
    ax.plot([b[3] for b in train_bins], [b[4] for b in train_bins], "s--", alpha=0.7, label="(a)'s robots")
    for b in bins:
        ax.annotate(str(b[2]), (b[3], b[4]), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set_title("walk model (before the preview): trials per bin", fontsize=9)
    ax.set_xlabel("predicted P(walk)")
    ax.set_ylabel("share of trials that walked")
    ax.legend(fontsize=8)
    fig.tight_layout()
    FIGURE.parent.mkdir(exist_ok=True)
    fig.savefig(FIGURE, dpi=110)


def _prefix(done: list[int]) -> int:
    """How many robots 0, 1, 2, ... are all done."""
    n = 0
    while n in done:
        n += 1
    return n


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grid-9d", type=int, default=16384)
    parser.add_argument("--variants", type=int, default=8)
    parser.add_argument("--runs-a", type=int, default=50)
    parser.add_argument("--runs-unlike", type=int, default=20)
    parser.add_argument("--runs-ax", type=int, default=10, help="runs of each family for Ax (a minute of CPU each)")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--starts", default="cold,warm")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--no-report", action="store_true")
    parser.add_argument("--section", default="fewer-falls", help="the BENCHMARKS.md section it writes")
    parser.add_argument("--finished-only", action="store_true",
                        help="report only the robots already run (0..n-1 of each family), computing nothing")
    args = parser.parse_args()
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    starts = tuple(s.strip() for s in args.starts.split(",") if s.strip())
    table = build_grid(SPACE, args.grid_9d, GRID_SECONDS, args.workers, args.variants)
    path = RESULTS / f"grid_{SPACE}_{args.grid_9d}_{GRID_SECONDS:g}s_v{args.variants}.npz"
    if "variants" not in table:  # tables built before the column existed
        table["variants"] = np.full(len(table["phi"]), float(args.variants))
        np.savez(path, **table)
    runs = {"a": args.runs_a, "unlike": args.runs_unlike}
    # Interleaved (a0, u0, a1, u1, ...): a run cut short still has robots of both families.
    order = sorted(((r, f) for f in FAMILIES for r in range(runs[f])), key=lambda x: (x[0], x[1]))
    tasks = [(f, r, tuple(m for m in methods if m != "ax_c" or r < args.runs_ax)) for r, f in order]
    if args.finished_only:  # report the robots whose every trace is cached, compute nothing
        tasks = [(f, r, ms) for f, r, ms in tasks if all(
            (RESULTS / "fewer_falls" / f"{f}_{path.stem}" / f"{m}_{s}_{args.trials}_{r:03d}.json").exists()
            for m in ms for s in starts)]
        kept = {f: sorted(r for g, r, _ in tasks if g == f) for f in FAMILIES}
        tasks = [(f, r, ms) for f, r, ms in tasks if r < _prefix(kept[f])]
        runs = {f: _prefix(kept[f]) for f in FAMILIES}
    done: dict[tuple[str, int], dict[str, list[dict]]] = {}
    with tqdm(total=len(tasks), desc="robots", unit="robot") as bar, ProcessPoolExecutor(args.workers) as pool:
        futures = {pool.submit(run_task, f, r, str(path), args.trials, ms, starts): (f, r) for f, r, ms in tasks}
        for fut in as_completed(futures):
            done[futures[fut]] = fut.result()
            bar.update()
    all_results: dict[str, dict[str, list[list[dict]]]] = {}
    for f, r, ms in tasks:
        for m in ms:
            for s in starts:
                all_results.setdefault(f, {}).setdefault(f"{m}|{s}", []).append(done[(f, r)][f"{m}|{s}"])
    header = ("| method | start | robots | falls a study (mean, 95% CI) | walking by 1 | by 3 | by 5 | "
              "median best cost at 10 (95% CI) | at 20 (95% CI) | proposals over the limit | "
              "best at 20 / defaults (warm) |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|")
    body = [f"Command: `python benchmarks/fewer_falls.py --grid-9d {args.grid_9d} --variants {args.variants} "
            f"--runs-a {args.runs_a} --runs-unlike {args.runs_unlike} --runs-ax {args.runs_ax} --trials {args.trials} "
            f"--methods {args.methods} --starts {args.starts}"
            f"{'' if args.section == 'fewer-falls' else ' --section ' + args.section}` "
            f"({args.workers} worker processes)", ""]
    for f in FAMILIES:
        name = "(a)'s robots" if f == "a" else "the held-out family (unlike)"
        defaults = None
        if "warm" in starts:
            cache_name, make = FAMILIES[f]
            defaults = np.array([Objective(cache_name, r, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, make(r))(
                get_space(SPACE).defaults)["cost"] for r in range(runs[f])])
        body += [f"**{name}**", "", header, *table_rows(all_results.get(f, {}), args.trials, defaults), ""]
        if defaults is not None:
            med, lo, hi = bootstrap_median(defaults)
            walked = np.mean(defaults < 50)
            body += [f"The defaults on these robots: median cost {med:.2f} ({lo:.2f}-{hi:.2f}); they walk on "
                     f"{100 * walked:.0f}% of them.", ""]
    body += ["Robot trials by what proposed them (a neighbour of a known controller, the grid's BO or its start, the "
             "best walker run again: its P(walk) column is that of the new controller it replaced):", "",
             "| family | start | origin | trials | fell | walked | mean P(walk) offered |",
             "|---|---|---|---|---|---|---|"]
    for f in FAMILIES:
        body += origin_rows(all_results.get(f, {}), "(a)" if f == "a" else "held-out", args.trials)
    body.append("")
    lines, cal = calibration(all_results)
    body += lines
    if cal.get("bins") and args.section == "fewer-falls" and not args.no_report:  # the figure is the full run's
        plot_reliability(cal["bins"], cal["train_bins"])
        body += ["", "![reliability diagram](benchmarks/figures/walk_model_reliability.png)", ""]
    text = "\n".join(body)
    if not args.no_report:
        write_section(args.section, text)
    print(text)


if __name__ == "__main__":
    main()
