"""The study model's diagnostics (proposers/diagnostics.py) against direct computations: leave-one-out against
a refit without the point, binned slices and maps against brute force, importance on costs of known shape."""

from __future__ import annotations

import numpy as np
import pytest
from dogbo.proposers import diagnostics as diag
from dogbo.proposers import gp as gps
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.bo_proposer import BOProposer, BOSettings
from scipy.stats import qmc


def sobol_grid(n: int = 512, d: int = 3, seed: int = 0) -> GridTable:
    pts = qmc.Sobol(d, seed=seed).random(n) * 2.0 - 1.0  # the box [-1, 1]^d
    rng = np.random.default_rng(seed)
    phi = 60 * np.exp(-((pts - 0.3) ** 2).sum(1)) + rng.normal(0, 1, n)
    cols = {"steps": np.full(n, 20.0), "speed_error": rng.random(n), "transport": rng.random(n),
            "fell": (phi < 25).astype(float)}
    return GridTable(points=pts, phi=phi, metrics=np.stack([phi / 4] * 4, axis=1), lower=-np.ones(d),
                     upper=np.ones(d), columns=cols)


def observe(grid: GridTable, rows: list[int], cost: np.ndarray) -> list[Observation]:
    return [Observation(r, [float(v) for v in grid.points[r]], float(cost[r]), None) for r in rows]


@pytest.mark.parametrize("kernel, policy", [("se", "learned"), ("dog", "fixed"), ("dog_cost", "learned")])
def test_leave_one_out_is_a_refit_without_the_point(kernel, policy):
    grid = sobol_grid()
    cost = np.where(grid.phi > 25, 3 + 2 * grid.points[:, 0], 100 - grid.phi / 10)
    obs = observe(grid, list(range(0, 160, 13)), cost)
    model = BOProposer(BOSettings(kernel=kernel, hyper_policy=policy)).fit_model(grid, obs)
    loo_mean, loo_std = diag.leave_one_out(model)
    f, h = model.features, model.hypers
    for i in range(len(obs)):
        keep = np.arange(len(obs)) != i
        gp = gps.build_gp(f.train[keep], model.y_fit[keep], h)
        m, s = gps.Predictor.of(gp).at(f.train[[i]])
        expected_mean = (m[0] + model.prior_train[i]) * model.y_std + model.y_mean
        expected_std = np.sqrt(s[0] ** 2 + h.noise) * model.y_std
        assert loo_mean[i] == pytest.approx(expected_mean, rel=1e-7, abs=1e-9)
        assert loo_std[i] == pytest.approx(expected_std, rel=1e-6)
    if kernel == "dog_cost":  # its features tell fallers from walkers: without a point it still ranks them
        assert diag.spearman(diag.to_cost(loo_mean, model.log_cost), model.costs) > 0.5


def test_first_order_shares_of_an_additive_function():
    pts = qmc.Sobol(3, seed=1).random(4096)
    # Var(4 x0) = 16/12, Var(x1) = 1/12, x2 unused: shares 16/17 and 1/17, less what 20 bins smooth away.
    mean = 4 * pts[:, 0] + pts[:, 1]
    shares = diag.first_order(mean, pts, np.zeros(3), np.ones(3), bins=20)
    assert shares[0] == pytest.approx(16 / 17, abs=0.01)
    assert shares[1] == pytest.approx(1 / 17, abs=0.01)
    assert shares[2] < 0.005
    # A pure interaction has no first-order share.
    inter = diag.first_order((pts[:, 0] - 0.5) * (pts[:, 1] - 0.5), pts, np.zeros(3), np.ones(3), bins=20)
    assert inter.max() < 0.02


def test_importance_of_a_fitted_se_model_names_the_parameter_the_cost_depends_on():
    grid = sobol_grid(d=4)
    cost = 5 + 3 * grid.points[:, 2] ** 2  # only the third parameter matters
    obs = observe(grid, list(range(3, 300, 23)), cost)
    model = BOProposer(BOSettings(kernel="se", hyper_policy="learned")).fit_model(grid, obs)
    rows = np.arange(len(grid))
    pred = diag.predict(model, rows)
    shares = diag.first_order(pred.mean, grid.points, grid.lower, grid.upper, diag.bins_for(len(rows)))
    assert int(np.argmax(shares)) == 2 and shares[2] > 0.8


