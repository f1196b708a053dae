"""The walking landscape, like the paper's Fig. 4: Sobol points of the 5-D and 9-D spaces, the fraction
that walks, the phi histogram, and phi against cost.

    python benchmarks/landscape.py [--n 1000]

5-D: 5 s at a constant 0.5 m/s (paper, simulation: 27.6% walk; goal 10-45%).
9-D: the paper's 5-D profile 0.4x15,1.0x15,0.2x15,0x5 with a 30 s limit (paper: 8%; goal 2-20%).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from _report import write_section
from dogbo_sim.landscape import evaluate_parallel, sobol_points, specs_for, summarize
from tqdm import tqdm

FIGURE = Path(__file__).resolve().parent / "figures" / "landscape_phi_vs_cost.png"
CASES = (
    ("raibert5d", "0.5", 5.0, "5 s at 0.5 m/s", (0.10, 0.45), 0.276),
    ("raibert9d", "paper5d", 30.0, "5-D profile (50 steps, 30 s limit)", (0.02, 0.20), 0.08),
)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    workers = os.cpu_count() or 1
    rows = []
    fig, axes = plt.subplots(1, len(CASES), figsize=(11, 4.2))
    for ax, (space, profile, seconds, label, goal, paper) in zip(axes, CASES, strict=True):
        points = sobol_points(space, args.n, args.seed)
        with tqdm(total=args.n, desc=space, unit="pt") as bar:
            results = evaluate_parallel(specs_for(points, space, profile, seconds), workers, on_result=bar.update)
        s = summarize(results)
        walk = ~s.fell
        phi_fall = s.phi[s.fell]
        phi_walk = s.phi[walk]
        rows.append(
            f"| {space} | {label} | {args.n} | **{100 * s.walk_fraction:.1f}%** "
            f"| {100 * goal[0]:.0f}-{100 * goal[1]:.0f}% "
            f"| {100 * paper:.1f}% | {np.median(phi_fall) if len(phi_fall) else float('nan'):.1f} "
            f"| {np.median(phi_walk) if len(phi_walk) else float('nan'):.1f} |"
        )
        ax.scatter(s.phi[s.fell], s.cost[s.fell], s=6, c="tab:red", alpha=0.5, label="fell")
        ax.scatter(s.phi[walk], s.cost[walk], s=6, c="tab:blue", alpha=0.5, label="walked")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xlabel("DoG score phi")
        ax.set_ylabel("cost (eq. 2)")
        ax.set_title(f"{space}: {label}")
        ax.legend(loc="upper right")
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    body = (
        "## Walking landscape (paper Fig. 4)\n\n"
        f"Command: `python benchmarks/landscape.py --n {args.n}` (Sobol seed {args.seed}, nominal model, "
        f"{workers} worker processes)\n\n"
        "| space | run | points | walked | goal | paper | median phi, fell | median phi, walked |\n"
        "|---|---|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n"
        f"![phi against cost](benchmarks/figures/{FIGURE.name})\n"
    )
    write_section("landscape", body)
    print(body)


if __name__ == "__main__":
    main()
