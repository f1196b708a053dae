"""The floor of a new controller and the best walker run again in its place (proposers.repeat), and the walk model
counting a controller run again once (walk_model.distinct)."""

from __future__ import annotations

import numpy as np
import pytest
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.repeat import NEW_CONTROLLER_FLOOR, RISK_MULTIPLE, best_walker, floor, under_floor
from dogbo.proposers.walk_model import WalkModel, distinct


def test_the_best_walker_is_the_cheapest_controller_that_never_fell():
    a, b, c = [0.1, 0.2], [0.3, 0.4], [0.5, 0.6]
    # b is cheapest once, but fell when it was run again; a walked twice, c once at a higher cost.
    assert best_walker([a, b, c, b, a], [6.0, 4.0, 7.0, 93.0, 5.5]) == 4
    assert best_walker([a, b], [91.0, 88.0]) is None
    assert best_walker([], []) is None


@pytest.mark.parametrize("probability, limit, under", [
    # the default 10% fall risk: new controllers down to a 20% risk
    (0.79, 0.9, True), (0.8, 0.9, False), (0.85, 0.9, False),
    # a 25% risk: down to 50%, no lower (more likely to fall than to walk)
    (0.49, 0.75, True), (0.5, 0.75, False), (0.45, 0.6, True), (0.55, 0.6, False),
    # an operator who takes a 70% fall risk gets new controllers down to 30%: the floor never exceeds the limit
    (0.35, 0.3, False), (0.25, 0.3, True),
])
def test_a_new_controller_is_under_the_floor_past_twice_the_risk_below_half_or_below_the_limit(probability, limit,
                                                                                                under):
    assert floor(0.9) == pytest.approx(1 - RISK_MULTIPLE * 0.1) == pytest.approx(0.8)
    assert floor(0.75) == floor(0.6) == NEW_CONTROLLER_FLOOR == 0.5 and floor(0.3) == 0.3
    assert floor(0.99) == pytest.approx(0.98)
    assert under_floor({"probability": probability, "limit": limit}) is under


def test_without_a_limit_or_a_probability_nothing_is_under_the_floor():
    assert not under_floor(None) and not under_floor({"probability": 0.01, "limit": None})
    assert not under_floor({"probability": None, "limit": 0.9})


def _grid() -> GridTable:
    points = np.array([[0.1, 0.1], [0.15, 0.1], [0.9, 0.9], [0.5, 0.5]])
    table = {"points": points, "phi": np.array([50.0, 40.0, 30.0, 20.0]), "duration": np.full(4, 5.0),
             "fell": np.zeros(4), "variants": np.full(4, 8.0), "variants_walked": np.array([8.0, 6.0, 4.0, 8.0]),
             **{m: np.ones(4) for m in ("m1", "m2", "m3", "m4")}}
    return GridTable.from_arrays(table, np.zeros(2), np.ones(2), 5.0)


def test_a_controller_run_again_counts_once_in_the_walk_model_with_the_share_that_walked():
    grid = _grid()
    walker = Observation(0, [0.1, 0.1], 5.0, None)
    faller = Observation(2, [0.9, 0.9], 92.0, None)
    again = Observation(0, [0.1, 0.1], 5.1, None, origin="repeat")
    kept, walked = distinct([walker, faller, again, again])
    assert kept == [walker, faller] and walked.tolist() == [1.0, 0.0]
    once, thrice = WalkModel.fit(grid, [walker, faller]), WalkModel.fit(grid, [walker, faller, again, again])
    np.testing.assert_allclose(thrice.theta, once.theta)
    assert thrice.robot_factor == once.robot_factor
    np.testing.assert_allclose(thrice.probability(np.array([1, 3])), once.probability(np.array([1, 3])))
    # Run again and fell: half its runs walked; the point next to it is less likely to walk than after one walk.
    fell_again = Observation(0, [0.1, 0.1], 95.0, None, origin="repeat")
    _, shares = distinct([walker, faller, fell_again])
    assert shares.tolist() == [0.5, 0.0]
    half = WalkModel.fit(grid, [walker, faller, fell_again])
    assert half.probability(np.array([1]))[0] < once.probability(np.array([1]))[0]
