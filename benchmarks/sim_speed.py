"""Simulator speed: simulated seconds per CPU second for a walking controller, and its ratio to the raw
pybullet step rate of the same model with no controller.

    python benchmarks/sim_speed.py
"""

from __future__ import annotations

import platform
import statistics
import time

from _report import write_section
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.simulation import DT, Simulator

REPEATS = 5


def main() -> None:
    spec = JobSpec(space="raibert5d", params="default", profile="0.5", seconds=20.0)
    rates = []
    for _ in range(REPEATS):
        t0 = time.process_time()
        result = evaluate(spec)
        rates.append(result.record.duration / (time.process_time() - t0))
    assert not result.record.fell
    with Simulator() as sim:
        raw = statistics.median(sim.raw_step_rate(seconds=5.0) for _ in range(REPEATS))
    raw_rt = raw * DT
    rt = statistics.median(rates)
    body = f"""## Simulator speed

Command: `python benchmarks/sim_speed.py` ({platform.processor() or platform.machine()}, one process)

| measure | value |
|---|---|
| walking controller (5-D default, 20 s at 0.5 m/s), simulated s per CPU s, median of {REPEATS} \
| **{rt:.1f}x real time** (goal >= 20x) |
| raw pybullet stepping, same model, no controller | {raw:,.0f} steps/s = {raw_rt:.1f}x real time |
| ratio walking / raw | **{rt / raw_rt:.2f}** (goal >= 0.5) |
"""
    write_section("sim-speed", body)
    print(body)


if __name__ == "__main__":
    main()
