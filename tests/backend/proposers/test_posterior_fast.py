"""The proposer's fast posterior (float32 screen, float64 where it decides the pick) against a float64 reference
written out here on its own: the same picks, ties and random draws included, and posteriors that agree."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dogbo.proposers import acquisition
from dogbo.proposers import gp as gps
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.bo_proposer import BOProposer, BOSettings, pick, standardize
from dogbo.proposers.kernels import get_kernel
from scipy.linalg import cho_factor, cho_solve
from scipy.stats import qmc

KERNELS = ("dog", "dog_adjusted", "dog_cost", "dog_ard", "se")


def realistic_grid(n: int = 16384, d: int = 9, seed: int = 0) -> tuple[GridTable, np.ndarray]:
    """phi a bump over the box with noise; above 40 a controller walks (cost a few units, lower the higher
    its phi), below it falls (cost near 100); the grid file's other columns as the service keeps them."""
    pts = qmc.Sobol(d, seed=seed).random(n)
    rng = np.random.default_rng(seed)
    centre = rng.random(d)
    phi = 100 * np.exp(-((pts - centre) ** 2).sum(1) / 0.3) + rng.normal(0, 1, n)
    walks = phi > 40
    cost = np.where(walks, 10 - phi / 10 + rng.normal(0, 0.5, n), 100 - phi / 20 - rng.random(n))
    table = {"points": pts, "phi": phi, "duration": np.where(walks, 5.0, rng.uniform(0.2, 5.0, n)),
             "fell": (~walks).astype(float), "steps": rng.integers(1, 25, n).astype(float),
             "speed_error": rng.uniform(0.2, 3.0, n), "transport": rng.uniform(0.2, 2.0, n),
             **{m: phi / 4 + rng.normal(0, 1, n) for m in ("m1", "m2", "m3", "m4")}}
    return GridTable.from_arrays(table, np.zeros(d), np.ones(d), 5.0), cost


