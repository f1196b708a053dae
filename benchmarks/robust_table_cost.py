"""What a robust DoG table costs: CPU a point of the 9-D table with and without K model variants per nominal
walker (``run_grid_chunk(..., variants=K)``), and what that makes of a 100,000-point build on the service's
2 local workers.

    python benchmarks/robust_table_cost.py [--points 512] [--variants 8] [--repeats 2]

Each measurement runs in a fresh process (CPU time of that process), nominal and robust interleaved.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _report import write_section
from dogbo_sim.grid_chunk import run_grid_chunk
from dogbo_sim.landscape import sobol_points


def cpu_of(points: int, variants: int) -> tuple[float, int, float]:
    pts = sobol_points("raibert9d", points, 0)
    t0 = time.process_time()
    table = run_grid_chunk("raibert9d", pts, "0.5", 5.0, variants=variants)
    cpu = time.process_time() - t0
    share = float(np.mean(table["variants_walked"][table["fell"] == 0] == variants)) if variants else float("nan")
    return cpu, int((table["fell"] == 0).sum()), share


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--points", type=int, default=512)
    parser.add_argument("--variants", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    runs: dict[int, list[float]] = {0: [], args.variants: []}
    walkers = share = 0.0
    for _ in range(args.repeats):
        for k in (0, args.variants):
            with ProcessPoolExecutor(1) as pool:
                cpu, walkers, s = pool.submit(cpu_of, args.points, k).result()
            runs[k].append(cpu)
            if k:
                share = s
    nominal, robust = (float(np.median(runs[k])) * 1000 / args.points for k in (0, args.variants))
    body = [
        f"Command: `python benchmarks/robust_table_cost.py --points {args.points} --variants {args.variants} "
        f"--repeats {args.repeats}` (the first {args.points} Sobol points of the 9-D table, 5 s at 0.5 m/s; "
        "CPU time of a fresh process, medians)", "",
        "| table | CPU a point | a 100,000-point build on 2 workers |", "|---|---|---|",
        f"| nominal model only (`variants: 0`) | {nominal:.1f} ms | {nominal * 1e5 / 2 / 60000:.0f} min |",
        f"| robust, {args.variants} variants per nominal walker (the default) | {robust:.1f} ms "
        f"| {robust * 1e5 / 2 / 60000:.0f} min |", "",
        f"Robust / nominal: **{robust / nominal:.2f}x**. {walkers} of the {args.points} points walk on the nominal "
        f"model ({100 * walkers / args.points:.0f}%); of those, {100 * share:.0f}% walk on all {args.variants} "
        "variants too.",
    ]
    text = "\n".join(body)
    write_section("robust-table-cost", text)
    print(text)


if __name__ == "__main__":
    main()
