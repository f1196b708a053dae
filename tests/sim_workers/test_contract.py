"""Real simulations through the worker contract (each run takes well under 2 s)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dogbo_sim.contract import JobSpec, evaluate, evaluate_batch, score_log, window_phi
from dogbo_sim.costs import FALL_BASE
from dogbo_sim.gait import GaitLog
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.simulation import Simulator
from dogbo_sim.variants import ModelVariant

SHORT = JobSpec(space="raibert5d", params="default", profile="0.5", seconds=5)
# Large k with T at its 0.7 s limit: the trunk pitches over within the first second.
BAD = JobSpec(space="raibert5d", params=[0.9, 0.7, 0.1, -200, -50], profile="0.5", seconds=5)


@pytest.fixture(scope="module")
def paper5d():
    return evaluate(JobSpec(space="raibert5d", params="default", profile="paper5d", seconds=30))


@pytest.fixture(scope="module")
def short():
    return evaluate(SHORT)


@pytest.mark.slow
def test_5d_default_completes_the_paper_profile(paper5d):
    rec = paper5d.record
    assert rec.fell is False
    assert rec.fall_time is None
    assert rec.end_reason == "profile complete"
    assert len(rec.steps) == 50
    assert rec.duration < 30.0  # the steps ended the run before the time limit
    assert rec.t_max == 30.0
    assert paper5d.dog.time_fraction == 1.0
    assert paper5d.dog.steps_counted == 50
    assert paper5d.costs.hardware == pytest.approx(paper5d.costs.speed_error)
    assert paper5d.costs.simulation == pytest.approx(paper5d.costs.hardware + paper5d.costs.transport)
    assert paper5d.costs.transport > 0


@pytest.mark.slow
def test_5d_default_tracks_each_segment(paper5d):
    steps = paper5d.record.steps
    first = 0
    for target, n in ((0.4, 15), (1.0, 15), (0.2, 15), (0.0, 5)):
        segment_steps = steps[first:first + n]
        assert [s.target_speed for s in segment_steps] == [target] * n
        errors = [abs(s.speed - target) for s in segment_steps[3:]]
        assert np.mean(errors) < 0.15, (target, errors)
        first += n


@pytest.mark.slow
def test_9d_default_walks_all_five_speed_up_down_segments_within_30_s():
    result = evaluate(JobSpec(space="raibert9d", params="default", profile="speed-up-down", seconds=30))
    rec = result.record
    assert rec.fell is False
    assert rec.end_reason == "profile complete"
    assert len(rec.steps) == 75  # 5 segments of 15 steps
    slow = [s for s in rec.steps if s.target_speed == 0.2]
    assert len(slow) == 15
    assert slow[0].start < 30.0 and rec.duration < 30.0  # the 0.2 m/s segment is reached, and walked
    assert [s.target_speed for s in rec.steps[::15]] == [0.4, 0.6, 1.0, 0.6, 0.2]
    # It slows down in the last segment: the mean speed of its last 10 steps is near 0.2 m/s.
    assert np.mean([s.speed for s in slow[5:]]) == pytest.approx(0.2, abs=0.12)
    assert result.dog.time_fraction == 1.0


def test_chattering_controller_is_no_walk(monkeypatch):
    """A controller that calls a touch-down every 20 ms: the stance switches 16 times in 0.3 s. None is a
    step (no stance lasts 0.1 s), so the profile does not advance and the run is no walk."""
    import dogbo_sim.reactive_controller as reactive_controller
    from dogbo_sim.reactive_controller import ReactiveController

    class Chattering(ReactiveController):
        def control(self, t, q, qd, foot_loads, ground_z):
            loads = list(foot_loads)
            loads[1 - self.stance] = 0.0 if round(t * 1000) % 20 < 10 else 2 * self.weight
            return super().control(t, q, qd, (loads[0], loads[1]), ground_z)

    monkeypatch.setattr(reactive_controller, "ReactiveController", Chattering)  # the simulator builds it from there
    result = evaluate(JobSpec(space="raibert9d", params="default", profile="0.4x40", seconds=5, keep_log=True))
    contact = np.array(result.log.contact)
    touchdowns = int((np.diff(contact, axis=1) == 1).sum())
    assert touchdowns >= 10
    assert result.record.duration < 1.0
    assert result.record.steps == []
    assert result.walked is False
    assert result.record.end_reason != "profile complete"
    assert result.costs.simulation > 99


def test_bad_controller_falls_and_reports_its_distance():
    result = evaluate(BAD)
    rec = result.record
    assert rec.fell is True
    assert result.walked is False
    assert rec.end_reason == "trunk pitched past 1 rad"
    assert isinstance(rec.x_fall, float)
    assert math.isfinite(rec.x_fall)
    assert rec.fall_time is not None
    assert 0 < rec.fall_time < 5.0
    assert rec.duration == rec.fall_time
    assert result.costs.hardware == FALL_BASE - rec.x_fall
    assert result.costs.hardware == pytest.approx(100.0 - rec.x_fall)
    assert result.costs.simulation == result.costs.hardware
    assert result.dog.time_fraction == pytest.approx(rec.fall_time / 5.0)


def test_short_run_walks(short):
    rec = short.record
    assert rec.fell is False
    assert rec.end_reason == "time limit"
    assert rec.duration == pytest.approx(5.0)
    assert len(rec.steps) > 10
    assert 0.3 < rec.distance / rec.duration < 0.7  # target 0.5 m/s
    assert all(s.target_speed == 0.5 for s in rec.steps)
    assert short.phi == short.dog.phi > 0
    assert short.walked is True
    assert short.trajectory is None


def test_determinism(short):
    again = evaluate(SHORT)
    assert again.model_dump() == short.model_dump()


def test_batch_equals_single_runs():
    a = JobSpec(space="raibert5d", profile="0.5", seconds=2)
    b = JobSpec(space="raibert9d", profile="0.8", seconds=2, variant=ModelVariant.perturbed(1))
    batch = evaluate_batch([a, b])
    singles = [evaluate(a), evaluate(b)]
    assert [r.model_dump() for r in batch] == [r.model_dump() for r in singles]
    assert batch[0].record.distance != batch[1].record.distance


def test_heavier_torso_changes_the_result(short):
    heavy = evaluate(SHORT.model_copy(update={"variant": ModelVariant(torso_mass_scale=1.15)}))
    assert heavy.spec.variant.torso_mass_scale == 1.15
    assert heavy.record.distance != short.record.distance
    assert heavy.dog.phi != short.dog.phi
    assert heavy.record.torque_sq_integral != short.record.torque_sq_integral


def test_sensor_noise_is_seeded():
    def run(seed: int):
        v = ModelVariant(sensor_noise_std=0.002, noise_seed=seed)
        return evaluate(JobSpec(space="raibert5d", profile="0.5", seconds=2, variant=v))

    a, b, c = run(1), run(1), run(2)
    assert a.model_dump() == b.model_dump()
    assert a.record.distance != c.record.distance


def test_trajectory_frames_at_50_hz():
    result = evaluate(JobSpec(space="raibert5d", profile="0.5", seconds=2, trajectory_hz=50))
    traj = result.trajectory
    assert traj is not None
    assert traj.hz == 50
    assert traj.columns == ("t", "x", "z", "pitch", "hip_0", "knee_0", "hip_1", "knee_1")
    assert all(len(frame) == 8 for frame in traj.frames)
    t = np.array([frame[0] for frame in traj.frames])
    assert len(t) == 101  # 0, 0.02, ..., 2.0
    assert t[0] == 0.0
    assert t[-1] == pytest.approx(2.0)
    assert np.diff(t) == pytest.approx(np.full(len(t) - 1, 0.02))
    # x follows the walk: the last frame's base x is near the record's CoM travel.
    assert traj.frames[-1][1] == pytest.approx(result.record.distance, abs=0.1)


def test_run_log_and_rescoring_from_foot_heights():
    spec = JobSpec(space="raibert5d", profile="0.5", seconds=3)
    with Simulator() as sim:
        run = sim.run(spec.gains(), SpeedProfile.parse(spec.profile), spec.seconds, spec.variant)
    assert len(run.t) == 3001
    assert np.diff(run.t) == pytest.approx(np.full(3000, 0.001))
    contact = np.array(run.contact)
    assert set(contact.sum(axis=0).tolist()) == {1}  # exactly one stance foot per sample
    columns = {"t": run.t, "com_x": run.com_x, "com_z": run.com_z, "pitch": run.pitch, "foot_z": run.foot_z}
    logged, dog, cost = score_log(GaitLog(**columns, contact=run.contact), spec, fell=run.fell,
                                  torque_sq_integral=run.torque_sq_integral,
                                  torque_abs_integral=run.torque_abs_integral)
    direct = evaluate(spec)
    assert logged.model_dump() == direct.record.model_dump() | {"end_reason": "log end"}
    assert dog == direct.dog
    assert cost == direct.costs
    # The same run scored as a robot log without contacts: touch-downs from foot heights come a few ms
    # early (the foot is "down" within 3 cm of the ground) but the steps are the same.
    from_heights, _, _ = score_log(GaitLog(**columns), spec, fell=False)
    assert len(from_heights.steps) == len(logged.steps)
    assert [s.stance_leg for s in from_heights.steps] == [s.stance_leg for s in logged.steps]
    starts = np.array([s.start for s in logged.steps[1:]])
    early = starts - np.array([s.start for s in from_heights.steps[1:]])
    assert np.all((early >= 0) & (early < 0.03)), early


def test_trajectory_reports_its_actual_rate():
    # 30 Hz is not a whole number of 1 ms ticks: frames come every 33 ticks, i.e. at 1000/33 Hz.
    result = evaluate(JobSpec(space="raibert5d", profile="0.5", seconds=1, trajectory_hz=30))
    assert result.trajectory is not None
    assert result.trajectory.hz == pytest.approx(1000 / 33)
    t = [frame[0] for frame in result.trajectory.frames]
    assert t[1] - t[0] == pytest.approx(0.033)


@pytest.mark.parametrize("params", ["default", [0.9, 0.7, 0.1, -200, -50, 0.0, 0.95, 3000, 300]])
def test_phi_on_the_grid_window_equals_a_simulation_of_that_window(params):
    """The robot's 30 s trial scored on a 5 s grid's window is the phi of a 5 s simulation of the same
    controller: the first 5 s of a deterministic run are that run. Once for a walker, once for a faller."""
    spec = JobSpec(space="raibert9d", params=params, profile="speed-up-down", seconds=30, keep_log=True)
    full = evaluate(spec)
    window = evaluate(spec.model_copy(update={"seconds": 5.0, "keep_log": False}))
    phi = window_phi(full.log, spec, 5.0, full.record)
    assert phi == pytest.approx(window.dog.phi, abs=1e-9)
    if params == "default":
        assert window.record.fell is False and phi > 10
        assert phi < full.dog.phi  # the 30 s run has more steps
    else:
        assert window.record.fell is True and full.record.fall_time < 5.0
        assert phi == pytest.approx(full.dog.phi * 30 / 5)  # the fall's time fraction, counted once