def observed(grid: GridTable, cost: np.ndarray, count: int, seed: int = 1) -> list[Observation]:
    """A study part-way: half of the rows from the top of phi (walkers, mostly), half anywhere (falls)."""
    rng = np.random.default_rng(seed)
    top = np.argsort(grid.phi)[-200:]
    rows = np.concatenate([rng.choice(top, count // 2, replace=False),
                           rng.choice(len(cost), count - count // 2, replace=False)])
    rows = np.unique(rows)
    return [Observation(int(r), grid.points[r].tolist(), float(cost[r]), float(grid.phi[r]) * 0.8 + rng.normal(0, 5))
            for r in rows]


def reference_posterior(x_train: np.ndarray, y: np.ndarray, hypers: gps.Hypers,
                        x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance in float64 by the textbook formulas: distances per dimension, a Cholesky solve."""
    ls = np.asarray(hypers.lengthscale)

    def kernel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d2 = sum(((a[:, None, j] - b[None, :, j]) / ls[j]) ** 2 for j in range(a.shape[1]))
        return hypers.outputscale * np.exp(-0.5 * d2)

    factor = cho_factor(kernel(x_train, x_train) + hypers.noise * np.eye(len(x_train)), lower=True)
    k = kernel(x, x_train)
    mean = hypers.mean + k @ cho_solve(factor, y - hypers.mean)
    var = hypers.outputscale - np.einsum("ij,ji->i", k, cho_solve(factor, k.T))
    return mean, var


def reference_values(kernel: str, grid: GridTable, candidates: np.ndarray, obs: list[Observation],
                     hypers: gps.Hypers) -> tuple[np.ndarray, np.ndarray, float, float]:
    """log-EI on every candidate as the proposer defines it, from ``reference_posterior``."""
    model = get_kernel(kernel)
    f = model.features(grid, obs)
    costs = np.array([o.cost for o in obs])
    y, y_mean, y_std = standardize(np.log1p(costs) if model.log_cost else costs)
    prior = model.prior_mean(f.grid[candidates])
    mean, var = reference_posterior(f.train, y - model.prior_mean(f.train), hypers, f.grid[candidates])
    std = np.sqrt(np.maximum(var, 1e-12))
    return acquisition.log_ei(mean + prior, std, float(y.min())), mean + prior, y_mean, y_std


def hypers_seen(seen: dict) -> gps.Hypers:
    h = seen["hypers"]
    return gps.Hypers(tuple(h["lengthscale"]), h["outputscale"], h["noise"], h["mean"])


@pytest.mark.parametrize("count", [12, 40])
@pytest.mark.parametrize("kernel", KERNELS)
def test_the_pick_is_the_float64_references(kernel: str, count: int):
    grid, cost = realistic_grid()
    obs = observed(grid, cost, count)
    candidates = np.setdiff1d(np.arange(len(cost)), [o.grid_index for o in obs])
    (p,) = BOProposer(BOSettings(kernel=kernel)).propose(grid, candidates, obs, [], 1, np.random.default_rng(3))
    assert p.origin == "bo" and p.seen["fitted"]
    values, mean, y_mean, y_std = reference_values(kernel, grid, candidates, obs, hypers_seen(p.seen))
    i = pick(values, np.random.default_rng(3))
    assert p.grid_index == candidates[i]
    assert p.seen["value"] == pytest.approx(values[i], rel=1e-9, abs=1e-9)
    if not get_kernel(kernel).log_cost:
        assert p.seen["mean"] == pytest.approx(mean[i] * y_std + y_mean, rel=1e-9, abs=1e-9)


def test_exact_ties_are_drawn_from_the_same_set_as_in_float64():
    # 150 more rows with the phi of the row the DoG kernel picks: the same feature, the same score.
    grid, cost = realistic_grid()
    obs = observed(grid, cost, 40)
    taken = [o.grid_index for o in obs]
    candidates = np.setdiff1d(np.arange(len(cost)), taken)
    (first,) = BOProposer(BOSettings(kernel="dog")).propose(grid, candidates, obs, [], 1, np.random.default_rng(0))
    phi = grid.phi.copy()
    twins = np.random.default_rng(5).choice(np.setdiff1d(candidates, [first.grid_index]), 150, replace=False)
    phi[twins] = phi[first.grid_index]
    tied = GridTable(grid.points, phi, grid.metrics, grid.lower, grid.upper, grid.columns, grid.seconds)
    picks = []
    for seed in range(6):
        (p,) = BOProposer(BOSettings(kernel="dog")).propose(tied, candidates, obs, [], 1, np.random.default_rng(seed))
        values, *_ = reference_values("dog", tied, candidates, obs, hypers_seen(p.seen))
        assert p.grid_index == candidates[pick(values, np.random.default_rng(seed))]
        again = BOProposer(BOSettings(kernel="dog")).propose(tied, candidates, obs, [], 1, np.random.default_rng(seed))
        assert again[0].grid_index == p.grid_index
        picks.append(p.grid_index)
    assert set(picks) <= {first.grid_index, *twins.tolist()}
    assert len(set(picks)) > 1  # a tie of 151, drawn at random: six seeds do not all draw the same


def fitted_gps() -> list[tuple[str, object, np.ndarray]]:
    """GPs as studies fit them (the realistic grid, 12 and 40 trials) and two hard ones: noise at its lower
    bound, a large outputscale, short length scales, near-repeated inputs, and points far from every input."""
    grid, cost = realistic_grid()
    out = []
    for count in (12, 40):
        obs = observed(grid, cost, count)
        for kernel in ("dog", "dog_adjusted"):
            f = get_kernel(kernel).features(grid, obs)
            y, _, _ = standardize(np.array([o.cost for o in obs]))
            gp = gps.build_gp(f.train, y, BOSettings(kernel=kernel).default_hypers(f.dim))
            assert gps.fit(gp) is None
            out.append((f"{kernel}-{count}", gp, f.grid))
    rng = np.random.default_rng(0)
    for dim, ls in ((1, 0.05), (3, 0.01)):
        x = rng.random((45, dim))
        x = np.vstack([x, x[:5] + 1e-4])  # K's condition number about 1e7
        gp = gps.build_gp(x, rng.normal(size=50), gps.Hypers((ls,) * dim, 19.0, 1e-6, 0.3))
        out.append((f"hard-{dim}d", gp, np.vstack([rng.random((6000, dim)), 3 * rng.random((50, dim))])))
    return out


def test_the_posterior_matches_the_reference_and_the_screen_stays_within_its_bounds():
    for name, gp, x in fitted_gps():
        hypers = gps.hypers_of(gp)
        ref_mean, ref_var = reference_posterior(gp.train_inputs[0].numpy(), gp.train_targets.numpy(), hypers, x)
        pred = gps.Predictor.of(gp)
        mean, std = pred.at(x)
        s2 = hypers.outputscale
        hard = name.startswith("hard")
        # float64: the textbook numbers to 1e-9 of the prior's scale (1e-6 where K's condition is 1e7).
        tol = 1e-6 if hard else 1e-9
        assert np.abs(mean - ref_mean).max() <= tol * max(1.0, float(np.abs(ref_mean).max())), name
        assert np.abs(std**2 - np.maximum(ref_var, 1e-12)).max() <= tol * s2, name
        s_mean, s_var, mean_error, var_error = pred.screen(x)
        assert np.all(np.abs(s_mean - mean) <= mean_error), name
        assert np.all(np.abs(s_var - std**2) <= var_error + 1e-12), name  # std is floored at 1e-6
        if not hard:
            # float32 on a study's GP (noise about 1e-4, so K^-1 amplifies rounding): the mean to 2e-4 and the
            # variance to 1e-5 s^2 (standardized cost); the bounds, worst cases, about 10-1000 times that.
            assert np.abs(s_mean - mean).max() < 2e-4 and np.abs(s_var - std**2).max() < 1e-5 * s2, name
            assert np.median(mean_error) < 1e-2 and np.median(var_error) < 1e-2 * s2, name


def test_a_floored_kernel_changes_nothing_float64_can_see():
    # Points hundreds of length scales away: k underflows; the floor makes it e^-300 (or e^-25 in float32).
    gp = gps.build_gp(np.array([[0.0], [0.1]]), np.array([1.0, -1.0]), gps.Hypers((0.01,), 1.0, 0.01))
    pred = gps.Predictor.of(gp)
    mean, std = pred.at(np.array([[0.0], [5.0], [50.0]]))
    assert mean[1:] == pytest.approx([0.0, 0.0], abs=1e-100) and std[1:] == pytest.approx([1.0, 1.0], abs=1e-12)
    assert mean[0] == pytest.approx(1.0 / 1.01, rel=1e-12)  # k(x, x) / (k(x, x) + noise) * y, the other far
    s_mean, s_var, mean_error, var_error = pred.screen(np.array([[5.0]]))
    assert abs(s_mean[0]) <= mean_error[0] < 1e-9 and abs(s_var[0] - 1.0) <= var_error[0] < 1e-5
    assert math.isfinite(float(s_var[0]))
