"""What simulated gaits do, against the bounds and floors of ``dogbo.trials.plausibility``.

    python benchmarks/plausibility_floors.py [--n 256] [--workers 2] [--cma 250]

Simulates ``--n`` scrambled-Sobol controllers of each of the 5-D and 9-D spaces (6 s; half on the nominal robot,
half on a perturbed one) on a 0.4 m/s and a 1.0 m/s profile, a third of them on slow profiles (stepping in place,
0.1 and 0.2 m/s, backwards), the defaults on the paper's profiles, and (``--cma``) CMA-ES from the 9-D defaults on
0.4 m/s for 10 and 30 steps; then prints, for each quantity a rule bounds or a flag floors, what the runs reached
and the constant. The comment on each constant quotes these figures (1,722 runs and 500 of CMA-ES: 15 minutes on
2 busy cores).
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from dogbo.trials import plausibility
from dogbo.trials.robot_logs import parse_robot_log, write_robot_log
from dogbo_sim.contract import JobSpec, evaluate, score_log
from dogbo_sim.landscape import sobol_points
from dogbo_sim.neighbourhood import NeighbourhoodJob, search
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant

Job = tuple[str, list[float] | str, str, float, int | None]


def measure(job: Job) -> dict[str, float | bool | str]:
    space, params, profile, seconds, seed = job
    variant = ModelVariant.perturbed(seed=seed) if seed is not None else ModelVariant()
    spec = JobSpec(space=space, params=params, profile=profile, seconds=seconds, keep_log=True, variant=variant)
    run = evaluate(spec)
    log = parse_robot_log(write_robot_log(run.log))  # as a runner uploads it: 5 decimals
    record, _, _ = score_log(log, spec, fell=run.record.fell)
    t, x = np.asarray(log.t), np.asarray(log.com_x)
    out: dict[str, float | bool | str] = {
        "profile": profile, "fell": record.fell, "speed_1ms": float(np.max(np.abs(np.diff(x) / np.diff(t)))),
        "x_fall": float(record.x_fall or 0.0), "distance": float(record.distance),
        "target": max(abs(speed) for speed, _ in SpeedProfile.parse(profile).segments),
        "com_z_std": float(np.std(log.com_z)), "pitch_std": float(np.std(log.pitch)),
        "flags": ",".join(f["rule"] for f in plausibility.log_flags(log, record, profile, seconds)),
    }
    if not record.fell and len(record.steps) >= 3:
        speeds = np.array([s.speed for s in record.steps])
        targets = np.array([s.target_speed for s in record.steps])
        out.update(rms=float(np.sqrt(np.mean((speeds - targets) ** 2))), spread=float(np.ptp(speeds)),
                   com_speed=plausibility.com_speed_spread(log, record) or math.inf)
    return out


def jobs(n: int) -> list[Job]:
    out: list[Job] = []
    for space in ("raibert5d", "raibert9d"):
        for i, p in enumerate(sobol_points(space, n, 11)):
            params = [float(v) for v in p]
            seed = None if i % 2 else 3
            out += [(space, params, "0.4x10", 6.0, seed), (space, params, "1.0x10", 6.0, seed)]
            if i % 3 == 0:
                out += [(space, params, slow, 6.0, None) for slow in ("0x10", "0.1x10", "0.2x10", "-0.2x10")]
        out += [(space, "default", profile, seconds, None) for profile, seconds in
                (("0.4x10", 6.0), ("paper5d", 30.0), ("speed-up-down", 30.0), ("0.5", 5.0), ("0.4x30", 30.0))]
    return out


def cma_best(evaluations: int, profile: str, seconds: float) -> float:
    """The per-step RMS speed error of CMA-ES's best walker from the 9-D defaults (hardware cost)."""
    space = get_space("raibert9d")
    rows = search(NeighbourhoodJob(centre=space.defaults, trial=JobSpec(space="raibert9d", profile=profile,
                                                                         seconds=seconds),
                                   lower=list(space.lower), upper=list(space.upper), evaluations=evaluations,
                                   sigma=0.2, cost_kind="hardware"))
    best = min((r for r in rows if not r.fell), key=lambda r: r.sim_cost)
    run = evaluate(JobSpec(space="raibert9d", params=best.params, profile=profile, seconds=seconds))
    return run.costs.speed_error / math.sqrt(len(run.record.steps))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cma", type=int, default=250, help="CMA-ES evaluations (0: none)")
    args = ap.parse_args()
    todo = jobs(args.n)
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(measure, todo, chunksize=8))
    walkers = [r for r in runs if "rms" in r]
    falls = [r for r in runs if r["fell"]]
    flagged = [r for r in runs if r["flags"]]
    print(f"{len(runs)} runs, {len(walkers)} walkers, {len(falls)} falls; flagged: {len(flagged)} "
          f"({', '.join(sorted({str(r['flags']) for r in flagged})) or 'none'})")
    rows = [
        ("fastest CoM speed over 1 ms, m/s (any run)", max(float(r["speed_1ms"]) for r in runs), "TOP_SPEED",
         plausibility.TOP_SPEED),
        ("farthest fall forward, m", max(float(r["x_fall"]) for r in falls), "fall_reach(6 s)",
         plausibility.fall_reach(6.0)),
        ("farthest fall backward, m", min(float(r["x_fall"]) for r in falls), "-fall_reach(6 s)",
         -plausibility.fall_reach(6.0)),
        ("best per-step RMS speed error, m/s", min(float(r["rms"]) for r in walkers), "TRACKING_FLOOR",
         plausibility.TRACKING_FLOOR),
        ("least spread of a walk's step speeds, m/s", min(float(r["spread"]) for r in walkers), "IDENTICAL_SPEEDS",
         plausibility.IDENTICAL_SPEEDS),
        ("least com_z standard deviation, m (walkers)", min(float(r["com_z_std"]) for r in walkers), "STEADY_COM_Z",
         plausibility.STEADY_COM_Z),
        ("least pitch standard deviation, rad (walkers)", min(float(r["pitch_std"]) for r in walkers), "STEADY_PITCH",
         plausibility.STEADY_PITCH),
        ("least CoM speed spread within steps, m/s", min(float(r["com_speed"]) for r in walkers), "STEADY_COM_SPEED",
         plausibility.STEADY_COM_SPEED),
    ]
    moved = [(max(float(r["distance"]), float(r["x_fall"])) / (float(r["target"]) * 6.0)) for r in runs
             if float(r["target"]) > 0 and r["profile"] in ("0.4x10", "1.0x10")]
    rows.append(("most distance / (fastest target x seconds)", max(moved), "FAR_FACTOR", plausibility.FAR_FACTOR))
    if args.cma:
        for profile, seconds in (("0.4x10", 6.0), ("0.4x30", 30.0)):
            rows.append((f"CMA-ES best per-step RMS speed error on {profile}, m/s",
                         cma_best(args.cma, profile, seconds), "TRACKING_FLOOR", plausibility.TRACKING_FLOOR))
    width = max(len(r[0]) for r in rows)
    for what, value, name, constant in rows:
        print(f"{what:<{width}}  {value:10.4g}   {name} = {constant:g}")


if __name__ == "__main__":
    main()
