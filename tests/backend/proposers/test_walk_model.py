"""The walk model (proposers.walk_model) and the risk-limited proposals built on it, without a server."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.registry import get_proposer
from dogbo.proposers.walk_model import (
    CALIBRATION_PRIOR_MEAN,
    LENGTHSCALE_PER_SQRT_DIM,
    NEIGHBOUR_OFFSET_PRIOR_MEAN,
    ORIGIN_PRIOR_STD,
    PRIOR_STRENGTH,
    ROBOT_FACTOR_STRENGTH,
    TRIAL_RUNS_MAX,
    TRIAL_RUNS_PRIOR_MEAN,
    TRIAL_RUNS_STRENGTH,
    NeighbourOffset,
    WalkModel,
    calibrate,
    fold_preview,
    origin_offset,
)


def robust_grid(points: list[float], nominal_walked: list[bool], variants_walked: list[int], k: int = 8,
                phi: list[float] | None = None) -> GridTable:
    """A 1-D robust table over the box [0, 1]."""
    n = len(points)
    phi = phi if phi is not None else [50.0 if w else 0.0 for w in nominal_walked]
    table = {"points": np.array(points, dtype=float).reshape(n, 1), "phi": np.array(phi),
             **{m: np.zeros(n) for m in ("m1", "m2", "m3", "m4")}, "duration": np.full(n, 5.0),
             "fell": np.array([0.0 if w else 1.0 for w in nominal_walked]),
             "variants": np.full(n, float(k)), "variants_walked": np.array(variants_walked, dtype=float),
             "phi_spread": np.zeros(n), "phi_low": np.array(phi)}
    return GridTable.from_arrays(table, np.array([0.0]), np.array([1.0]), 5.0)


def test_before_any_trial_it_is_the_tables_share_of_walking_runs():
    grid = robust_grid([0.1, 0.5, 0.9], [True, True, False], [8, 3, 0])
    p = WalkModel.fit(grid, []).probability(np.arange(3))
    # (walked runs + 1/2) / (runs + 1), runs = nominal + 8 variants
    assert p == pytest.approx([(9 + 0.5) / 10, (4 + 0.5) / 10, 0.5 / 10])


def test_an_off_grid_walker_and_faller_update_a_candidate_as_computed_by_hand():
    """Off-grid trials (a baseline, a neighbour) do not recalibrate a robust table: only the distance-weighted
    counts change the candidate's probability."""
    grid = robust_grid([0.1, 0.5, 0.9], [True, True, False], [8, 3, 0])
    obs = [Observation(None, [0.2], 4.0, None, {"fell": 0.0, "phi": 40.0}),
           Observation(None, [0.45], 97.0, None, {"fell": 0.0, "phi": 40.0})]
    grid, obs = grid.with_observed_rows(obs)
    model = WalkModel.fit(grid, obs)
    assert np.allclose(model.theta, CALIBRATION_PRIOR_MEAN)
    ell = LENGTHSCALE_PER_SQRT_DIM * 1.0
    w_walk, w_fall = math.exp(-(0.5 - 0.2) ** 2 / (2 * ell**2)), math.exp(-(0.5 - 0.45) ** 2 / (2 * ell**2))
    # Each off-grid row (a nominal walker, no variants) expected (1 + 1/2) / 2 = 0.75; one of the two walked.
    rho = (1 + ROBOT_FACTOR_STRENGTH) / (2 * 0.75 + ROBOT_FACTOR_STRENGTH)
    assert model.robot_factor == pytest.approx(rho, rel=1e-12)
    expected = (PRIOR_STRENGTH * rho * 0.45 + w_walk) / (PRIOR_STRENGTH + w_walk + w_fall)
    assert model.probability(np.array([1]))[0] == pytest.approx(expected, rel=1e-9)
    card = model.describe(1, 0.9)
    assert card["probability"] == pytest.approx(expected, rel=1e-9)
    assert card["over_limit"] is True and card["table"] == {"walked": 4, "runs": 9}
    assert "nearby robot trials" in card["reason"]


def test_a_fall_next_to_a_candidate_lowers_it_more_than_one_far_away():
    grid = robust_grid([0.1, 0.12, 0.9], [True, True, True], [8, 8, 8])
    before = WalkModel.fit(grid, []).probability(np.array([1, 2]))
    model = WalkModel.fit(grid, [Observation(0, [0.1], 96.0, None)])
    after = model.probability(np.array([1, 2]))
    assert before[0] == before[1] == pytest.approx(0.95)
    assert after[0] < 0.45  # the neighbour of the fall: more than halved
    assert after[0] < after[1] < before[1]  # far away only the recalibration and the robot factor lower it
    a, b = model.theta
    recalibrated = 1 / (1 + math.exp(-(a + b * math.log(0.95 / 0.05))))
    rho = ROBOT_FACTOR_STRENGTH / (recalibrated + ROBOT_FACTOR_STRENGTH)  # no walk, one fall expected to walk
    assert after[1] == pytest.approx(rho * recalibrated, rel=1e-9)
    assert 0.65 < after[1] < 0.75  # one fall where the table said 95%: the whole table is doubted


