"""How the ``vnmc50`` search box's centre (``vnmc_controller.CENTRE``) was found on this simulator.

    python benchmarks/vnmc_centre.py [--generations 60] [--workers 2] [--box-points 200]

The authors' multipliers (all 1) do not carry over to another simulator (``../shared/reference/vnmc.md``).
The paper's centre walked 3-4 steps before falling, and 4% of random points in the box [0.75, 1.25]
around it walked. So, in two stages:

1. **A walker.** CMA-ES over the log of the 50 multipliers (from all 1, step 0.3 in log units: a factor
   of about 1.35) on the nominal model's 7 s run at 0.5 m/s after the start-up, minimizing the cost of
   eq. 2 (a fall costs 100 minus its distance). Cached in ``benchmarks/results/vnmc_walker.json``.
2. **The centre** on the line through all 1 and that walker: centre(lam) = walker^lam (a geometric
   path; lam < 0 leads away from the walker). For each lam the script reports how many steps the centre
   takes and what share of random points in its box walk 7 s; of the centres that fall, the one whose box
   holds closest to 4% walkers is printed as the ``CENTRE`` to paste.
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cma
import numpy as np
from dogbo_sim.contract import JobSpec, result_of
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.simulation import Simulator
from dogbo_sim.variants import ModelVariant
from dogbo_sim.vnmc_parameters import PARAMETERS, VnmcGains
from tqdm import tqdm

RESULTS = Path(__file__).parent / "results"
SPEC = JobSpec(space="vnmc50", params=[1.0] * len(PARAMETERS), profile="0.5", seconds=7.0)
_SIM: Simulator | None = None


def run(multipliers: list[float]) -> tuple[float, bool, int]:
    """(cost, fell, steps) of the VNMC with these multipliers of the authors' scales (centre all 1)."""
    global _SIM
    if _SIM is None:
        _SIM = Simulator()
    gains = VnmcGains.from_multipliers([1.0] * len(PARAMETERS), centre=multipliers)
    log = _SIM.run(SPEC.gains(), SpeedProfile.parse(SPEC.profile), SPEC.seconds, ModelVariant(), vnmc=gains)
    r = result_of(SPEC, log)
    return r.costs.simulation, r.record.fell, len(r.record.steps)


def find_walker(generations: int, workers: int, seed: int) -> list[float]:
    path = RESULTS / "vnmc_walker.json"
    if path.exists():
        return json.loads(path.read_text())["multipliers"]
    es = cma.CMAEvolutionStrategy(np.zeros(len(PARAMETERS)), 0.3, {"seed": seed, "verbose": -9,
                                                                     "bounds": [np.log(0.2), np.log(5.0)]})
    best: tuple[float, list[float]] = (np.inf, [1.0] * len(PARAMETERS))
    with ProcessPoolExecutor(workers) as pool, tqdm(total=generations, desc="CMA-ES", unit="gen") as bar:
        for _ in range(generations):
            xs = es.ask()
            results = list(pool.map(run, [list(np.exp(x)) for x in xs]))
            es.tell(xs, [c for c, _, _ in results])
            k = int(np.argmin([c for c, _, _ in results]))
            if results[k][0] < best[0]:
                best = (results[k][0], [float(v) for v in np.exp(xs[k])])
            bar.set_postfix(best=f"{best[0]:.2f}", walkers=sum(not f for _, f, _ in results))
            bar.update()
    RESULTS.mkdir(exist_ok=True)
    path.write_text(json.dumps({"cost": best[0], "multipliers": best[1], "generations": generations, "seed": seed}))
    return best[1]


def box_share(centre: np.ndarray, points: int, workers: int, seed: int) -> tuple[float, int, bool]:
    """Share of uniform random points of the box [0.75, 1.25] x centre that walk 7 s; the centre's steps
    and whether it fell."""
    rng = np.random.default_rng(seed)
    ps = [list(centre * rng.uniform(0.75, 1.25, len(centre))) for _ in range(points)]
    with ProcessPoolExecutor(workers) as pool:
        results = list(pool.map(run, [list(centre), *ps]))
    return float(np.mean([not f for _, f, _ in results[1:]])), results[0][2], results[0][1]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--box-points", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--lams", default="-0.3,-0.2,-0.1,0,0.1,0.2,0.3")
    args = parser.parse_args()
    walker = np.asarray(find_walker(args.generations, args.workers, args.seed))
    cost, fell, steps = run(list(walker))
    print(f"walker: cost {cost:.2f}, fell {fell}, {steps} steps")
    candidates = []
    for lam in (float(v) for v in args.lams.split(",")):
        centre = walker**lam
        share, centre_steps, centre_fell = box_share(centre, args.box_points, args.workers, args.seed)
        print(f"lam {lam:+.1f}: the centre {'falls after' if centre_fell else 'walks'} {centre_steps} steps; "
              f"{share:.1%} of {args.box_points} random points in its box walk 7 s", flush=True)
        if centre_fell:
            candidates.append((abs(share - 0.04), lam, centre))
    if candidates:
        _, lam, centre = min(candidates, key=lambda c: c[0])
        print(f"chosen: lam {lam:+.1f}\nCENTRE = (" + ", ".join(f"{v:.4g}" for v in centre) + ")")


if __name__ == "__main__":
    main()
