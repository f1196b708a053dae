"""DoG score, costs and gait segmentation on hand-made records and logs (no simulation).

Every expected value is worked out by hand in the comments next to it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from dogbo_sim.costs import costs, speed_error
from dogbo_sim.dog import DogThresholds, dog_score
from dogbo_sim.gait import (
    STALL_TIME,
    GaitLog,
    GaitLogError,
    GaitRecord,
    StepCounter,
    StepRecord,
    contacts_from_heights,
    segment,
)
from dogbo_sim.profiles import SpeedProfile


def step(
    index: int,
    start: float,
    end: float,
    *,
    rise: float = 0.15,
    z: tuple[float, float] = (0.9, 0.9),
    pitch: tuple[float, float] = (0.0, 0.0),
    speed: float = 0.5,
    target: float = 0.5,
    leg: int | None = None,
) -> StepRecord:
    return StepRecord(
        index=index, start=start, end=end, stance_leg=index % 2 if leg is None else leg,
        com_z_start=z[0], com_z_end=z[1], pitch_start=pitch[0], pitch_end=pitch[1],
        swing_rise=rise, speed=speed, target_speed=target,
    )


def record(steps: list[StepRecord], *, fell: bool = False, fall_time: float | None = None,
           x_fall: float | None = None, t_max: float = 1.2, torque_sq_integral: float = 0.0) -> GaitRecord:
    duration = fall_time if fell and fall_time is not None else (steps[-1].end if steps else t_max)
    return GaitRecord(
        steps=steps, fell=fell, fall_time=fall_time, x_fall=x_fall, distance=1.0, duration=duration,
        t_max=t_max, torque_sq_integral=torque_sq_integral,
    )


def four_steps() -> list[StepRecord]:
    """Four 0.3 s steps, target 0.5 m/s each.

    step  rise  M1 | z start->end  |dz|  M2 | pitch s->e  |dp|   M3 | M4 speed | sum
      0   0.15   1 | 0.90->0.91    0.01   1 | 0.000->0.005 0.005 1 | 0.4      | 3.4
      1   0.08   0 | 0.90->0.95    0.05   0 | 0.000->0.004 0.004 1 | 0.5      | 1.5
      2   0.12   1 | 0.92->0.90    0.02   1 | 0.020->0.000 0.020 0 | 0.6      | 2.6
      3   0.05   0 | 0.93->0.90    0.03   0 | 0.100->0.050 0.050 0 | 0.3      | 0.3
    M1 = 2, M2 = 2, M3 = 2, M4 = 1.8, phi = 7.8.
    """
    return [
        step(0, 0.0, 0.3, rise=0.15, z=(0.90, 0.91), pitch=(0.0, 0.005), speed=0.4),
        step(1, 0.3, 0.6, rise=0.08, z=(0.90, 0.95), pitch=(0.0, 0.004), speed=0.5),
        step(2, 0.6, 0.9, rise=0.12, z=(0.92, 0.90), pitch=(0.02, 0.0), speed=0.6),
        step(3, 0.9, 1.2, rise=0.05, z=(0.93, 0.90), pitch=(0.1, 0.05), speed=0.3),
    ]


# --------------------------------------------------------------------------------------------- DoG score


def test_walk_with_mixed_metrics():
    score = dog_score(record(four_steps()))
    assert score.m1 == 2.0
    assert score.m2 == 2.0
    assert score.m3 == 2.0
    assert score.m4 == pytest.approx(1.8)
    assert score.steps_counted == 4
    assert score.time_fraction == 1.0
    assert score.phi == pytest.approx(7.8)


def test_walk_costs():
    # Speed errors against the 0.5 target: -0.1, 0, +0.1, -0.2 -> sqrt(0.01 + 0 + 0.01 + 0.04) = sqrt(0.06).
    c = costs(record(four_steps()))
    assert c.speed_error == pytest.approx(math.sqrt(0.06))
    assert c.hardware == pytest.approx(0.2449489742783178)
    assert c.transport == 0.0
    assert c.simulation == pytest.approx(c.hardware)


def test_thresholds_are_strict():
    # Exactly at each threshold counts as a failure: rise 0.1 is not > 0.1, |dz| = 0.025 is not < 0.025,
    # |dpitch| = 0.01 is not < 0.01. Only M4 (speed 0.7) remains.
    s = step(0, 0.0, 0.3, rise=0.1, z=(0.025, 0.0), pitch=(0.01, 0.0), speed=0.7)
    score = dog_score(record([s], t_max=0.3))
    assert (score.m1, score.m2, score.m3) == (0.0, 0.0, 0.0)
    assert score.phi == pytest.approx(0.7)
    # Just inside each threshold all three pass: 3 + 0.7.
    s = step(0, 0.0, 0.3, rise=0.1001, z=(0.0249, 0.0), pitch=(0.0099, 0.0), speed=0.7)
    assert dog_score(record([s], t_max=0.3)).phi == pytest.approx(3.7)


def test_custom_thresholds():
    # With swing_rise 0.06 step 1 (rise 0.08) also passes M1 -> 3; com_height 0.04 adds step 3 (0.03) -> 3;
    # trunk_lean 0.03 adds step 2 (0.02) -> 3. phi = 3 + 3 + 3 + 1.8 = 10.8.
    th = DogThresholds(swing_rise=0.06, com_height=0.04, trunk_lean=0.03)
    score = dog_score(record(four_steps()), th)
    assert (score.m1, score.m2, score.m3) == (3.0, 3.0, 3.0)
    assert score.phi == pytest.approx(10.8)


def test_fall_scales_phi_and_costs_the_fall():
    # fell at 2.5 s of 5 s: phi = 7.8 * 2.5 / 5 = 3.9; hardware = 100 - 1.2 = 98.8; no transport on a fall
    # even though the torques would give 1e-6 * 5e5 = 0.5.
    rec = record(four_steps(), fell=True, fall_time=2.5, x_fall=1.2, t_max=5.0, torque_sq_integral=5e5)
    score = dog_score(rec)
    assert score.time_fraction == pytest.approx(0.5)
    assert score.m4 == pytest.approx(1.8)  # the metric sums are before the scaling
    assert score.phi == pytest.approx(3.9)
    c = costs(rec)
    assert c.hardware == pytest.approx(98.8)
    assert c.simulation == pytest.approx(98.8)
    assert c.transport == pytest.approx(0.5)  # reported, but not added
    assert c.speed_error == pytest.approx(math.sqrt(0.06))


def test_fall_backwards_costs_more_than_100():
    rec = record(four_steps(), fell=True, fall_time=1.0, x_fall=-0.3, t_max=5.0)
    assert costs(rec).hardware == pytest.approx(100.3)


def test_chattering_controller_is_scaled_by_its_short_life():
    # 20 steps of 80 ms (>= 50 ms, all counted) from 0 to 1.6 s, falling at 1.6 s of t_max = 5 s.
    # Each step: M1 = 1 (rise 0.12), M2 = 1, M3 = 1, M4 = 0.25 -> 3.25; sum 65; phi = 65 * 1.6 / 5 = 20.8.
    steps = [step(i, 0.08 * i, 0.08 * (i + 1), rise=0.12, speed=0.25) for i in range(20)]
    rec = record(steps, fell=True, fall_time=1.6, x_fall=0.4, t_max=5.0)
    score = dog_score(rec)
    assert score.steps_counted == 20
    assert score.m1 + score.m2 + score.m3 + score.m4 == pytest.approx(65.0)
    assert score.time_fraction == pytest.approx(0.32)
    assert score.phi == pytest.approx(20.8)
    # The same steps without a fall would have scored the full 65.
    assert dog_score(record(steps, t_max=5.0)).phi == pytest.approx(65.0)
    assert costs(rec).hardware == pytest.approx(99.6)


@pytest.mark.parametrize(
    ("fell", "fall_time", "t_max", "fraction"),
    [
        (True, 1.25, 5.0, 0.25),
        (True, 4.0, 5.0, 0.8),
        (True, 0.0, 5.0, 0.0),
        (True, 7.0, 5.0, 1.0),  # clamped to 1
        (False, None, 5.0, 1.0),  # walked: full length
        (True, 3.0, 0.0, 0.0),  # degenerate t_max
    ],
)
def test_time_scaling(fell, fall_time, t_max, fraction):
    # One step scoring 3 + 0.5 = 3.5, so phi = 3.5 * fraction.
    rec = GaitRecord(steps=[step(0, 0.0, 0.3)], fell=fell, fall_time=fall_time, x_fall=0.1 if fell else None,
                     distance=0.15, duration=fall_time or 0.3, t_max=t_max)
    score = dog_score(rec)
    assert score.time_fraction == pytest.approx(fraction)
    assert score.phi == pytest.approx(3.5 * fraction)


def test_profile_complete_early_counts_as_full_length():
    # The steps end at 1.2 s of a 30 s run (profile complete), no fall: time fraction 1, phi 7.8.
    rec = GaitRecord(steps=four_steps(), fell=False, fall_time=None, x_fall=None, distance=0.54, duration=1.2,
                     t_max=30.0, end_reason="profile complete")
    score = dog_score(rec)
    assert score.time_fraction == 1.0
    assert score.phi == pytest.approx(7.8)


def test_simulation_cost_adds_transport_when_walking():
    # 1e-6 * 2.5e6 = 2.5 added to sqrt(0.06).
    rec = record(four_steps(), torque_sq_integral=2.5e6)
    c = costs(rec)
    assert c.transport == pytest.approx(2.5)
    assert c.hardware == pytest.approx(math.sqrt(0.06))
    assert c.simulation == pytest.approx(math.sqrt(0.06) + 2.5)


def test_no_steps():
    rec = GaitRecord(steps=[], fell=False, fall_time=None, x_fall=None, distance=0.0, duration=5.0, t_max=5.0)
    score = dog_score(rec)
    assert score.phi == 0.0
    assert score.steps_counted == 0
    assert speed_error(rec) == 0.0
    assert costs(rec).hardware == 0.0


# --------------------------------------------------------------------------------------------- segmentation

N = 1001  # 1 kHz, 0..1 s
TOUCHDOWNS = [200, 400, 600, 800]  # leg 1, leg 0, leg 1, leg 0 touch down; leg 0 stands at the start
OPENINGS = [0, *TOUCHDOWNS]
STEP_SPEEDS = [0.2, 0.4, 0.6, 0.8]  # then 1.0 m/s after the last touch-down
HEIGHTS = [0.90, 0.91, 0.95, 0.93, 0.96]  # CoM height held within +-30 ms of each opening
PITCHES = [0.0, 0.005, -0.01, 0.02, 0.0]
PEAKS = [0.10, 0.03, 0.08, 0.12]  # swing bump amplitude; the swing foot stays >= 4 cm up in flight


def _plateaus(values: list[float]) -> np.ndarray:
    knots_i, knots_v = [], []
    for i, v in zip(OPENINGS, values, strict=True):
        knots_i += [max(i - 30, 0), i + 30]
        knots_v += [v, v]
    knots_i[0] = 0
    return np.interp(np.arange(N), knots_i, knots_v)


def _stance(i: int) -> int:
    """Leg 0 for [0, 200), leg 1 for [200, 400), ..."""
    return sum(i >= td for td in TOUCHDOWNS) % 2


def synthetic_log(*, with_contacts: bool = True, t0: float = 0.0) -> GaitLog:
    t = t0 + np.arange(N) / 1000.0
    # x: piecewise linear; at 0, 0.2, 0.4, 0.6, 0.8, 1.0 s it is 0, 0.04, 0.12, 0.24, 0.40, 0.60 m.
    x = np.interp(np.arange(N) / 1000.0, [0, 0.2, 0.4, 0.6, 0.8, 1.0], [0, 0.04, 0.12, 0.24, 0.40, 0.60])
    feet = np.zeros((2, N))
    for k, (i0, i1) in enumerate(itertools.pairwise(OPENINGS)):
        swing = 1 - _stance(i0)
        inner = np.arange(i0 + 1, i1)
        feet[swing, inner] = 0.04 + PEAKS[k] * np.sin(np.pi * (inner - i0) / (i1 - i0))
    feet[1, 0] = 0.04  # leg 1 starts in the air, so leg 0 is the stance foot at sample 0
    tail = np.arange(801, N)
    feet[1, tail] = 0.04 + 0.05 * np.sin(np.pi * (tail - 800) / 400)  # leg 1 swings to the end
    contact = None
    if with_contacts:
        stance = np.array([_stance(i) for i in range(N)])
        contact = ([int(s == 0) for s in stance], [int(s == 1) for s in stance])
    return GaitLog(
        t=t.tolist(), com_x=x.tolist(), com_z=_plateaus(HEIGHTS).tolist(), pitch=_plateaus(PITCHES).tolist(),
        foot_z=(feet[0].tolist(), feet[1].tolist()), contact=contact,
    )


PROFILE = SpeedProfile.parse("0.3x2,0.7x5")


def test_segment_steps():
    rec = segment(synthetic_log(), PROFILE, t_max=1.0)
    assert len(rec.steps) == 4
    assert [s.index for s in rec.steps] == [0, 1, 2, 3]
    assert [s.start for s in rec.steps] == pytest.approx([0.0, 0.2, 0.4, 0.6])
    assert [s.end for s in rec.steps] == pytest.approx([0.2, 0.4, 0.6, 0.8])
    assert [s.stance_leg for s in rec.steps] == [0, 1, 0, 1]
    # speed = (x(t1) - x(t0)) / 0.2: 0.04/0.2, 0.08/0.2, 0.12/0.2, 0.16/0.2.
    assert [s.speed for s in rec.steps] == pytest.approx(STEP_SPEEDS)
    assert [s.target_speed for s in rec.steps] == [0.3, 0.3, 0.7, 0.7]
    # The 20 ms windows sit inside the +-30 ms plateaus: start = value at the opening, end = the next one's.
    assert [s.com_z_start for s in rec.steps] == pytest.approx(HEIGHTS[:4])
    assert [s.com_z_end for s in rec.steps] == pytest.approx(HEIGHTS[1:])
    assert [s.pitch_start for s in rec.steps] == pytest.approx(PITCHES[:4])
    assert [s.pitch_end for s in rec.steps] == pytest.approx(PITCHES[1:])
    # Swing rise = 0.04 + peak (the bump's mid-step sample is sin(pi/2) = 1), stance foot at 0.
    assert [s.swing_rise for s in rec.steps] == pytest.approx([0.14, 0.07, 0.12, 0.16])
    assert rec.fell is False
    assert rec.fall_time is None
    assert rec.x_fall is None
    assert rec.distance == pytest.approx(0.6)
    assert rec.duration == pytest.approx(1.0)
    assert rec.t_max == 1.0
    assert rec.end_reason == "log end"


def test_segment_scores_by_hand():
    # Steps: rises 0.14 0.07 0.12 0.16 -> M1 = 3; |dz| 0.01 0.04 0.02 0.03 -> M2 = 2;
    # |dpitch| 0.005 0.015 0.03 0.02 -> M3 = 1; M4 = 0.2 + 0.4 + 0.6 + 0.8 = 2.0; phi = 8.
    rec = segment(synthetic_log(), PROFILE, t_max=1.0, torque_sq_integral=1e5)
    score = dog_score(rec)
    assert (score.m1, score.m2, score.m3) == (3.0, 2.0, 1.0)
    assert score.phi == pytest.approx(8.0)
    # Speed errors -0.1, 0.1, -0.1, 0.1 -> sqrt(0.04) = 0.2; transport 0.1.
    c = costs(rec)
    assert c.hardware == pytest.approx(0.2)
    assert c.simulation == pytest.approx(0.3)


def test_contacts_from_heights_match_the_logged_contacts():
    log = synthetic_log()
    derived = contacts_from_heights(np.asarray(log.foot_z))
    assert derived.tolist() == [list(log.contact[0]), list(log.contact[1])]
    with_contacts = segment(log, PROFILE, t_max=1.0)
    from_heights = segment(synthetic_log(with_contacts=False), PROFILE, t_max=1.0)
    assert [(s.start, s.end, s.stance_leg) for s in from_heights.steps] == [
        (s.start, s.end, s.stance_leg) for s in with_contacts.steps
    ]
    assert from_heights.model_dump() == with_contacts.model_dump()


def test_contacts_from_heights_touchdown_threshold():
    # A foot counts as down within 3 cm of the lowest height seen (here 0.01): leg 1 dips to 0.035 (< 0.04)
    # at sample 3 and takes over; leg 0 comes back to 0.02 at sample 6 and takes over again.
    feet = np.array([
        [0.01, 0.01, 0.10, 0.10, 0.10, 0.10, 0.02, 0.02],
        [0.10, 0.10, 0.10, 0.035, 0.035, 0.10, 0.10, 0.10],
    ])
    assert contacts_from_heights(feet).tolist() == [
        [1, 1, 1, 0, 0, 0, 1, 1],
        [0, 0, 0, 1, 1, 1, 0, 0],
    ]


def test_segment_time_offset():
    # A log whose clock starts at 10 s: the same steps, shifted; duration measured from the start.
    rec = segment(synthetic_log(t0=10.0), PROFILE, t_max=1.0)
    assert [s.start for s in rec.steps] == pytest.approx([10.0, 10.2, 10.4, 10.6])
    assert [s.speed for s in rec.steps] == pytest.approx(STEP_SPEEDS)
    assert [s.com_z_end for s in rec.steps] == pytest.approx(HEIGHTS[1:])
    assert rec.duration == pytest.approx(1.0)


def test_segment_fall_detected_from_com_height():
    # CoM below 0.6 m from sample 900 on: fell, fall_time 0.9 s, x_fall = x(0.9) = 0.40 + 0.1 * 1.0 = 0.5.
    log = synthetic_log()
    z = list(log.com_z)
    z[900:] = [0.5] * (N - 900)
    rec = segment(log.model_copy(update={"com_z": z}), PROFILE, t_max=5.0)
    assert rec.fell is True
    assert rec.fall_time == pytest.approx(0.9)
    assert rec.x_fall == pytest.approx(0.5)
    assert rec.duration == pytest.approx(0.9)
    assert rec.end_reason == "fall"
    assert len(rec.steps) == 4
    # phi = 8 * 0.9 / 5 = 1.44, hardware = 100 - 0.5.
    assert dog_score(rec).phi == pytest.approx(1.44)
    assert costs(rec).hardware == pytest.approx(99.5)


def test_segment_fall_flag_without_low_com():
    # Told it fell but the CoM never dropped: the fall is placed at the last sample.
    rec = segment(synthetic_log(), PROFILE, t_max=5.0, fell=True, end_reason="trunk pitched past 1 rad")
    assert rec.fell is True
    assert rec.fall_time == pytest.approx(1.0)
    assert rec.x_fall == pytest.approx(0.6)
    assert rec.end_reason == "trunk pitched past 1 rad"
    # And told it did not fall although the CoM dropped: the flag wins.
    log = synthetic_log()
    low = log.model_copy(update={"com_z": [0.5] * N})
    assert segment(low, PROFILE, t_max=5.0, fell=False).fell is False


def _broken(**changes) -> GaitLog:
    return synthetic_log().model_copy(update=changes)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"com_z": [0.9] * (N - 1)}, "column com_z has 1000 samples, but time has 1001"),
        ({"com_x": [0.0] * (N + 2)}, "column com_x has 1003 samples"),
        ({"pitch": [0.0] * 5}, "column pitch has 5 samples"),
        ({"foot_z": ([0.0] * N, [0.0] * (N - 10))}, "column foot_z[1] has 991 samples"),
        ({"pitch": [float("nan")] + [0.0] * (N - 1)}, "column pitch has NaN or infinite values"),
        ({"com_x": [0.0] * (N - 1) + [float("inf")]}, "column com_x has NaN or infinite values"),
        ({"com_z": [0.9] * 500 + [float("nan")] + [0.9] * 500}, "column com_z has NaN"),
        ({"foot_z": ([0.0] * N, [float("nan")] * N)}, "column foot_z has NaN"),
        ({"t": [float("nan")] + [i / 1000 for i in range(1, N)]}, "time must be finite and strictly increasing"),
        ({"t": [0.0] * N}, "time must be finite and strictly increasing"),
        ({"t": [i / 1000 for i in range(N)][::-1]}, "strictly increasing"),
        ({"t": [0.0, 0.001, 0.001] + [i / 1000 for i in range(3, N)]}, "strictly increasing"),
        ({"contact": ([1] * (N - 1), [0] * (N - 1))}, f"contact columns must both have {N} samples"),
    ],
)
def test_malformed_logs(changes, message):
    with pytest.raises(GaitLogError) as err:
        segment(_broken(**changes), PROFILE, t_max=1.0)
    assert message in str(err.value)


@pytest.mark.parametrize("n", [0, 1])
def test_too_short_logs(n):
    log = GaitLog(t=[0.0] * n, com_x=[0.0] * n, com_z=[0.9] * n, pitch=[0.0] * n, foot_z=([0.0] * n, [0.1] * n))
    with pytest.raises(GaitLogError, match=f"run log has {n} samples; it needs at least 2"):
        segment(log, PROFILE, t_max=1.0)


def test_ragged_contact_columns_raise_gait_log_error():
    with pytest.raises(GaitLogError, match="contact"):
        segment(_broken(contact=([1] * N, [0] * (N - 1))), PROFILE, t_max=1.0)


def test_contacts_from_heights_starts_on_the_lower_foot_when_both_are_down():
    # Both feet within the contact band at the first sample: the lower one (leg 0) is the stance foot.
    heights = np.array([[0.0, 0.0, 0.0], [0.01, 0.01, 0.01]])
    assert contacts_from_heights(heights).tolist() == [[1, 1, 1], [0, 0, 0]]


# ------------------------------------------------------------------------------------------- step rule

def chatter_log(seconds: float, period: float, speed: float) -> GaitLog:
    """The stance foot switches every ``period`` s (no lift worth the name), the CoM glides at ``speed``."""
    n = round(seconds * 1000) + 1
    t = np.arange(n) / 1000.0
    stance = (np.floor(t / period + 1e-9).astype(int)) % 2
    return GaitLog(t=t.tolist(), com_x=(speed * t).tolist(), com_z=[0.9] * n, pitch=[0.0] * n,
                   foot_z=([0.0] * n, [0.0] * n), contact=((stance == 0).astype(int).tolist(),
                                                          (stance == 1).astype(int).tolist()))


def test_chattering_log_is_no_walk():
    # 45 contact changes in 0.9 s while the CoM glides at 0.5 m/s: the old rule counted a 40-step profile
    # done in 0.8 s (cost about 0). No stance lasts 0.1 s, so there is no step, and no walk.
    log = chatter_log(0.9, 0.02, 0.5)
    rec = segment(log, SpeedProfile.parse("0.4x40"), t_max=30.0)
    assert rec.steps == []
    assert rec.fell is True
    assert rec.end_reason == "fewer than 3 steps"
    assert rec.fall_time == pytest.approx(0.9)
    assert costs(rec).hardware == pytest.approx(100 - 0.45)
    # Chattering for longer than STALL_TIME is a fall at the stall, whatever else the log says.
    rec = segment(chatter_log(3.0, 0.02, 0.5), SpeedProfile.parse("0.4x40"), t_max=30.0, fell=False)
    assert rec.fell is True
    assert rec.end_reason == "no step for 2 s"
    assert rec.fall_time == pytest.approx(STALL_TIME + 0.001)


def test_slow_alternation_is_a_walk():
    # The same log with 0.3 s stances: every touch-down (0.3, 0.6, ..., 3.0 s) counts; 0.15 m a step.
    rec = segment(chatter_log(3.0, 0.3, 0.5), SpeedProfile.parse("0.4x40"), t_max=3.0)
    assert len(rec.steps) == 10
    assert [s.duration for s in rec.steps] == pytest.approx([0.3] * 10)
    assert rec.fell is False


def test_step_counter_rule():
    c = StepCounter(SpeedProfile.parse("0.4x2,0x2"), 0.0, 0.0)
    assert c.touchdown(0.05, 0.10) is False  # the stance lasted 50 ms: chatter
    assert c.touchdown(0.12, 0.10) is False  # 70 ms since the last touch-down: still chatter
    assert c.touchdown(0.25, 0.11) is True  # 0.13 s stance, 0.11 m forward since the step began at 0
    assert (c.steps, c.last_t, c.last_x) == (1, 0.25, 0.11)
    assert c.touchdown(0.55, 0.12) is False  # lasted, but 1 cm forward on a 0.4 m/s target
    assert c.touchdown(0.70, 0.20) is True  # merged: this step ran 0.25 -> 0.70
    # Target 0 from step 2 on: stepping in place counts.
    assert c.target == 0.0
    assert c.touchdown(1.0, 0.20) is True
    assert c.stalled(3.0) is False
    assert c.stalled(3.01) is True


def test_scuff_inside_a_step_is_merged():
    # Stances of 0.3 s, but a 40 ms scuff of the swing foot at 0.15 s of the second step.
    log = chatter_log(1.5, 0.3, 0.5)
    c0, c1 = list(log.contact[0]), list(log.contact[1])
    for i in range(450, 490):  # leg 0 is the swing foot during 0.3-0.6 s
        c0[i], c1[i] = 1, 0
    rec = segment(log.model_copy(update={"contact": (c0, c1)}), SpeedProfile.parse("0.5"), t_max=1.5)
    # Touch-downs at 0.3; 0.45 (the scuff: the stance before it lasted 0.15 s, a step); 0.49 (leg 1 back
    # after 40 ms: part of the step under way); 0.6 (0.11 s after 0.49 and 0.075 m on: a step); 0.9, 1.2, 1.5.
    assert [round(s.start, 3) for s in rec.steps] == [0.0, 0.3, 0.45, 0.6, 0.9, 1.2]