def test_a_robot_that_falls_where_every_run_walked_lowers_the_whole_table_by_its_walk_rate():
    """The robot factor: falls on controllers that walked on all nine runs, which a logit offset barely moves, lower
    every simulated estimate by (W + S) / (E + S); walks as predicted keep it at 1."""
    grid = robust_grid([0.05, 0.3, 0.55, 0.95], [True] * 4, [8] * 4)
    walks = [Observation(0, [0.05], 4.0, None), Observation(1, [0.3], 4.2, None)]
    assert WalkModel.fit(grid, walks).robot_factor == 1.0
    falls = [Observation(0, [0.05], 96.0, None), Observation(1, [0.3], 95.0, None), Observation(2, [0.55], 4.5, None)]
    model = WalkModel.fit(grid, falls)
    a, b = model.theta
    each = 1 / (1 + math.exp(-(a + b * math.log(0.95 / 0.05))))
    rho = (1 + ROBOT_FACTOR_STRENGTH) / (3 * each + ROBOT_FACTOR_STRENGTH)
    assert model.robot_factor == pytest.approx(rho, rel=1e-12)
    far = model.probability(np.array([3]))[0]  # 0.4 from the nearest trial: the nearby term is small there
    assert far < 0.8 < WalkModel.fit(grid, []).probability(np.array([3]))[0]
    card = model.describe(3, 0.9)
    assert card["robot_factor"] == pytest.approx(rho) and card["over_limit"] is True
    assert f"x {rho:.2f}" in card["reason"]


def test_calibration_is_the_posterior_mode():
    prior_p = np.array([0.95, 0.95, 0.95, 0.45])
    walked = np.array([0.0, 0.0, 1.0, 0.0])
    a, b = calibrate(prior_p, walked)
    logit = np.log(prior_p / (1 - prior_p))
    p = 1 / (1 + np.exp(-(a + b * logit)))
    grad = np.array([np.sum(walked - p), np.sum((walked - p) * logit)])
    grad -= np.array([a / 0.5**2, (b - 1.0) / 0.25**2])
    assert np.abs(grad).max() < 1e-8
    assert a < 0  # two falls of 95% points: the robot is harder than the table


def test_a_kinds_offset_is_the_posterior_mode_of_its_trials_offered_probabilities():
    offered, walked = np.array([0.95, 0.9, 0.8, 0.6]), np.array([0.0, 1.0, 0.0, 1.0])
    for mean in (0.0, NEIGHBOUR_OFFSET_PRIOR_MEAN):
        c = origin_offset(offered, walked, mean)
        p = 1 / (1 + np.exp(-(c + np.log(offered / (1 - offered)))))
        assert abs(np.sum(walked - p) - (c - mean) / ORIGIN_PRIOR_STD**2) < 1e-9  # the mode's equation
        assert c < mean  # two falls where 3.25 walks were offered
    assert origin_offset([], []) == NEIGHBOUR_OFFSET_PRIOR_MEAN  # no neighbour trial yet: the prior's
    assert origin_offset([0.8] * 5, [True] * 5, 0.0) > 0  # walking more often than offered raises them
    # The search's trials by their origin; none without an offered P.
    obs = [Observation(None, [0.5], 90.0, None, origin="neighbourhood", p_walk=0.9),
           Observation(3, [0.2], 4.0, None, origin="bo", p_walk=0.8),
           Observation(None, [0.4], 4.0, None, origin="neighbourhood", p_walk=None)]
    record = NeighbourOffset.of(obs)
    assert (record.offered, record.walks, record.offset) == ((0.9,), 0, origin_offset([0.9], [False]))


def test_the_preview_counts_as_one_more_run_at_the_point():
    grid = robust_grid([0.1, 0.5], [True, True], [8, 8])
    card = WalkModel.fit(grid, []).describe(1, 0.9)
    fell = fold_preview(card, [False])
    assert fell["probability"] == pytest.approx((PRIOR_STRENGTH * 0.95 + 0.0) / (PRIOR_STRENGTH + 1.0))
    assert fell["probability_before_preview"] == pytest.approx(0.95)
    assert fell["preview"] == "fell" and fell["over_limit"] is True
    walked = fold_preview(card, [True])["probability"]
    assert walked == pytest.approx((PRIOR_STRENGTH * 0.95 + 1.0) / (PRIOR_STRENGTH + 1))


