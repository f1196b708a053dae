"""Grid throughput: CPU a 9-D grid point costs, how a build scales to two workers, and a whole paper-size grid.

    python benchmarks/grid_throughput.py [--points 512] [--scaling 2000] [--full 100000] [--baseline REV]

The paper's 9-D table: Sobol points of ``raibert9d`` (seed 0), each simulated 5 s at 0.5 m/s on the nominal
model, as the service builds it.

- **CPU a point**: ``run_grid_chunk`` over the first ``--points`` points, in chunks of the service's default
  size, CPU time of the simulating thread, in a fresh process; with ``--baseline REV`` the same on a checkout
  of an earlier commit, interleaved repeat by repeat.
- **Scaling**: a real ``dogbo serve`` (local Dask workers, SQLite) builds a ``--scaling``-point grid with one
  worker and then with two; wall time from ``POST /grids`` to ``complete``. Efficiency is
  (time with 1) / (2 x time with 2).
- **The full grid**: ``--full`` points with two workers, wall time the same way (skipped with ``--full 0``).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from _report import write_section
from _trees import ROOT, checkout, run_probe
from dogbo.testing import start_server
from tqdm import tqdm

SECONDS = 5.0
CHUNK = 50  # the service's default (Settings.chunk_size)

PROBE = r"""
import json, time
from dogbo_sim.grid_chunk import run_grid_chunk
from dogbo_sim.landscape import sobol_points
points = sobol_points("raibert9d", %(n)d, 0)
run_grid_chunk("raibert9d", points[:4], "0.5", %(seconds)r)  # warm: imports, the URDF file
t0 = time.thread_time()
walked = 0
for i in range(0, len(points), %(chunk)d):
    walked += int((run_grid_chunk("raibert9d", points[i:i + %(chunk)d], "0.5", %(seconds)r)["fell"] == 0).sum())
print(json.dumps({"cpu": time.thread_time() - t0, "walked": walked}))
"""


def probe(tree: Path, n: int) -> dict[str, float]:
    return run_probe(tree, PROBE % {"n": n, "seconds": SECONDS, "chunk": CHUNK})


def build_wall_time(size: int, workers: int, label: str) -> float:
    """Seconds from POST /grids to a complete grid on a fresh server with ``workers`` local workers."""
    with tempfile.TemporaryDirectory() as tmp:
        server = start_server(Path(tmp) / "data", workers=workers, chunk_size=CHUNK, timeout=180)
        try:
            client = server.client()
            t0 = time.monotonic()
            grid = client.create_grid({"space": "raibert9d", "size": size, "seconds": SECONDS, "profile": "0.5"})
            with tqdm(total=size, desc=label, unit="pt") as bar:
                while grid.status == "building":
                    time.sleep(2.0)
                    grid = client.grid(grid.id)
                    bar.update(grid.progress.points_done - bar.n)
            elapsed = time.monotonic() - t0
            if grid.status != "complete":
                raise SystemExit(f"the {size}-point grid ended {grid.status}: {grid.failures}")
            return elapsed
        finally:
            server.stop()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--points", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", help="an earlier commit to measure the CPU a point beside, interleaved")
    parser.add_argument("--scaling", type=int, default=2000, help="grid size of the 1- and 2-worker builds (0: skip)")
    parser.add_argument("--full", type=int, default=100_000, help="grid size of the full build (0: skip)")
    args = parser.parse_args()

    trees = {"this tree": ROOT}
    if args.baseline:
        trees[f"`{args.baseline}`"] = checkout(args.baseline)
    cpu: dict[str, list[float]] = {name: [] for name in trees}
    walked = 0
    for _ in tqdm(range(args.repeats), desc="CPU a point"):
        for name, tree in trees.items():
            r = probe(tree, args.points)
            cpu[name].append(r["cpu"] / args.points)
            walked = int(r["walked"])
    rows = [f"| {name} | **{1e3 * statistics.median(v):.1f} ms** | {1e3 * min(v):.1f}-{1e3 * max(v):.1f} ms |"
            for name, v in cpu.items()]
    mine = statistics.median(cpu["this tree"])
    speedup = ""
    if args.baseline:
        base = statistics.median(cpu[f"`{args.baseline}`"])
        speedup = f"\n\nCPU a point down **{base / mine:.2f}x** against `{args.baseline}` (goal >= 1.5x)."

    print("\n".join(rows) + speedup, file=sys.stderr)
    scaling_rows = ""
    if args.scaling:
        one = build_wall_time(args.scaling, 1, "1 worker")
        two = build_wall_time(args.scaling, 2, "2 workers")
        scaling_rows = (f"| {args.scaling:,} points, 1 worker | {one:.0f} s ({args.scaling / one:.1f} points/s) |\n"
                        f"| {args.scaling:,} points, 2 workers | {two:.0f} s ({args.scaling / two:.1f} points/s); "
                        f"scaling efficiency **{one / (2 * two):.0%}** |\n")
    full_row = ""
    if args.full:
        full = build_wall_time(args.full, 2, "full grid")
        full_row = (f"| {args.full:,} points, 2 workers | **{full / 60:.1f} min** "
                    f"({args.full / full:.0f} points/s; goal <= 45 min) |\n")
    cmd = (f"python benchmarks/grid_throughput.py --points {args.points} --repeats {args.repeats} "
           f"--scaling {args.scaling} --full {args.full}" + (f" --baseline {args.baseline}" if args.baseline else ""))
    body = f"""## Grid throughput

Command: `{cmd}` ({platform.machine()}, 2 cores)

The paper's 9-D table: `raibert9d` Sobol points (seed 0), 5 s at 0.5 m/s on the nominal model, chunks of
{CHUNK} points (the service's default). {walked} of the first {args.points} points walk.

CPU a point (`run_grid_chunk` over the first {args.points} points; CPU time of the simulating thread, a fresh
process each repeat, medians of {args.repeats} interleaved repeats):

| simulator | CPU a point | range |
|---|---|---|
{chr(10).join(rows)}{speedup}

Builds through the service (`dogbo serve`, local Dask workers, SQLite; wall time from `POST /grids` to
`complete`):

| build | wall time |
|---|---|
{scaling_rows}{full_row}"""
    write_section("grid-throughput", body)
    print(body)


if __name__ == "__main__":
    main()
