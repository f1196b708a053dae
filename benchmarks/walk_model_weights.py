"""Which simulated models a robot is like: a preview's runs weighed by how often each simulated model (the nominal
one, the table's variants) agreed with the robot's earlier trials, scored by how well that predicts the stand-in
robots' own trials. Measured for issue 22 and not kept in the walk model (BENCHMARKS.md, "walk-model-weights").

    python benchmarks/walk_model_weights.py [--runs-a 50] [--runs-unlike 20]

Reads the evaluations that benchmarks/fewer_falls.py cached: every controller any study ran on each robot and
whether it walked (``results/exp_a``, ``results/exp_u``), and the robust preview of each controller on the nominal
model and the table's 8 variants (``results/exp_nominal``, ``results/exp_rp0``-``7``). Each robot trial is
predicted, in the order the robot ran them, from the preview's runs weighted by ``model_weights`` over the
robot's previous 19 trials (a 20-trial study), as q = (n sum_k w_k r_k + 1/2) / (n + 1); eps = 1/2 weighs
every model alike (the plain share of walking runs, as the walk model counts them). q is mapped to P(walk) by
a logistic fit on (a)'s trials, for every eps alike. The score is the mean log likelihood and the Brier score:
eps is chosen on (a); the held-out family is shown, not used.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from _report import write_section
from bo_experiments import RESULTS
from dogbo.proposers.walk_model import calibrate

DISAGREEMENTS = (0.5, 0.475, 0.45, 0.4, 0.3, 0.2, 0.1)
FAMILIES = {"a": "exp_a", "unlike": "exp_u"}
STUDY = 20  # trials a study: each is predicted from the 19 before it
VARIANTS = 8
NEAR_BEST = 0.002  # nats a trial, as benchmarks/walk_lengthscale.py


def model_weights(runs: np.ndarray, walked: np.ndarray, eps: float) -> np.ndarray:
    """Each simulated model's weight: ``runs`` (trials, models) whether each model's run of the trial's preview
    walked, ``walked`` (trials,) whether the robot walked; w_k is proportional to prod_t P(y_t | k), P(walk | k) =
    1 - eps where model k's run walked, eps where it fell."""
    walk_given_model = np.where(np.asarray(runs, dtype=bool), 1.0 - eps, eps)
    y = np.asarray(walked, dtype=float)[:, None]
    log_w = np.log(y * walk_given_model + (1.0 - y) * (1.0 - walk_given_model)).sum(0)
    w = np.exp(log_w - log_w.max())
    return w / w.sum()


def _outcomes(folder: str, run: int = 0) -> list[tuple[str, bool]]:
    lines = (RESULTS / folder / f"run_{run:03d}.jsonl").read_text().splitlines()
    return [(r["key"], not r["fell"]) for r in map(json.loads, filter(None, lines))]


def robot_trials(folder: str, run: int, previews: list[dict[str, bool]]) -> tuple[np.ndarray, np.ndarray]:
    """One robot's trials that have a whole robust preview: (trials, 1 + K) runs walked, and whether each walked."""
    kept = [(key, walked) for key, walked in _outcomes(folder, run) if all(key in p for p in previews)]
    runs = np.array([[p[key] for p in previews] for key, _ in kept], dtype=float).reshape(len(kept), len(previews))
    return runs, np.array([float(w) for _, w in kept])


def weighted_shares(runs: np.ndarray, walked: np.ndarray, eps: float) -> np.ndarray:
    n = runs.shape[1]
    q = np.empty(len(walked))
    for t in range(len(walked)):
        before = slice(max(0, t - (STUDY - 1)), t)
        w = model_weights(runs[before], walked[before], eps)
        q[t] = (n * float(w @ runs[t]) + 0.5) / (n + 1)
    return q


def scores(q: np.ndarray, y: np.ndarray, theta: np.ndarray) -> tuple[float, float]:
    z = np.log(np.clip(q, 1e-6, 1 - 1e-6) / np.clip(1 - q, 1e-6, 1))
    p = np.clip(1.0 / (1.0 + np.exp(-(theta[0] + theta[1] * z))), 1e-3, 1 - 1e-3)
    return float(np.mean(y * np.log(p) + (1 - y) * np.log(1 - p))), float(np.mean((p - y) ** 2))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs-a", type=int, default=50)
    parser.add_argument("--runs-unlike", type=int, default=20)
    args = parser.parse_args()
    previews = [dict(_outcomes("exp_nominal"))] + [dict(_outcomes(f"exp_rp{k}")) for k in range(VARIANTS)]
    runs = {"a": args.runs_a, "unlike": args.runs_unlike}
    robots = {f: [robot_trials(folder, r, previews) for r in range(runs[f])] for f, folder in FAMILIES.items()}
    y = {f: np.concatenate([w for _, w in robots[f]]) for f in FAMILIES}
    table = {}
    for eps in DISAGREEMENTS:
        q = {f: np.concatenate([weighted_shares(x, w, eps) for x, w in robots[f] if len(w)]) for f in FAMILIES}
        # A loose prior: the logistic fit is the data's (the walk model's own calibration is per robot).
        theta = calibrate(q["a"], y["a"], std=np.array([10.0, 10.0]))
        table[eps] = {f: scores(q[f], y[f], theta) for f in FAMILIES}
    top = max(table[e]["a"][0] for e in DISAGREEMENTS)
    body = [f"Command: `python benchmarks/walk_model_weights.py --runs-a {args.runs_a} --runs-unlike "
            f"{args.runs_unlike}` ({len(y['a'])} trials with a whole robust preview on (a)'s {args.runs_a} robots, "
            f"{len(y['unlike'])} on the held-out family's {args.runs_unlike}; walk rates {y['a'].mean():.2f} and "
            f"{y['unlike'].mean():.2f})", "",
            "| eps (a model's chance to disagree with the robot) | (a): mean log likelihood | (a): Brier | held-out: "
            "mean log likelihood | held-out: Brier |", "|---|---|---|---|---|"]
    for eps in DISAGREEMENTS:
        (lla, ba), (llu, bu) = table[eps]["a"], table[eps]["unlike"]
        mark = " (every model alike: the plain share)" if eps == 0.5 else ""
        near = " (within 0.002 of the best)" if lla >= top - NEAR_BEST else ""
        body.append(f"| {eps:g}{mark} | {lla:.4f}{near} | {ba:.4f} | {llu:.4f} | {bu:.4f} |")
    text = "\n".join(body)
    write_section("walk-model-weights", text)
    print(text)


if __name__ == "__main__":
    main()
