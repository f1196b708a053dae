"""Kernels against hand computations, the proposer's invariants, and DoG against SE on a synthetic
landscape where phi predicts the cost."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import torch
from botorch.acquisition import LogExpectedImprovement
from botorch.fit import fit_gpytorch_mll
from dogbo.proposers import acquisition
from dogbo.proposers import features as feats
from dogbo.proposers import gp as gps
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.bo_proposer import WALKING_COST, BOProposer, BOSettings
from dogbo.proposers.kernels import get_kernel
from dogbo.proposers.neighbourhood import Neighbourhood, local_proposal
from dogbo.proposers.neighbourhood import propose as neighbourhood_propose
from dogbo.proposers.registry import get_proposer
from gpytorch.mlls import ExactMarginalLogLikelihood
from scipy.stats import qmc


def tiny_grid() -> GridTable:
    # Three 2-D points; phi -20 (clipped to -10), 10, 90; metrics chosen so each column has its own range.
    return GridTable(points=np.array([[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]]), phi=np.array([-20.0, 10.0, 90.0]),
                     metrics=np.array([[0.0, 1.0, 0.0, -1.0], [2.0, 1.5, 4.0, 0.0], [4.0, 3.0, 8.0, 1.0]]),
                     lower=np.array([0.0, 0.0]), upper=np.array([2.0, 4.0]))


def kernel_value(dim: int, a: np.ndarray, b: np.ndarray, lengthscale: tuple[float, ...], outputscale: float) -> float:
    gp = gps.build_gp(np.zeros((1, dim)), np.zeros(1), gps.Hypers(lengthscale, outputscale, 0.01))
    k = gp.covar_module(torch.tensor(a[None, :], dtype=gps.DTYPE), torch.tensor(b[None, :], dtype=gps.DTYPE))
    return float(k.to_dense().detach()[0, 0])


def synthetic(seed: int, n: int = 1024, d: int = 6) -> tuple[GridTable, np.ndarray]:
    """phi is a bump around a hidden centre; controllers with phi > 40 "walk" and cost less the higher
    their phi, the others "fall" (cost near 100). The best point is the one with the largest phi."""
    pts = qmc.Sobol(d, seed=seed).random(n)
    rng = np.random.default_rng(seed)
    centre = rng.random(d)
    phi = 100 * np.exp(-((pts - centre) ** 2).sum(1) / 0.15) + rng.normal(0, 1, n)
    cost = np.where(phi > 40, 10 - phi / 10, 100 - phi / 20)
    return GridTable(points=pts, phi=phi, metrics=np.stack([phi / 4] * 4, axis=1), lower=np.zeros(d),
                     upper=np.ones(d)), cost


def run_bo(kernel: str, grid: GridTable, cost: np.ndarray, seed: int, budget: int) -> list[int]:
    proposer = get_proposer(kernel)
    candidates, obs, rows = np.arange(len(cost)), [], []
    for t in range(budget):
        (p,) = proposer.propose(grid, candidates, obs, [], 1, np.random.default_rng([seed, t]))
        rows.append(p.grid_index)
        candidates = candidates[candidates != p.grid_index]
        obs.append(Observation(p.grid_index, p.params, float(cost[p.grid_index]), None))
    return rows


# --------------------------------------------------------------------------------------------------- kernels

def test_se_kernel_matches_the_formula():
    a, b = np.array([0.1, 0.5, 0.9]), np.array([0.3, 0.2, 0.9])
    ls, s2 = (0.2, 0.5, 1.0), 1.7
    expected = s2 * math.exp(-((0.2 / 0.2) ** 2 + (0.3 / 0.5) ** 2) / 2)
    assert kernel_value(3, a, b, ls, s2) == pytest.approx(expected, rel=1e-9)


def test_se_features_are_the_parameters_normalized_by_the_safe_box():
    g = tiny_grid()
    obs = [Observation(None, [1.0, 1.0], 50.0, None)]
    f = get_kernel("se").features(g, obs)
    assert np.allclose(f.grid, [[0, 0], [0.5, 0.5], [1, 1]])
    assert np.allclose(f.train, [[0.5, 0.25]])  # off the grid: its own parameters, not the nearest row's


def test_dog_kernel_is_se_on_scaled_phi():
    g = tiny_grid()
    f = get_kernel("dog").features(g, [Observation(1, [1.0, 2.0], 90.0, None)])
    # phi clipped at -10, then scaled by the grid's range -10..90.
    assert np.allclose(f.grid[:, 0], [0.0, 0.2, 1.0]) and np.allclose(f.train, [[0.2]])
    k = kernel_value(1, f.grid[1], f.grid[2], (0.2,), 1.0)
    assert k == pytest.approx(math.exp(-((1.0 - 0.2) ** 2) / (2 * 0.2**2)), rel=1e-9)
    # An off-grid trial takes the phi of its nearest row.
    f2 = get_kernel("dog").features(g, [Observation(None, [1.9, 3.7], 5.0, None)])
    assert np.allclose(f2.train, [[1.0]])


def test_dog_ard_features_are_the_per_metric_sums_each_scaled():
    f = get_kernel("dog_ard").features(tiny_grid(), [Observation(2, [2.0, 4.0], 1.0, None)])
    assert np.allclose(f.grid, [[0, 0, 0, 0], [0.5, 0.25, 0.5, 0.5], [1, 1, 1, 1]])
    a, b = f.grid[0], f.grid[1]
    ls = (1.0, 0.5, 0.25, 2.0)
    expected = math.exp(-sum((x - y) ** 2 / ell**2 for x, y, ell in zip(a, b, ls, strict=True)) / 2)
    assert kernel_value(4, a, b, ls, 1.0) == pytest.approx(expected, rel=1e-9)


def test_adjusted_kernel_equals_dog_without_robot_scores():
    g = tiny_grid()
    obs = [Observation(0, [0.0, 0.0], 99.0, None), Observation(2, [2.0, 4.0], 2.0, None)]
    adj, dog = get_kernel("dog_adjusted").features(g, obs), get_kernel("dog").features(g, obs)
    assert np.allclose(adj.grid[:, 1], 0.0)
    for i in range(3):
        for j in range(3):
            assert kernel_value(2, adj.grid[i], adj.grid[j], (0.2,), 1.0) == pytest.approx(
                kernel_value(1, dog.grid[i], dog.grid[j], (0.2,), 1.0), rel=1e-12)


def test_adjusted_feature_is_the_mismatch_posterior_mean():
    g = tiny_grid()
    # The robot scored 40 where the simulator said 90: d = (90 - 40) / 100 = 0.5 in scaled units.
    obs = [Observation(2, [2.0, 4.0], 3.0, 40.0)]
    f = get_kernel("dog_adjusted").features(g, obs)
    assert f.info["mismatch"] == pytest.approx([0.5])
    # Hand computation of the zero-mean GP's posterior mean: k(x, x2) / (k(x2, x2) + noise) * d.
    ell = feats.MISMATCH_LENGTHSCALE_PER_SQRT_DIM * math.sqrt(2)
    s2, noise = feats.MISMATCH_OUTPUTSCALE, feats.MISMATCH_NOISE
    xn = np.array([[0, 0], [0.5, 0.5], [1, 1]])
    for i in range(3):
        k = s2 * math.exp(-((xn[i] - xn[2]) ** 2).sum() / (2 * ell**2))
        assert f.grid[i, 1] == pytest.approx(k / (s2 + noise) * 0.5, rel=1e-6)
    assert f.grid[2, 1] > f.grid[1, 1] > f.grid[0, 1] > 0


def test_posterior_and_log_ei_match_botorch():
    rng = np.random.default_rng(0)
    gp = gps.build_gp(rng.random((15, 2)), rng.normal(size=15), gps.Hypers((0.3, 0.5), 1.3, 0.02, 0.1))
    x = np.vstack([rng.random((200, 2)), 5 * rng.random((5, 2))])  # some far from the data
    mean, std = gps.posterior(gp, x)
    with torch.no_grad():
        post = gp.posterior(torch.tensor(x).unsqueeze(1))
        assert np.allclose(post.mean.reshape(-1).numpy(), mean, atol=1e-10)
        assert np.allclose(post.variance.sqrt().reshape(-1).numpy(), std, atol=1e-10)
        for best in (0.5, -1.5, -8.0):  # down to log-EI of about -6000, where EI itself underflows
            ref = LogExpectedImprovement(gp, best_f=best, maximize=False)(torch.tensor(x).unsqueeze(1)).numpy()
            assert np.allclose(acquisition.log_ei(mean, std, best), ref, rtol=1e-9, atol=1e-8)
    assert np.allclose(acquisition.ucb(mean, std, 4.0), -(mean - 2 * std))


def gpytorch_mll(gp) -> float:
    gp.train()
    mll = ExactMarginalLogLikelihood(gp.likelihood, gp)
    with torch.no_grad():
        value = float(mll(gp(*gp.train_inputs), gp.train_targets))
    gp.eval()
    return value


def fit_data(seed: int, n: int = 40, d: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.random((n, d))
    y = np.sin(3 * x[:, 0]) + x[:, 1] ** 2 + 0.05 * rng.normal(size=n)
    return x, (y - y.mean()) / y.std()


def test_likelihood_and_its_gradient_match_gpytorch_and_finite_differences():
    x, y = fit_data(0)
    hypers = gps.Hypers((0.3, 0.6, 1.1, 0.4, 2.0), 1.7, 0.03, 0.2)
    theta = np.array([*np.log(hypers.lengthscale), math.log(1.7), math.log(0.03), 0.2])
    sq = ((x[:, None, :] - x[None, :, :]) ** 2).reshape(-1, x.shape[1])
    nll, grad = gps.neg_log_likelihood(theta, sq, y, constant=True)
    assert nll == pytest.approx(-gpytorch_mll(gps.build_gp(x, y, hypers)), rel=1e-6)
    for k in range(len(theta)):
        step = np.zeros_like(theta)
        step[k] = 1e-6
        numeric = (gps.neg_log_likelihood(theta + step, sq, y, True)[0]
                   - gps.neg_log_likelihood(theta - step, sq, y, True)[0]) / 2e-6
        assert grad[k] == pytest.approx(numeric, rel=1e-4, abs=1e-7)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_reaches_botorchs_marginal_likelihood(seed):
    x, y = fit_data(seed)
    start = gps.Hypers((0.5,) * x.shape[1], 1.0, 0.01)
    ours = gps.build_gp(x, y, start)
    assert gps.fit(ours) is None
    ref = gps.build_gp(x, y, start)
    ref.train()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit_gpytorch_mll(ExactMarginalLogLikelihood(ref.likelihood, ref), max_attempts=1)
    ref.eval()
    assert gpytorch_mll(ours) >= gpytorch_mll(ref) - 2e-3
    assert gpytorch_mll(ours) > gpytorch_mll(gps.build_gp(x, y, start)) + 0.1  # it moved, and uphill


# ------------------------------------------------------------------------------------------ the proposer

@pytest.mark.parametrize("kernel", ["se", "dog", "dog_adjusted", "dog_ard", "random"])
def test_never_repeats_and_stays_among_the_candidates(kernel):
    grid, cost = synthetic(3, n=256)
    inside = np.flatnonzero(np.all(grid.points[:, :2] <= 0.6, axis=1))  # a safe box on two parameters
    rejected = set(inside[:5].tolist())
    candidates = np.array([r for r in inside if r not in rejected])
    proposer = get_proposer(kernel)
    obs, seen = [], set()
    for t in range(12):
        (p,) = proposer.propose(grid, candidates, obs, [], 1, np.random.default_rng([1, t]))
        assert p.grid_index in set(candidates.tolist()) and p.grid_index not in seen
        assert p.grid_index not in rejected
        assert np.all(np.asarray(p.params)[:2] <= 0.6)
        seen.add(p.grid_index)
        candidates = candidates[candidates != p.grid_index]
        obs.append(Observation(p.grid_index, p.params, float(cost[p.grid_index]), None))


def test_initial_points_are_random_then_bo_records_what_it_saw():
    grid, cost = synthetic(0, n=256)
    proposer = BOProposer(BOSettings(kernel="dog", initial_random=2))
    cands = np.arange(256)
    first = proposer.propose(grid, cands, [], [], 2, np.random.default_rng(0))
    assert [p.origin for p in first] == ["random", "random"]
    walker = int(np.argmax(grid.phi))  # so that the GP has a walker to model
    assert cost[walker] < WALKING_COST
    tried = [q.grid_index for q in first] + [walker]
    obs = [Observation(r, grid.points[r].tolist(), float(cost[r]), None) for r in tried]
    (p,) = proposer.propose(grid, cands[~np.isin(cands, tried)], obs, [], 1, np.random.default_rng(1))
    assert p.origin == "bo"
    seen = p.seen
    assert seen["kernel"] == "dog" and seen["acquisition"] == "log_ei" and seen["observations"] == 3
    assert seen["phi_sim"] == pytest.approx(float(grid.phi[p.grid_index]))
    assert seen["candidates"] == 253 and math.isfinite(seen["value"]) and seen["std"] > 0
    assert seen["best_cost"] == pytest.approx(min(o.cost for o in obs))


def test_dog_kernels_go_down_the_phi_ranking_until_a_trial_walks():
    grid, _ = synthetic(2, n=512)
    ranking = [int(r) for r in np.argsort(-grid.phi)]
    cands = np.arange(512)
    # Robot falls at the grid's three best-phi points (a sim-to-robot mismatch): each next proposal is the
    # best phi left, for a single proposal and for a batch alike.
    falls = [Observation(r, grid.points[r].tolist(), 95.0, None) for r in ranking[:3]]
    left = cands[~np.isin(cands, ranking[:3])]
    for kernel in ("dog", "dog_adjusted", "dog_ard", "dog_cost"):
        proposer = BOProposer(BOSettings(kernel=kernel))
        (p,) = proposer.propose(grid, left, falls, [], 1, np.random.default_rng(0))
        assert (p.origin, p.grid_index) == ("grid", ranking[3])
        assert "no trial has walked yet" in p.seen["why"]
        batch = proposer.propose(grid, left, falls, [], 3, np.random.default_rng(0))
        assert [q.grid_index for q in batch] == ranking[3:6]
    # SE knows no simulation: its GP proposes.
    (p,) = BOProposer(BOSettings(kernel="se")).propose(grid, left, falls, [], 1, np.random.default_rng(0))
    assert p.origin == "bo"
    # Once a trial walked, the GP proposes.
    walked = [*falls, Observation(ranking[3], grid.points[ranking[3]].tolist(), 4.0, None)]
    (p,) = BOProposer(BOSettings(kernel="dog")).propose(grid, left[left != ranking[3]], walked, [], 1,
                                                        np.random.default_rng(0))
    assert p.origin == "bo" and p.seen["acquisition"] == "log_ei" and p.seen["observations"] == 4


def test_same_seed_same_proposals_and_ucb_differs_from_ei():
    grid, cost = synthetic(1, n=512)
    a = run_bo("dog", grid, cost, seed=5, budget=8)
    assert a == run_bo("dog", grid, cost, seed=5, budget=8)
    cands = np.arange(512)
    obs = [Observation(int(r), grid.points[r].tolist(), float(cost[r]), None) for r in a[:4]]
    left = cands[~np.isin(cands, a[:4])]
    ei = BOProposer(BOSettings(kernel="se", acquisition="log_ei")).propose(grid, left, obs, [], 1,
                                                                         np.random.default_rng(0))[0]
    ucb = BOProposer(BOSettings(kernel="se", acquisition="ucb")).propose(grid, left, obs, [], 1,
                                                                       np.random.default_rng(0))[0]
    assert ucb.seen["acquisition"] == "ucb"
    # UCB (beta = 1) scores the mean minus one standard deviation; check it against the posterior.
    assert ucb.seen["value"] == pytest.approx(-(ucb.seen["mean"] - ucb.seen["std"]) / np.std(
        [o.cost for o in obs]) + np.mean([o.cost for o in obs]) / np.std([o.cost for o in obs]), rel=1e-6)
    assert ei.seen["acquisition"] == "log_ei"


def test_batches_account_for_pending_points():
    grid, cost = synthetic(2, n=512)
    rows = run_bo("dog", grid, cost, seed=0, budget=4)
    obs = [Observation(int(r), grid.points[r].tolist(), float(cost[r]), None) for r in rows]
    cands = np.setdiff1d(np.arange(512), rows)
    proposer = BOProposer(BOSettings(kernel="dog"))
    batch = proposer.propose(grid, cands, obs, [], 3, np.random.default_rng(0))
    assert len({p.grid_index for p in batch}) == 3 and [p.origin for p in batch] == ["bo"] * 3
    assert [p.seen["pending"] for p in batch] == [0, 1, 2]
    # The first of a batch is what a single proposal picks; a pending trial changes the next pick.
    (single,) = proposer.propose(grid, cands, obs, [], 1, np.random.default_rng(0))
    assert single.grid_index == batch[0].grid_index
    rest = cands[cands != single.grid_index]
    (after_pending,) = proposer.propose(grid, rest, obs, [single.grid_index], 1, np.random.default_rng(0))
    assert after_pending.grid_index == batch[1].grid_index


def test_hyperparameters_follow_the_policy():
    grid, cost = synthetic(0)
    order = np.argsort(grid.phi)
    rows = [int(order[0]), int(order[1]), int(order[-1])]  # two falls and the best walker
    obs = [Observation(r, grid.points[r].tolist(), float(cost[r]), None) for r in rows]
    assert np.ptp([o.cost for o in obs]) > 50  # the gate opens once something walked
    cands = np.setdiff1d(np.arange(1024), rows)
    falls = obs[:2]

    def seen(policy: str, observations: list[Observation], kernel: str = "dog") -> dict:
        return BOProposer(BOSettings(kernel=kernel, hyper_policy=policy)).propose(
            grid, cands, observations, [], 1, np.random.default_rng(0))[0].seen

    fixed = seen("fixed", obs)
    assert not fixed["fitted"] and fixed["hypers"]["lengthscale"] == pytest.approx([0.2])
    assert seen("gated", obs)["fitted"] and seen("gated", obs)["hypers"] != fixed["hypers"]
    # two falls: costs span less than 50 (SE: the phi kernels take the grid's ranking until a trial walks)
    assert not seen("gated", falls, "se")["fitted"]
    assert seen("learned", falls, "se")["fitted"]


def test_dog_finds_the_optimum_in_fewer_trials_than_se():
    budget, trials = 20, {"dog": [], "se": []}
    for seed in range(4):
        grid, cost = synthetic(seed)
        best = int(np.argmin(cost))
        for kernel in trials:
            rows = run_bo(kernel, grid, cost, seed, budget)
            trials[kernel].append(rows.index(best) + 1 if best in rows else budget + 1)
    assert all(t <= 10 for t in trials["dog"]), trials
    assert np.mean(trials["dog"]) < np.mean(trials["se"]) - 5, trials


# ------------------------------------------------------------------------------- dog_cost and the grid start

def quality_grid() -> GridTable:
    """Four 1-D controllers. Rows 0-2 walked: speed errors over 4 steps of 0.4, 0.8, 1.2 (RMS per step
    0.2, 0.4, 0.6), transport 0.8, 1.6, 2.4 over those steps (0.2, 0.4, 0.6 per step); row 3 fell. Rows 1 and 2 have the
    same phi (40), so the DoG kernel cannot tell them apart."""
    table = {"points": np.array([[0.0], [1.0], [2.0], [3.0]]), "phi": np.array([60.0, 40.0, 40.0, 0.0]),
             "m1": np.zeros(4), "m2": np.zeros(4), "m3": np.zeros(4), "m4": np.zeros(4),
             "duration": np.array([5.0, 5.0, 5.0, 1.0]), "steps": np.array([4.0, 4.0, 4.0, 1.0]),
             "speed_error": np.array([0.4, 0.8, 1.2, 0.1]), "transport": np.array([0.8, 1.6, 2.4, 0.1]),
             "fell": np.array([0.0, 0.0, 0.0, 1.0])}
    return GridTable.from_arrays(table, np.array([0.0]), np.array([4.0]), 5.0)


def test_dog_cost_quality_terms_by_hand():
    q = feats.quality_terms(quality_grid())
    # Walkers' RMS 0.2, 0.4, 0.6: 5th/95th percentiles 0.22 and 0.58, so (v - 0.22) / 0.36 clipped to [0, 1]:
    # 0, 0.5, 1. Transport per step 0.2, 0.4, 0.6: the same. The faller is at 1 (the worst walker's).
    assert q[:, 0] == pytest.approx([0.0, 0.5, 1.0, 1.0])
    assert q[:, 1] == pytest.approx([0.0, 0.5, 1.0, 1.0])
    f = get_kernel("dog_cost").features(quality_grid(), [])
    # [phi scaled by the grid's range 0..60, tracking, transport, the parameter over the box 0..4]
    assert f.grid[1] == pytest.approx([40 / 60, 0.5, 0.5, 0.25])
    assert f.dim == 4


def test_dog_cost_kernel_matches_the_formula():
    f = get_kernel("dog_cost").features(quality_grid(), []).grid
    ls = (0.2, 0.3, 0.3, 0.5)
    expected = 1.5 * math.exp(-sum((a - b) ** 2 / (2 * w * w) for a, b, w in zip(f[1], f[2], ls, strict=True)))
    # By hand: phi equal, tracking and transport 0.5 apart (0.5^2 / 0.18 each), parameter 0.25 apart.
    assert expected == pytest.approx(1.5 * math.exp(-(0.25 / 0.18 + 0.25 / 0.18 + 0.0625 / 0.5)))
    assert kernel_value(4, f[1], f[2], ls, 1.5) == pytest.approx(expected, rel=1e-9)
    assert BOSettings(kernel="dog_cost").default_hypers(4).lengthscale == ls


def test_dog_cost_ranks_walkers_that_dog_cannot_tell_apart():
    grid = quality_grid()
    # Observed: the best walker (row 0, cost 2) and the faller (row 3, cost 99.5). Rows 1 and 2 remain.
    obs = [Observation(0, [0.0], 2.0, None), Observation(3, [3.0], 99.5, None)]
    for kernel, apart in (("dog", False), ("dog_cost", True)):
        f = get_kernel(kernel).features(grid, obs)
        y = np.array([o.cost for o in obs])
        settings = BOSettings(kernel=kernel)
        gp = gps.build_gp(f.train, (y - y.mean()) / y.std(), settings.default_hypers(f.dim))
        mean, _ = gps.posterior(gp, f.grid[[1, 2]])
        if apart:  # row 1 tracks and spends like the good walker, row 2 less so: row 1 is predicted cheaper
            assert mean[0] < mean[1] - 0.01
        else:
            assert mean[0] == pytest.approx(mean[1])
    (p,) = get_proposer("dog_cost").propose(grid, np.array([1, 2]), obs, [], 1, np.random.default_rng(0))
    assert p.grid_index == 1
    assert p.seen["model"] == "log(1 + cost)" and p.seen["mean"] > 0


def test_first_trial_without_a_known_controller_is_the_best_phi_candidate():
    grid, _ = synthetic(0, n=256)
    cands = np.flatnonzero(grid.points[:, 0] < 0.5)  # a safe box that may exclude the global best
    for kernel in ("dog_cost", "dog", "dog_adjusted", "dog_ard"):
        (p,) = get_proposer(kernel).propose(grid, cands, [], [], 1, np.random.default_rng(0))
        assert p.origin == "grid" and p.grid_index == int(cands[np.argmax(grid.phi[cands])])
        assert p.seen["phi_sim"] == pytest.approx(float(grid.phi[cands].max()))
    (p,) = get_proposer("se").propose(grid, cands, [], [], 1, np.random.default_rng(0))
    assert p.origin == "random"  # SE knows no simulation
    # Random first trials stay available.
    first = get_proposer("dog_cost", initial_random=2).propose(grid, cands, [], [], 2, np.random.default_rng(0))
    assert [q.origin for q in first] == ["random", "random"]


def test_an_off_grid_baseline_is_seen_with_its_own_grid_row():
    grid = quality_grid()
    row = {"phi": 60.0, "m1": 0.0, "m2": 0.0, "m3": 0.0, "m4": 0.0, "duration": 5.0, "steps": 4.0,
           "speed_error": 0.4, "transport": 0.8, "fell": 0.0, "x_fall": None}
    baseline = Observation(None, [3.5], 2.0, None, row)
    extended, obs = grid.with_observed_rows([baseline])
    assert len(extended) == 5 and obs[0].grid_index == 4
    assert extended.phi[4] == 60.0 and extended.points[4].tolist() == [3.5]
    # Its features are its own (phi 60, the best tracking), not its nearest grid row's (row 3, a faller).
    f = get_kernel("dog_cost").features(extended, obs)
    assert f.train[0][:3] == pytest.approx([1.0, 0.0, 0.0])
    assert get_kernel("dog_cost").features(grid, [Observation(None, [3.5], 2.0, None)]).train[0][0] == 0.0
    # The proposer chooses among the grid's own rows only.
    (p,) = get_proposer("dog_cost").propose(grid, np.array([0, 1, 2, 3]), [baseline], [], 1,
                                            np.random.default_rng(0))
    assert p.grid_index in {0, 1, 2, 3} and p.seen["observations"] == 1


def test_a_batch_before_any_score_takes_the_best_phi_points_and_se_random_ones():
    grid, _ = synthetic(0, n=256)
    cands = np.arange(256)
    ranking = [int(r) for r in np.argsort(-grid.phi)]
    batch = get_proposer("dog_cost").propose(grid, cands, [], [], 3, np.random.default_rng(0))
    assert [p.origin for p in batch] == ["grid"] * 3 and [p.grid_index for p in batch] == ranking[:3]
    # With the grid's pick still pending, the next proposal (no score yet) is the next best phi, not a repeat.
    (p,) = get_proposer("dog_cost").propose(grid, cands[cands != ranking[0]], [], [ranking[0]], 1,
                                            np.random.default_rng(1))
    assert p.origin == "grid" and p.grid_index == ranking[1]
    se = get_proposer("se").propose(grid, cands, [], [], 3, np.random.default_rng(0))
    assert [p.origin for p in se] == ["random"] * 3 and len({p.grid_index for p in se}) == 3


def test_dog_cost_prior_mean_by_hand():
    """One walker observed (row 0, cost 2, quality terms 0): its standardized log cost is 0 and so is its
    residual, so the GP's posterior is its prior: PRIOR_WEIGHT times the mean quality term, on log(1 + cost)
    with mean log(3) and unit scale. Row 1 (terms 0.5): 3 e^(0.5 w) - 1; row 2 (terms 1): 3 e^w - 1."""
    from dogbo.proposers.kernels import PRIOR_WEIGHT

    grid, obs = quality_grid(), [Observation(0, [0.0], 2.0, None)]
    for row, q in ((1, 0.5), (2, 1.0)):
        (p,) = get_proposer("dog_cost", hyper_policy="fixed").propose(grid, np.array([row]), obs, [], 1,
                                                                     np.random.default_rng(0))
        assert p.seen["mean"] == pytest.approx(3 * math.exp(PRIOR_WEIGHT * q) - 1, rel=1e-6)


# ------------------------------------------------------------------------------ the neighbourhood search

def neighbourhood_fixture() -> tuple[GridTable, Neighbourhood]:
    # A 2-D box [0, 1]^2; the centre (the known controller), two neighbours that walk in simulation, one
    # far cheaper that fell there.
    grid = GridTable(points=np.array([[0.9, 0.9], [0.1, 0.9]]), phi=np.array([10.0, 5.0]),
                     metrics=np.zeros((2, 4)), lower=np.zeros(2), upper=np.ones(2))
    rows = [{"params": [0.5, 0.5], "sim_cost": 4.4, "fell": False, "grid_row": {"phi": 50.0}},
            {"params": [0.52, 0.5], "sim_cost": 4.0, "fell": False, "grid_row": {"phi": 48.0}},
            {"params": [0.5, 0.53], "sim_cost": 4.3, "fell": False, "grid_row": {"phi": 49.0}},
            {"params": [0.55, 0.55], "sim_cost": 1.0, "fell": True, "grid_row": {"phi": 3.0}}]
    return grid, Neighbourhood.from_rows(rows, [[0.5, 0.5]])


def test_a_neighbour_is_predicted_by_its_simulation_plus_the_robots_offset():
    grid, nb = neighbourhood_fixture()
    assert nb.tried.tolist() == [True, False, False, False]
    assert local_proposal(grid, nb, []) is None  # nothing scored yet: no offset to apply
    centre = Observation(None, [0.5, 0.5], 4.5, None)
    p = local_proposal(grid, nb, [centre])
    assert p.params == [0.52, 0.5] and p.grid_index is None and p.origin == "neighbourhood"
    # One robot score: the residual GP is flat, so the prediction is the simulation times the offset.
    offset = math.log1p(4.5) - math.log1p(4.4)
    assert p.seen["residual_offset"] == pytest.approx(offset, rel=1e-12)
    assert p.seen["mean"] == pytest.approx(math.expm1(math.log1p(4.0) + offset), rel=1e-9)
    gain = math.log1p(4.5) - (math.log1p(4.0) + offset)
    assert p.seen["expected_gain"] == pytest.approx(gain, rel=0.05)  # EI of a near-certain gain: the gain


def test_a_disappointing_neighbour_moves_the_rest_and_then_the_grid_takes_over():
    grid, nb = neighbourhood_fixture()
    centre = Observation(None, [0.5, 0.5], 4.5, None)
    # The robot found the simulator's favourite as bad as the centre: the nearby neighbour's prediction
    # rises with it, and no neighbour promises 1% any more; the fallen one is never proposed.
    worse = Observation(None, [0.52, 0.5], 4.6, None)
    nb = nb.with_tried([[0.52, 0.5]])
    assert local_proposal(grid, nb, [centre, worse]) is None
    made = neighbourhood_propose(get_proposer("dog", hyper_policy="fixed"), grid, np.arange(2), [centre, worse],
                                 [], 1, np.random.default_rng(0), nb)
    assert len(made) == 1 and made[0].grid_index in (0, 1) and made[0].origin == "bo"
    # Without the robot's disappointment the same neighbour would have been proposed.
    assert local_proposal(grid, nb, [centre]).params == [0.5, 0.53]


def test_with_the_grid_over_the_limit_the_likelier_neighbour_is_proposed_whatever_its_gain():
    """The neighbours promise under 1% (the grid would take over), but every grid candidate is under the study's
    10% fall risk and the neighbour next to two walkers is likelier to walk (over the limit too, once step 6's prior
    discounts it): the study stays near the walkers."""
    grid, nb = neighbourhood_fixture()
    centre, worse = Observation(None, [0.5, 0.5], 4.5, None), Observation(None, [0.52, 0.5], 4.6, None)
    nb = nb.with_tried([[0.52, 0.5]])
    risky = get_proposer("dog_cost", fall_risk=0.1)
    (grid_pick,) = risky.propose(grid, np.arange(2), [centre, worse], [], 1, np.random.default_rng(0))
    assert grid_pick.seen["walk"]["over_limit"] is True  # 1 of 1 runs walked, far from any trial: 75% or less
    (made,) = neighbourhood_propose(risky, grid, np.arange(2), [centre, worse], [], 1, np.random.default_rng(0), nb)
    assert made.origin == "neighbourhood" and made.params == [0.5, 0.53]
    assert made.seen["walk"]["probability"] > grid_pick.seen["walk"]["probability"]
    assert made.seen["walk"]["probability_before_origin_offset"] >= 0.9 and made.seen["expected_gain"] < 0.01
    assert "rather than a jump on the grid" in made.seen["why"]
    # Without a limit the grid takes over, as before; with ``stay_near`` (the grid's proposals kept being withdrawn
    # by their previews) the neighbour again.
    free = get_proposer("dog", hyper_policy="fixed")
    (jump,) = neighbourhood_propose(free, grid, np.arange(2), [centre, worse], [], 1, np.random.default_rng(0), nb)
    assert jump.origin == "bo"
    (near,) = neighbourhood_propose(free, grid, np.arange(2), [centre, worse], [], 1, np.random.default_rng(0), nb,
                                    stay_near=True)
    assert near.origin == "neighbourhood" and near.params == [0.5, 0.53]


def test_neighbours_that_fell_on_this_robot_lower_the_next_neighbours_card():
    """Step 6 of the walk model: a neighbour's card is recalibrated by c, the prior's -0.7 before this robot ran a
    neighbour; with two neighbour trials offered at 95% and both fallen, c = -2.10 (the posterior mode under
    c ~ N(-0.7, 1)), and the card says so. When the grid's proposals keep being withdrawn (``stay_near``), the
    likeliest neighbour is still the one offered."""
    grid, nb = neighbourhood_fixture()
    centre = Observation(None, [0.5, 0.5], 4.5, None, origin="baseline")
    fell = [Observation(None, [0.52, 0.5], 95.0, None, origin="neighbourhood", p_walk=0.95),
            Observation(None, [0.9, 0.2], 95.0, None, origin="neighbourhood", p_walk=0.95)]
    nb = nb.with_tried([[0.52, 0.5]])
    risky = get_proposer("dog_cost", fall_risk=0.1)
    plain = [centre, *(Observation(o.grid_index, o.params, o.cost, None) for o in fell)]
    trusting = neighbourhood_propose(risky, grid, np.arange(2), plain, [], 1, np.random.default_rng(0), nb,
                                     stay_near=True)[0].seen["walk"]
    (near,) = neighbourhood_propose(risky, grid, np.arange(2), [centre, *fell], [], 1, np.random.default_rng(0), nb,
                                    stay_near=True)
    card = near.seen["walk"]
    assert near.origin == "neighbourhood" and near.params == [0.5, 0.53]
    before = card["probability_before_origin_offset"]
    assert before == pytest.approx(trusting["probability_before_origin_offset"])

    def shifted(c: float) -> float:
        return 1 / (1 + math.exp(-(c + math.log(before / (1 - before)))))

    assert trusting["origin_offset"] == -0.7 and trusting["probability"] == pytest.approx(shifted(-0.7))
    assert "a neighbour walks less often than its simulation says" in trusting["reason"]
    c = -2.10  # -2 sigmoid(c + logit 0.95) = (c + 0.7) / 1^2, the mode's equation
    assert card["origin_offset"] == pytest.approx(c, abs=0.01)
    assert card["probability"] == pytest.approx(shifted(c), abs=0.003) and card["probability"] < before - 0.2
    assert "this robot's 2 neighbour trials walked 0 times where their cards said 1.9" in card["reason"]
