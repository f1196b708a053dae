"""The simulator's results are pinned: a fixed set of controllers gives the same 1 kHz logs, phi and costs,
bit for bit, as the code that recorded ``golden_runs.json``.

Speed work on the tick loop (issue 11) must not change a result. The set covers the 5-D and 9-D reactive
controllers on the nominal model and on perturbed robots, sensor noise, a control delay, replay frames,
walkers and fallers, and VNMC runs (the start-up's reuse too). Re-record only on a deliberate change of the
physics or the controllers, and say why: ``DOGBO_RECORD_GOLDEN=1 pytest tests/sim_workers/test_golden_runs.py``.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest
from dogbo_sim.contract import JobSpec, iter_batch
from dogbo_sim.landscape import sobol_points
from dogbo_sim.simulation import Simulator
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import InitialOffsets, ModelVariant

GOLDEN = Path(__file__).with_name("golden_runs.json")


def _specs() -> list[JobSpec]:
    specs = [
        JobSpec(space="raibert5d", params="default", profile="0.5", seconds=5.0),
        JobSpec(space="raibert9d", params="default", profile="speed-up-down", seconds=8.0, trajectory_hz=30.0),
        JobSpec(space="raibert5d", params="default", profile="0.5", seconds=4.0,
                variant=ModelVariant(sensor_noise_std=0.002, noise_seed=3)),
        JobSpec(space="raibert5d", params="default", profile="0.5", seconds=4.0,
                variant=ModelVariant(control_delay_ms=3, initial=InitialOffsets(pitch=0.05, forward_speed=0.2))),
        JobSpec(space="raibert9d", params="default", profile="paper5d", seconds=4.0,
                variant=ModelVariant.perturbed(7)),
    ]
    specs += [JobSpec(space="raibert5d", params=[float(v) for v in p], profile="0.5", seconds=5.0)
              for p in sobol_points("raibert5d", 12, 1)]
    specs += [JobSpec(space="raibert9d", params=[float(v) for v in p], profile="paper5d", seconds=5.0,
                      variant=ModelVariant.perturbed(2))
              for p in sobol_points("raibert9d", 6, 2)]
    # VNMC on one client, so the later runs reuse the start-up: the centre (falls), two walkers of the 30 s
    # table (Sobol seed 0, points 117 and 157) and a faller.
    vnmc = sobol_points("vnmc50", 256, 0)
    specs += [JobSpec(space="vnmc50", params=[float(v) for v in p], profile="0.5", seconds=3.0)
              for p in np.vstack([get_space("vnmc50").defaults, vnmc[[117, 157, 3]]])]
    return specs


def _digest(values: list[float]) -> str:
    return hashlib.sha256(struct.pack(f"<{len(values)}d", *values)).hexdigest()[:24]


def _fingerprint(spec: JobSpec, sim: Simulator) -> dict:
    result = next(iter_batch([spec.model_copy(update={"keep_log": True})], sim))
    log = result.log
    assert log is not None
    columns = {"t": log.t, "com_x": log.com_x, "com_z": log.com_z, "pitch": log.pitch,
               "foot_z0": log.foot_z[0], "foot_z1": log.foot_z[1],
               "contact0": [float(v) for v in log.contact[0]], "contact1": [float(v) for v in log.contact[1]]}
    out = {name: _digest(list(col)) for name, col in columns.items()}
    if result.trajectory is not None:
        out["frames"] = _digest([v for frame in result.trajectory.frames for v in frame])
    out["phi"] = repr(result.dog.phi)
    out["cost_sim"] = repr(result.costs.simulation)
    out["cost_hw"] = repr(result.costs.hardware)
    out["torque_sq"] = repr(result.record.torque_sq_integral)
    out["end"] = result.record.end_reason
    return out


def _run_all() -> list[dict]:
    with Simulator() as sim:
        return [_fingerprint(spec, sim) for spec in _specs()]


@pytest.mark.slow
def test_the_simulator_gives_the_recorded_results_bit_for_bit():
    got = _run_all()
    if os.environ.get("DOGBO_RECORD_GOLDEN") == "1":
        GOLDEN.write_text(json.dumps(got, indent=1) + "\n")
    want = json.loads(GOLDEN.read_text())
    assert len(got) == len(want)
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g == w, f"run {i} ({_specs()[i].space}) differs"
    # The set is not degenerate: it holds walkers and falls, and each run's log is its own.
    ends = {w["end"] for w in want}
    assert "time limit" in ends and any(e not in ("time limit", "profile complete") for e in ends)
    assert len({w["com_x"] for w in want}) == len(want)


def test_runs_of_one_model_reuse_its_world_and_give_a_fresh_worlds_results():
    """A chunk's points share a model: the second run restores the world as built instead of building it again,
    and gives what a fresh simulator gives."""
    first, second = _specs()[5], _specs()[6]  # two 5-D Sobol points, nominal model
    other = _specs()[17]  # a 9-D point on a perturbed robot: another model
    with Simulator() as sim:
        _fingerprint(first, sim)
        built = sim._built
        reused = _fingerprint(second, sim)
        assert sim._built == built  # the same saved world, no second build
        _fingerprint(other, sim)
        assert sim._built is not None and sim._built[0] != built[0]
    with Simulator() as fresh:
        assert _fingerprint(second, fresh) == reused
