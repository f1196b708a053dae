"""How far a robot trial's outcome carries: the walk model's nearby-trial length scale (``walk_model`` step 3), fitted
by leave-one-out on the stand-in robots' own trials.

    python benchmarks/walk_lengthscale.py [--runs-a 50] [--runs-unlike 20]

Reads the robot evaluations that benchmarks/fewer_falls.py cached (``results/exp_a``, ``results/exp_u``: every
controller any study ran on each robot, and whether it walked). For each robot and each length scale l, every
trial is predicted from the robot's other trials as step 3 does, P = (a0 p + sum w y) / (a0 + sum w) with w =
exp(-d^2 / 2 l^2), d in the 9-D box scaled to [0, 1], a0 = ``PRIOR_STRENGTH`` and p the robot's walk rate over its
other trials (standing in for the table's estimate, which is the same for every l). The score is the mean log
likelihood and the Brier score of those predictions: l is chosen on (a)'s robots; the held-out family is shown, not
used.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from _report import write_section
from bo_experiments import RESULTS
from dogbo.proposers.walk_model import LENGTHSCALE_PER_SQRT_DIM, PRIOR_STRENGTH
from dogbo_sim.spaces import get_space

SPACE = "raibert9d"
SCALES = (0.01, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5)
FAMILIES = {"a": "exp_a", "unlike": "exp_u"}
NEAR_BEST = 0.002  # nats a trial: scales this close to the best are not told apart by these few thousand trials


def robot_trials(folder: str, run: int) -> tuple[np.ndarray, np.ndarray]:
    """One robot's evaluated controllers (normalized) and whether each walked."""
    space = get_space(SPACE)
    lower, upper = np.asarray(space.lower), np.asarray(space.upper)
    rows = [json.loads(line) for line in (RESULTS / folder / f"run_{run:03d}.jsonl").read_text().splitlines() if line]
    x = np.array([[float(v) for v in r["key"].split(",")] for r in rows])
    return (x - lower) / (upper - lower), np.array([0.0 if r["fell"] else 1.0 for r in rows])


def leave_one_out(x: np.ndarray, y: np.ndarray, scale: float) -> np.ndarray:
    """Every trial's P(walk) from the robot's other trials, as the walk model's step 3 weighs them."""
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    w = np.exp(-d2 / (2 * scale**2))
    np.fill_diagonal(w, 0.0)
    others = (y.sum() - y) / max(len(y) - 1, 1)
    return np.clip((PRIOR_STRENGTH * others + w @ y) / (PRIOR_STRENGTH + w.sum(1)), 1e-3, 1 - 1e-3)


def scores(robots: list[tuple[np.ndarray, np.ndarray]], scale: float) -> tuple[float, float]:
    ll, brier, n = 0.0, 0.0, 0
    for x, y in robots:
        p = leave_one_out(x, y, scale)
        ll += float(np.sum(y * np.log(p) + (1 - y) * np.log(1 - p)))
        brier += float(np.sum((p - y) ** 2))
        n += len(y)
    return ll / n, brier / n


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs-a", type=int, default=50)
    parser.add_argument("--runs-unlike", type=int, default=20)
    args = parser.parse_args()
    runs = {"a": args.runs_a, "unlike": args.runs_unlike}
    robots = {f: [robot_trials(folder, r) for r in range(runs[f])] for f, folder in FAMILIES.items()}
    dim = len(get_space(SPACE).parameters)
    table = {f: [scores(robots[f], s) for s in SCALES] for f in FAMILIES}
    best = SCALES[int(np.argmax([ll for ll, _ in table["a"]]))]
    body = [f"Command: `python benchmarks/walk_lengthscale.py --runs-a {args.runs_a} --runs-unlike {args.runs_unlike}` "
            f"({sum(len(y) for _, y in robots['a'])} trials on (a)'s {args.runs_a} robots, "
            f"{sum(len(y) for _, y in robots['unlike'])} on the held-out family's {args.runs_unlike}; walk rates "
            f"{np.mean(np.concatenate([y for _, y in robots['a']])):.2f} and "
            f"{np.mean(np.concatenate([y for _, y in robots['unlike']])):.2f})", "",
            "| length scale l (9-D box scaled to [0, 1]) | (a): mean log likelihood | (a): Brier | held-out: mean log "
            "likelihood | held-out: Brier |", "|---|---|---|---|---|"]
    for i, s in enumerate(SCALES):
        (lla, ba), (llu, bu) = table["a"][i], table["unlike"][i]
        mark = " (the walk model's)" if abs(s - LENGTHSCALE_PER_SQRT_DIM * np.sqrt(dim)) < 1e-9 else ""
        body.append(f"| {s:g}{mark} | {lla:.4f} | {ba:.4f} | {llu:.4f} | {bu:.4f} |")
    top = max(ll for ll, _ in table["a"])
    near = [f"{s:g}" for s, (ll, _) in zip(SCALES, table["a"], strict=True) if ll >= top - NEAR_BEST]
    body += ["", f"Best on (a): l = {best:g} (LENGTHSCALE_PER_SQRT_DIM = {best / np.sqrt(dim):.4f} at {dim}-D); within "
             f"{NEAR_BEST} of its mean log likelihood: l = {', '.join(near)}."]
    text = "\n".join(body)
    write_section("walk-lengthscale", text)
    print(text)


if __name__ == "__main__":
    main()
