"""Simulator speed: simulated seconds per CPU second of a walking controller, and the physics' share of it.

    python benchmarks/sim_speed.py [--repeats 7] [--baseline REV]

One clock and one workload throughout: the CPU time of the simulating thread (``CLOCK_THREAD_CPUTIME_ID``)
on one walking run, the 5-D defaults walking 20 s at 0.5 m/s (20,000 ticks).

- **Walking**: ``evaluate`` of that run (the model built, 20,000 ticks, the log segmented and scored), and the
  tick loop alone (``Simulator.run``).
- **The physics' share**: the same run again with the thread's CPU time counted inside every physics step
  (``World.time_steps``); the clock's own cost, calibrated, is taken off. The physics are the walking run's
  own, not a robot lying on the ground. Its ratio to the run's CPU time is how close the loop comes to raw
  stepping of the same walking physics.
- **Baseline**: ``--baseline REV`` runs the same measurements on a checkout of an earlier commit (its
  simulator in plain Python through pybullet's Python API), interleaved with this one's, repeat by repeat.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
from pathlib import Path

from _report import write_section
from _trees import ROOT, checkout, run_probe

SECONDS = 20.0

# Runs in a fresh interpreter on either source tree: prints the thread CPU seconds of one evaluate(), of the
# tick loop alone, and of the physics steps inside the loop (clock cost removed), as JSON.
PROBE = r"""
import json, time
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim import simulation
spec = JobSpec(space="raibert5d", params="default", profile="0.5", seconds=%(seconds)r)
args = (spec.gains(), SpeedProfile.parse(spec.profile), spec.seconds, spec.variant)
evaluate(spec)  # warm: the URDF file written, imports done
t0 = time.thread_time(); result = evaluate(spec); walk = time.thread_time() - t0
assert not result.record.fell
sim = simulation.Simulator()
sim.run(*args)
t0 = time.thread_time(); sim.run(*args); loop = time.thread_time() - t0
world = getattr(sim, "world", None)
if world is not None:  # this tree: the world counts its own steps
    world.time_steps(True)
    sim.run(*args)
    physics, steps = world.step_clock
    physics -= steps * world.clock_overhead()
else:  # a tree on pybullet's Python API: count around its step function
    import pybullet
    step, spent = pybullet.stepSimulation, [0.0, 0]
    def timed(*a, **k):
        t0 = time.thread_time(); step(*a, **k); spent[0] += time.thread_time() - t0; spent[1] += 1
    simulation.pb.stepSimulation = timed
    sim.run(*args)
    n = 100000; t0 = time.thread_time()
    for _ in range(n): time.thread_time()
    physics = spent[0] - spent[1] * (time.thread_time() - t0) / n
print(json.dumps({"walk": walk, "loop": loop, "physics": physics, "module": simulation.__file__}))
"""


def probe(tree: Path) -> dict[str, float]:
    result = run_probe(tree, PROBE % {"seconds": SECONDS})
    module = Path(result.pop("module"))
    if tree.resolve() not in module.resolve().parents:
        raise SystemExit(f"{tree} ran the simulator at {module}")
    return result


def summary(runs: list[dict[str, float]]) -> dict[str, float]:
    return {key: statistics.median(r[key] for r in runs) for key in ("walk", "loop", "physics")}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--baseline", help="an earlier commit to measure beside this tree, interleaved")
    args = parser.parse_args()
    trees = {"this tree": ROOT}
    if args.baseline:
        trees[f"`{args.baseline}`"] = checkout(args.baseline)
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    for i in range(args.repeats):
        for name, tree in trees.items():
            runs[name].append(probe(tree))
        print(f"repeat {i + 1}/{args.repeats}", file=sys.stderr)
    ticks = round(SECONDS * 1000)
    rows = []
    for name, rs in runs.items():
        m = summary(rs)
        rows.append(f"| {name} | **{SECONDS / m['walk']:.1f}x** | {SECONDS / m['loop']:.1f}x "
                    f"({1e6 * m['loop'] / ticks:.1f} us) | {1e6 * m['physics'] / ticks:.1f} us | "
                    f"**{m['physics'] / m['loop']:.2f}** |")
    table = "\n".join(rows)
    cmd = "python benchmarks/sim_speed.py" + (f" --repeats {args.repeats}" if args.repeats != 7 else "")
    cmd += f" --baseline {args.baseline}" if args.baseline else ""
    body = f"""## Simulator speed

Command: `{cmd}` ({platform.machine()}; one process per measurement, a fresh one each repeat; medians of
{args.repeats} interleaved repeats; clock: CPU time of the simulating thread)

Workload: the 5-D defaults walking 20 s at 0.5 m/s ({ticks:,} ticks of 1 ms), the same run for every column.

| simulator | walking, simulated s per CPU s (`evaluate`: build, run, score) | the tick loop alone (per tick) \
| physics steps inside that run, per tick | physics / tick loop |
|---|---|---|---|---|
{table}

Goals: walking >= 40x real time per core; the loop within 0.75 of raw stepping of the same walking physics (the
last column). The compiled loop gives the same logs, phi and costs bit for bit
(`tests/sim_workers/test_golden_runs.py`).
"""
    write_section("sim-speed", body)
    print(body)


if __name__ == "__main__":
    main()
