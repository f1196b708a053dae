"""The virtual neuromuscular controller: its start-up and switch, its torque map, its parameter checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dogbo_sim.contract import JobSpec, evaluate, iter_batch
from dogbo_sim.gait import GaitLog, segment
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.simulation import DT, SWITCH_STEPS, Simulator
from dogbo_sim.spaces import ParameterError, get_space
from dogbo_sim.variants import ModelVariant
from dogbo_sim.vnmc_controller import _leg_geometry, motor_torques
from dogbo_sim.vnmc_parameters import DEG, MUSCLES, PARAMETERS, VAS, VnmcGains

CENTRE = JobSpec(space="vnmc50", params=[1.0] * 50, profile="0.5", seconds=3.0)


@pytest.fixture(scope="module")
def centre_run():
    with Simulator() as sim:
        return sim.run(CENTRE.gains(), SpeedProfile.parse("0.5"), 3.0, CENTRE.variant, vnmc=CENTRE.vnmc_gains())


def test_the_switch_comes_after_ten_real_steps(centre_run):
    run = centre_run
    assert run.switch_time is not None
    i = round(run.switch_time / DT) + 1
    before = GaitLog(t=run.t[:i], com_x=run.com_x[:i], com_z=run.com_z[:i], pitch=run.pitch[:i],
                     foot_z=(run.foot_z[0][:i], run.foot_z[1][:i]), contact=(run.contact[0][:i], run.contact[1][:i]))
    record = segment(before, SpeedProfile.parse("0.5"), run.switch_time)
    assert SWITCH_STEPS == 10
    assert len(record.steps) == 10
    assert record.steps[-1].end == pytest.approx(run.switch_time)  # at the tenth step's touch-down
    # the run goes on for its seconds after the switch (or falls before)
    assert run.duration <= run.switch_time + 3.0 + DT


def test_a_vnmc_run_is_scored_after_the_switch_only():
    r = evaluate(CENTRE.model_copy(update={"keep_log": True}))
    assert r.log is not None
    assert r.log.t[0] > 2.0  # the start-up's ten steps take about 3 s
    assert all(s.start >= r.log.t[0] for s in r.record.steps)
    assert r.record.t_max == 3.0


def test_the_same_spec_gives_the_same_result():
    spec = CENTRE.model_copy(update={"params": [1.1, 0.9] * 25})
    a, b = evaluate(spec), evaluate(spec)
    assert a.costs == b.costs and a.dog == b.dog and a.record == b.record


def test_a_perturbed_controller_behaves_differently():
    a = evaluate(CENTRE)
    b = evaluate(CENTRE.model_copy(update={"params": [1.25] * 25 + [0.75] * 25}))
    assert (a.record.fall_time, a.costs.simulation) != (b.record.fall_time, b.costs.simulation)


def test_a_bad_vector_is_rejected_with_the_parameter_named():
    space = get_space("vnmc50")
    assert space.dim == 50 and space.names[-1] == "Tr_Sw" and space.names[12] == "St_phiK0"
    with pytest.raises(ValueError, match="Tr_Sw"):
        JobSpec(space="vnmc50", params=[1.0] * 49 + [1.3])
    with pytest.raises(ParameterError, match="St_PreS_HFL"):
        space.validate([1.0] * 5 + [math.nan] + [1.0] * 44)
    with pytest.raises(ParameterError, match="50 parameters"):
        space.validate([1.0] * 9)


def test_multipliers_scale_the_authors_values():
    g = VnmcGains.from_multipliers([1.0] * 50, centre=[1.0] * 50)
    assert g.alpha0 == pytest.approx(70 * DEG)
    assert g.st_phik0 == pytest.approx(175 * DEG)  # 180 deg - 5 deg p
    assert g.st_pres == (0.05, 0.05, 0.05, 0.01, 0.08, 0.02)
    assert g.st_fgain_vas == pytest.approx(1.1 / MUSCLES[VAS].f_max) == pytest.approx(1.1 / 6000)
    g2 = VnmcGains.from_multipliers([1.2] + [1.0] * 11 + [1.2] + [1.0] * 37, centre=[1.0] * 50)
    assert g2.theta0 == pytest.approx(12 * DEG)
    assert g2.st_phik0 == pytest.approx(174 * DEG)
    assert len(PARAMETERS) == 50


def test_the_torque_map_conserves_power():
    """Virtual hip and knee torques on their rates do the same work as the motor torques on theirs."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        tau_h, tau_k, qh, qk, qhd, qkd = rng.normal(size=6)
        q = [0.0, 1.0, 0.1, qh, abs(qk), 0.0, 0.5]
        qd = [0.0, 0.0, 0.3, qhd, qkd, 0.0, 0.0]
        _phi_h, phi_k, dphi_h, dphi_k, *_ = _leg_geometry(q, qd, 0)
        tau_a, tau_b = motor_torques(tau_h, tau_k)
        m_a_rate, m_b_rate = qhd, qhd + qkd  # motor rates relative to the trunk
        # flexion rates: the hip's is -dphi_H, the knee's -dphi_K
        assert tau_a * m_a_rate + tau_b * m_b_rate == pytest.approx(tau_h * -dphi_h + tau_k * -dphi_k)
        assert phi_k == pytest.approx(math.pi - abs(qk))


def test_a_batch_reuses_the_start_up_and_gets_a_fresh_runs_results():
    """On one client, VNMC runs of the same start-up continue from the saved switch instead of walking the ten
    steps again; a reactive run or another model in between rebuilds the world. Every result is exactly a fresh
    run's."""
    rng = np.random.default_rng(5)
    specs = [CENTRE.model_copy(update={"params": [float(v) for v in rng.uniform(0.75, 1.25, 50)], "seconds": 2.0})
             for _ in range(4)]
    specs.insert(2, JobSpec(space="raibert5d", profile="0.5", seconds=1.0))
    specs.append(specs[-1].model_copy(update={"variant": ModelVariant.perturbed(3), "trajectory_hz": 50,
                                              "keep_log": True}))
    specs.append(specs[0].model_copy(update={"seconds": 3.0}))
    with Simulator() as sim:
        first = next(iter_batch(specs[:1], sim))
        saved = sim._startup
        assert saved is not None and saved.key[0] == specs[0].variant.model_dump_json()
        next(iter_batch(specs[1:2], sim))
        assert sim._startup is saved  # the second run continued from the first one's switch
        batch = [first, *iter_batch(specs[1:], sim)]
        assert sim._startup is not saved and sim._startup.key[0] == specs[-1].variant.model_dump_json()
    for spec, result in zip(specs, batch, strict=True):
        assert result.model_dump_json() == evaluate(spec).model_dump_json()