def _sig(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


def test_a_robust_preview_replaces_the_tables_estimate_by_its_own_calibrated_share():
    grid = robust_grid([0.1, 0.5], [True, True], [8, 8])
    card = WalkModel.fit(grid, []).describe(1, 0.9)
    c, e = TRIAL_RUNS_PRIOR_MEAN
    # 4 of the 9 runs of the trial's own profile walked (the nominal run among them): q = 4.5 / 10
    four = fold_preview(card, [True, True, True, True, False, False, False, False, False])
    assert four["probability"] == pytest.approx(_sig(c + e * math.log(0.45 / 0.55)))  # no nearby trials
    assert four["probability"] < 0.9 and four["over_limit"] is True and four["preview"] == "walked"
    assert four["trial_runs"] == {"walked": 4, "of": 9} and "walked on 4 of 9" in four["reason"]
    six = fold_preview(card, [False] + [True] * 6 + [False] * 2)  # the nominal run fell, 6 of 9 walked
    assert six["probability"] == pytest.approx(_sig(c + e * math.log(0.65 / 0.35))) and six["probability"] > 0.9
    assert six["preview"] == "fell" and six["over_limit"] is False
    assert fold_preview(card, [True] * 9)["probability"] == pytest.approx(TRIAL_RUNS_MAX)  # no more than that
    # A fall nearby counts against it as one robot trial at the point against TRIAL_RUNS_STRENGTH.
    near = WalkModel.fit(grid, [Observation(0, [0.5], 90.0, None)]).describe(1, 0.9)
    folded = fold_preview(near, [False] + [True] * 6 + [False] * 2)
    w, p6 = near["nearby"]["fell"], _sig(near["trial_calibration"][0] + near["trial_calibration"][1]
                                         * math.log(0.65 / 0.35))
    p6 *= near["robot_factor"]  # the fall, predicted at 95%, lowers every simulated estimate too
    assert w == pytest.approx(1.0) and near["robot_factor"] == pytest.approx(
        ROBOT_FACTOR_STRENGTH / (near["calibrated"] / near["robot_factor"] + ROBOT_FACTOR_STRENGTH))
    assert folded["probability"] == pytest.approx(TRIAL_RUNS_STRENGTH * p6 / (TRIAL_RUNS_STRENGTH + w))


def test_falls_of_controllers_whose_trial_runs_walked_lower_that_calibration():
    grid = robust_grid([0.1, 0.5, 0.9], [True, True, True], [8, 8, 8])
    runs = [True] * 7 + [False] * 2
    before = fold_preview(WalkModel.fit(grid, []).describe(2, 0.9), runs)["probability"]
    # Two robot falls of controllers whose preview walked on 7 of 9 runs: this robot is weaker than the variants.
    falls = [Observation(0, [0.1], 95.0, None, trial_runs=(7, 9)), Observation(1, [0.5], 95.0, None, trial_runs=(7, 9))]
    model = WalkModel.fit(grid, falls)
    assert model.trial_theta[0] < TRIAL_RUNS_PRIOR_MEAN[0] - 0.5
    card = model.describe(2, 0.9)
    after = fold_preview({**card, "nearby": {"walked": 0.0, "fell": 0.0}}, runs)["probability"]  # calibration alone
    assert after < before - 0.05
    # Without trial runs the same falls leave that calibration at its prior.
    plain = WalkModel.fit(grid, [Observation(0, [0.1], 95.0, None), Observation(1, [0.5], 95.0, None)])
    assert plain.trial_theta == pytest.approx(TRIAL_RUNS_PRIOR_MEAN)


def test_with_a_risk_limit_a_proposal_under_it_is_offered_only_when_none_meets_it():
    # Row 0 has the best phi but walked on 2 of 8 variants; row 1 walked on all of them.
    grid = robust_grid([0.1, 0.5, 0.9], [True, True, True], [2, 8, 3], phi=[90.0, 40.0, 60.0])
    cands = np.arange(3)
    (free,) = get_proposer("dog_cost").propose(grid, cands, [], [], 1, np.random.default_rng(0))
    assert free.grid_index == 0 and free.seen["walk"]["over_limit"] is False  # no limit: the best phi
    (safe,) = get_proposer("dog_cost", fall_risk=0.1).propose(grid, cands, [], [], 1, np.random.default_rng(0))
    assert safe.grid_index == 1
    assert safe.seen["walk"]["probability"] >= 0.9 and safe.seen["walk"]["over_limit"] is False
    (left,) = get_proposer("dog_cost", fall_risk=0.1).propose(grid, np.array([0, 2]), [], [], 1,
                                                               np.random.default_rng(0))
    assert left.grid_index == 2  # the likeliest walker of those left, under the limit, and it says so
    assert left.seen["walk"]["over_limit"] is True and left.seen["walk"]["probability"] < 0.9
    assert "fall risk" in left.seen["why"]


def test_bo_proposals_stay_within_the_limit_after_walkers_and_falls():
    rng = np.random.default_rng(3)
    n = 400
    x = rng.random(n)
    share = rng.integers(0, 9, n)
    grid = robust_grid(list(x), [True] * n, list(share), phi=list(20 + 60 * rng.random(n)))
    obs = [Observation(int(i), [float(x[i])], c, None) for i, c in ((0, 96.0), (1, 5.0), (2, 4.5), (3, 97.0))]
    cands = np.arange(4, n)
    proposer = get_proposer("dog_cost", fall_risk=0.1)
    made = proposer.propose(grid, cands, obs, [], 3, np.random.default_rng(0))
    model = WalkModel.fit(grid, obs)
    assert len(made) == 3 and all(p.origin == "bo" for p in made)
    for p in made:
        assert model.probability(np.array([p.grid_index]))[0] >= 0.9
        assert p.seen["walk"]["over_limit"] is False