def test_slices_and_maps_bin_the_predictions():
    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 2, 400), rng.uniform(-1, 1, 400)
    x[:5] = 2.0  # the upper edge belongs to the last bin
    pred = diag.Predictions(rows=np.arange(400), mean=rng.uniform(0.2, 2.0, 400), std=rng.uniform(0.1, 0.3, 400))
    cut = diag.slice_of(pred, x, 0.0, 2.0, 4, log_cost=True)
    assert cut.edges == [0.0, 0.5, 1.0, 1.5, 2.0]
    for b in range(4):
        inside = (x >= 0.5 * b) & ((x < 0.5 * (b + 1)) | (b == 3))
        m, s = pred.mean[inside].mean(), pred.std[inside].mean()
        assert cut.count[b] == inside.sum()
        assert cut.mean[b] == pytest.approx(np.expm1(m))
        assert (cut.lower[b], cut.upper[b]) == pytest.approx((np.expm1(m - s), np.expm1(m + s)))
        assert cut.best[b] == pytest.approx(np.expm1(pred.mean[inside].min()))
    grid_map = diag.map_2d(pred, x, y, (0.0, 2.0), (-1.0, 1.0), 5, log_cost=False)
    assert sum(map(sum, grid_map.count)) == 400
    for r in range(5):
        for c in range(5):
            inside = (np.minimum((x / 0.4).astype(int), 4) == c) & (np.minimum(((y + 1) / 0.4).astype(int), 4) == r)
            assert grid_map.count[r][c] == inside.sum()
            if inside.any():
                assert grid_map.mean[r][c] == pytest.approx(pred.mean[inside].mean())
                assert grid_map.best[r][c] == pytest.approx(pred.mean[inside].min())
            else:
                assert grid_map.mean[r][c] is None and grid_map.best[r][c] is None


def test_an_empty_cell_is_null_not_a_made_up_value():
    pred = diag.Predictions(rows=np.arange(3), mean=np.array([1.0, 2.0, 3.0]), std=np.ones(3))
    grid_map = diag.map_2d(pred, np.array([0.1, 0.2, 0.9]), np.array([0.1, 0.1, 0.9]), (0, 1), (0, 1), 2, False)
    assert grid_map.count == [[2, 0], [0, 1]]
    assert grid_map.mean == [[1.5, None], [None, 3.0]] and grid_map.best == [[1.0, None], [None, 3.0]]


def test_predicted_costs_stay_within_what_a_cost_can_be():
    # A GP's mean far from its trials: 1,596 on a map, 1e4 on a slice, -3 below a perfect walk.
    for log_cost, raw in ((False, np.array([-3.0, 4.0, 1596.0, 1e4])),
                          (True, np.log1p(np.array([0.0, 4.0, 1596.0, 1e4])) - np.array([0.5, 0, 0, 0]))):
        bounded = diag.clamp(raw, log_cost)
        costs = diag.to_cost(bounded, log_cost)
        assert costs == pytest.approx([0.0, 4.0, 100.0, 100.0])
        # A band's ends too: one std either side of 100 stays within [0, 100].
        assert diag.to_cost(bounded + 5.0, log_cost).max() == 100.0
        assert diag.to_cost(bounded - 5.0, log_cost).min() == 0.0


def test_the_leave_one_out_check_says_in_a_line_whether_to_trust_the_model():
    from dogbo.studies.diagnostics import TRUST_MIN_SPEARMAN, TRUST_MIN_TRIALS, loo_summary

    observed = np.array([5.0, 4.0, 90.0, 3.0, 60.0, 4.5])
    few = loo_summary(observed[:4], observed[:4])
    assert not few.trustworthy and TRUST_MIN_TRIALS == 5
    assert few.verdict.startswith("not trustworthy yet: 4 scored trials")
    good = loo_summary(observed + 0.1, observed)  # ranked exactly as the robot did
    assert good.trustworthy and good.verdict.startswith("trustworthy") and good.spearman == pytest.approx(1.0)
    poor = loo_summary(observed[::-1].copy(), observed)
    assert not poor.trustworthy and poor.spearman < TRUST_MIN_SPEARMAN and "ranks the trials" in poor.verdict
