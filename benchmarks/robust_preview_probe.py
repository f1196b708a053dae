"""What a robust preview would know: the trial's own run (30 s speed-up-down) on the nominal model and on the
robust table's K variants, for grid walkers the table cannot tell apart (every variant walked its 5 s window),
against what stand-in robots of both families do with them.

    python benchmarks/robust_preview_probe.py [--points 120] [--robots 5] [--workers 2]

Today the walk model knows, before a robot trial, the table (the 5 s window at 0.5 m/s on the model and its
variants) and the preview (the trial's own run on the nominal model only). Among the grid walkers proposals are
drawn from, the table's share is saturated: it says nothing. This measures whether the trial's own run on the
variants separates them: the AUC of each feature for "the robot walked" (over every robot trial of the sampled
points, robots of (a) and of the held-out family), and the robots' walk rate by the share of the K + 1 runs that
walked. Evaluations are cached under benchmarks/results/ (exp_<family>, exp_rp<k>).
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _report import write_section
from bo_experiments import Objective, build_grid
from dogbo_sim.variants import ModelVariant, uncertain_variants
from fewer_falls import FAMILIES, GRID_SECONDS, PROFILE, SECONDS, SPACE
from tqdm import tqdm

VARIANTS = 8  # the robust table's K, and its variants (uncertain_variants(K, 0), as bo_experiments.build_grid)
BINS = ((0.0, 0.3), (0.3, 0.5), (0.5, 0.7), (0.7, 1.01))


def evaluate(point: list[float], robots: int) -> dict:
    """The point's runs: nominal and each variant on the trial's profile, and each robot of both families."""
    models = [Objective("nominal", 0, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, ModelVariant())]
    models += [Objective(f"rp{k}", 0, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, v)
               for k, v in enumerate(uncertain_variants(VARIANTS, 0))]
    runs = [not m(point)["fell"] for m in models]
    walked = {}
    for family, (cache, make) in FAMILIES.items():
        walked[family] = [not Objective(cache, r, SPACE, PROFILE, SECONDS, GRID_SECONDS, None, make(r))(point)["fell"]
                          for r in range(robots)]
    return {"nominal": runs[0], "share": float(np.mean(runs)), "robots": walked}


def auc(score: np.ndarray, walked: np.ndarray) -> float:
    pos, neg = score[walked], score[~walked]
    if not len(pos) or not len(neg):
        return float("nan")
    return float((pos[:, None] > neg[None, :]).mean() + 0.5 * (pos[:, None] == neg[None, :]).mean())


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--grid-9d", type=int, default=16384)
    parser.add_argument("--points", type=int, default=120)
    parser.add_argument("--robots", type=int, default=5)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    table = build_grid(SPACE, args.grid_9d, GRID_SECONDS, args.workers, VARIANTS)
    saturated = np.flatnonzero((table["fell"] == 0) & (table["variants_walked"] >= VARIANTS))
    rows = np.sort(np.random.default_rng(22).choice(saturated, size=min(args.points, len(saturated)), replace=False))
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(tqdm(pool.map(evaluate, [[float(v) for v in table["points"][i]] for i in rows],
                                     [args.robots] * len(rows)), total=len(rows), desc="points"))
    lines = [f"Command: `python benchmarks/robust_preview_probe.py --points {args.points} --robots {args.robots}` "
             f"({len(rows)} of the {len(saturated):,} grid walkers whose {VARIANTS} variants all walked the table's "
             f"5 s window, drawn with seed 22 from the {args.grid_9d:,}-point robust 9-D table; each run on the "
             f"trial's own {SECONDS:g} s {PROFILE} profile on the nominal model and on the table's {VARIANTS} "
             f"variants, and on robots 0-{args.robots - 1} of each family)", "",
             "| robots | robot trials | walked | AUC: share of the 9 runs on the trial's profile "
             "| AUC: nominal preview walked | AUC: table phi_low | AUC: table phi |", "|---|---|---|---|---|---|---|"]
    share = np.array([r["share"] for r in results])
    nominal = np.array([float(r["nominal"]) for r in results])
    bins_rows = []
    for family, label in (("a", "(a)"), ("unlike", "held-out")):
        walked = np.array([r["robots"][family] for r in results])  # (points, robots)
        y = walked.ravel()
        features = (share, nominal, table["phi_low"][rows], table["phi"][rows])
        per_trial = [np.repeat(v, walked.shape[1]) for v in features]
        lines.append(f"| {label} | {y.size} | {y.mean():.0%} | " + " | ".join(f"{auc(v, y):.3f}" for v in per_trial)
                     + " |")
        for lo, hi in BINS:
            m = (share >= lo) & (share < hi)
            bins_rows.append(f"| {label} | {lo:.1f}-{min(hi, 1.0):.1f} | {int(m.sum())} | "
                             + (f"{walked[m].mean():.0%}" if m.any() else "-") + " |")
    lines += ["", "The robots' walk rate by the share of the 9 runs (the model and its variants, on the trial's "
              "profile) that walked:", "", "| robots | share | points | robot trials walked |", "|---|---|---|---|",
              *bins_rows]
    edges = (0.0, 0.3, 0.5, 0.7, 0.9, 1.01)
    hist = np.histogram(share, bins=edges)[0]
    spans = ", ".join(f"{a:.1f}-{min(b, 1.0):.1f}: {n}" for a, b, n in zip(edges[:-1], edges[1:], hist, strict=True))
    lines += ["", f"Shares of the sampled points: {spans}."]
    text = "\n".join(lines)
    print(text)
    write_section("robust-preview-probe", text)


if __name__ == "__main__":
    main()
