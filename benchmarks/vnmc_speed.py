"""How fast a 7 s VNMC simulation runs, and what share of it the muscles take.

    python benchmarks/vnmc_speed.py [--repeats 7]

One clock throughout: CPU time of the simulating thread (``time.thread_time``), on one core.

- **The VNMC's 7 s**: a walking point of the ``vnmc50`` box (the first of a seeded sample of the box that
  walks 7 s after the switch) is run twice per repeat, interleaved: with 7 s after the switch, and with
  1 ms after it. The difference is the CPU time of the VNMC's 7 s alone (both continue from the client's
  saved start-up); 7 s over that is its speed in real time.
- **The muscles' share**: the compiled muscle step of both legs (``vnmc_controller._muscle_tick``, twelve
  muscles), timed alone over as many calls as the 7 s have ticks, at the same stimulation and angles
  for every call.
- **The physics' share**: the thread's CPU time inside the physics steps of the same 7 s
  (``World.time_steps``, the clock's own cost taken off).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np
from _report import write_section
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.muscles import MuscleBank
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.simulation import DT, Simulator
from dogbo_sim.vnmc_controller import _LENGTH_TERMS, _TORQUE_ARMS, _muscle_tick
from dogbo_sim.vnmc_parameters import MUSCLES

SECONDS = 7.0


def walking_point(seed: int = 0, tries: int = 200) -> list[float]:
    rng = np.random.default_rng(seed)
    for _ in range(tries):
        p = [float(v) for v in rng.uniform(0.75, 1.25, 50)]
        if evaluate(JobSpec(space="vnmc50", params=p, profile="0.5", seconds=SECONDS)).walked:
            return p
    raise SystemExit(f"no walking point among {tries} random points of the box")


def cpu_of_run(sim: Simulator, spec: JobSpec, seconds: float) -> tuple[float, float]:
    """CPU seconds of one run with ``seconds`` after the switch, and of the physics steps in it."""
    sim.world.time_steps(True)
    t0 = time.thread_time()
    sim.run(spec.gains(), SpeedProfile.parse(spec.profile), seconds, spec.variant, vnmc=spec.vnmc_gains())
    cpu = time.thread_time() - t0
    physics, steps = sim.world.step_clock
    sim.world.time_steps(False)
    return cpu, physics - steps * sim.world.clock_overhead()


def muscle_cpu(ticks: int) -> float:
    bank = MuscleBank(MUSCLES * 2, [c.l_opt + c.l_slack for c in MUSCLES * 2], DT)
    stim, angles, out = np.full(12, 0.3), np.array([2.8, 2.9, 2.7, 3.0]), np.zeros(4)
    _muscle_tick(bank.state, stim, angles, _LENGTH_TERMS, _TORQUE_ARMS, DT, bank.decay, out)  # compiled already
    t0 = time.thread_time()
    for _ in range(ticks):
        _muscle_tick(bank.state, stim, angles, _LENGTH_TERMS, _TORQUE_ARMS, DT, bank.decay, out)
    return time.thread_time() - t0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    spec = JobSpec(space="vnmc50", params=walking_point(), profile="0.5", seconds=SECONDS)
    ticks = round(SECONDS / DT)
    vnmc, muscles, raw = [], [], []
    # Both runs continue from the client's saved switch, so the differences are the VNMC's 7 s.
    with Simulator() as sim:
        cpu_of_run(sim, spec, SECONDS)  # warm: numba's cache loaded, the URDF written, the start-up saved
        for _ in range(args.repeats):
            full, full_physics = cpu_of_run(sim, spec, SECONDS)
            short, short_physics = cpu_of_run(sim, spec, DT)
            vnmc.append(full - short)
            raw.append(full_physics - short_physics)
            muscles.append(muscle_cpu(ticks))
    v, m, r = statistics.median(vnmc), statistics.median(muscles), statistics.median(raw)
    body = f"""## VNMC simulation speed

Command: `python benchmarks/vnmc_speed.py --repeats {args.repeats}` ({platform.machine()}, one process; CPU time of
the simulating thread; medians of {args.repeats} interleaved repeats)

| measure | CPU for 7 s ({ticks:,} ticks) | per tick |
|---|---|---|
| the VNMC's 7 s after the switch (a walking point of the box; reflexes, muscles, actuators, physics) \
| {v:.3f} s = **{SECONDS / v:.1f}x real time** (goal >= 20x) | {1e6 * v / ticks:.1f} us |
| of which the twelve muscles (compiled step, timed alone) | {m:.3f} s ({m / v:.0%}) | {1e6 * m / ticks:.1f} us |
| of which the physics steps (timed inside the same runs) | {r:.3f} s ({r / v:.0%}) | {1e6 * r / ticks:.1f} us |

The muscles were 26 us a tick in plain Python (as much as the physics step); compiled with numba they are
{1e6 * m / ticks:.1f} us, with bit-identical results on a fixed set of controllers. The reflexes stay in Python.
"""
    write_section("vnmc-speed", body)
    print(body)


if __name__ == "__main__":
    main()
