"""Proposals from the neighbourhood of a known controller: the simulator's search around a baseline trial
(``dogbo_sim.neighbourhood``), checked against what the robot said.

Each neighbour comes with the nominal model's cost of the trial's own run. Near the known controller that
cost ranks controllers as the robot does, up to an offset: the model predicts the robot's log(1 + cost) as
log(1 + sim_cost) plus a residual, a GP on the parameters (normalized by the safe box) fitted to the
neighbours the robot has run (the baseline first), around their mean residual. A neighbour is proposed
when its expected improvement over the study's best cost is at least ``MIN_EXPECTED_GAIN`` (about 1% of
the cost); otherwise the study's own proposer (any kernel) chooses from the grid. Neighbours that fell in
simulation are never proposed. Neighbours come before the kernel's own start (its best-phi point or its
random initial trials): a study with a scored baseline has an observation already.

Why a separate model instead of more rows for the kernel's GP: the simulation's cost of the trial's run is
a far better prior for a neighbour (Spearman 0.97 with the robot's cost) than the grid features are for a
grid point, and one stationary GP cannot hold both certainties: with the grid's uncertainty the GP always
preferred a far grid point to a near-certain 8% gain (benchmarks/bo_experiments.py (a), warm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dogbo.proposers import acquisition
from dogbo.proposers import gp as gps
from dogbo.proposers.base import GridTable, Observation, Proposal, Proposer
from dogbo.proposers.walk_model import OVER_LIMIT_BAND, NeighbourOffset, WalkModel, fold_preview
from dogbo.statuses import TrialOrigin

# The residual GP's fixed hyperparameters (a handful of robot trials cannot fit them), in log(1 + cost):
# correlated over twice the search's step (dogbo_sim.neighbourhood.DEFAULT_SIGMA, a share of each axis),
# spread about 5% of the cost beyond the mean offset, trial-to-trial noise about 1%.
RESIDUAL_LENGTHSCALE = 0.16
RESIDUAL_OUTPUTSCALE = 0.05**2
RESIDUAL_NOISE = 0.01**2
# In log(1 + cost) units: 1% of 1 + cost (at the 9-D costs of about 4.3, 1.2% of the cost; at hardware costs of
# about 1.3, 1.8%).
MIN_EXPECTED_GAIN = 0.01


@dataclass(frozen=True)
class Neighbourhood:
    """Controllers simulated around known ones; ``tried`` marks those a trial of the study already holds."""

    points: np.ndarray  # (L, d)
    sim_cost: np.ndarray  # (L,) the trial's cost on the nominal model
    fell: np.ndarray  # (L,) bool: fell in simulation
    grid_rows: list[dict | None]  # each point's grid-window row
    tried: np.ndarray  # (L,) bool
    # (L,) of how many model variants the trial's run walked on, and of how many (0: not run on variants)
    variants_walked: np.ndarray | None = None
    variants: np.ndarray | None = None

    @classmethod
    def from_rows(cls, rows: list[dict], tried_params: list[list[float]]) -> Neighbourhood:
        points = np.array([r["params"] for r in rows], dtype=float).reshape(len(rows), -1)
        walked = [r.get("variants_walked") for r in rows]
        n = cls(points, np.array([r["sim_cost"] for r in rows], dtype=float),
                np.array([bool(r["fell"]) for r in rows]), [r.get("grid_row") for r in rows],
                np.zeros(len(rows), dtype=bool), np.array([0 if w is None else w for w in walked], dtype=float),
                np.array([r.get("variants", 0) if w is not None else 0 for r, w in zip(rows, walked, strict=True)],
                         dtype=float))
        return n.with_tried(tried_params)

    def index_of(self, params: list[float]) -> int | None:
        if not len(self.points):
            return None
        hit = np.flatnonzero(np.all(np.isclose(self.points, np.asarray(params, dtype=float)[None, :],
                                               rtol=1e-9, atol=1e-12), axis=1))
        return int(hit[0]) if len(hit) else None

    def with_tried(self, params_list: list[list[float]]) -> Neighbourhood:
        tried = self.tried.copy()
        for params in params_list:
            i = self.index_of(params)
            if i is not None:
                tried[i] = True
        return Neighbourhood(self.points, self.sim_cost, self.fell, self.grid_rows, tried, self.variants_walked,
                             self.variants)


@dataclass(frozen=True)
class _Scored:
    """Every untried neighbour that walked in simulation, with its walk card and the residual model's prediction."""

    rows: np.ndarray  # (m,) indices into the neighbourhood
    cards: list[dict]
    p_walk: np.ndarray
    mean: np.ndarray  # predicted log(1 + cost)
    std: np.ndarray
    log_ei: np.ndarray
    best: float  # the study's best log(1 + cost)
    offset: float
    robot_neighbours: int


def _score(grid: GridTable, nb: Neighbourhood, observations: list[Observation],
           walk_limit: float | None) -> _Scored | None:
    """The walk model and the residual GP, fitted once for a proposal, over every candidate neighbour."""
    matched = [(o, i) for o in observations if (i := nb.index_of(o.params)) is not None]
    free = np.flatnonzero(~nb.tried & ~nb.fell)
    if not matched or not len(free) or not observations:
        return None
    walk_grid, walk_obs = grid.with_observed_rows(observations)
    walk = WalkModel.fit(walk_grid, walk_obs)
    offset = NeighbourOffset.of(observations)  # the walk model's step 6: how this robot's neighbours went
    cards = [offset.recalibrated(_card(walk, nb, int(i), walk_limit)) for i in free]
    x_obs = grid.normalized(np.array([nb.points[i] for _, i in matched]))
    residual = np.array([np.log1p(max(o.cost, 0.0)) - np.log1p(nb.sim_cost[i]) for o, i in matched])
    offset = float(residual.mean())
    hypers = gps.Hypers(lengthscale=(RESIDUAL_LENGTHSCALE,), outputscale=RESIDUAL_OUTPUTSCALE, noise=RESIDUAL_NOISE)
    model = gps.build_gp(x_obs, residual - offset, hypers, zero_mean=True)
    r_mean, r_std = gps.posterior(model, grid.normalized(nb.points[free]))
    mean = np.log1p(nb.sim_cost[free]) + offset + r_mean
    best = float(np.log1p(max(min(o.cost for o in observations), 0.0)))
    return _Scored(free, cards, np.array([c["probability"] for c in cards]), mean, r_std,
                   acquisition.log_ei(mean, r_std, best), best, offset, len(matched))


def local_proposal(grid: GridTable, neighbourhood: Neighbourhood, observations: list[Observation],
                   walk_limit: float | None = None, least_walk: float | None = None,
                   scored: _Scored | None = None) -> Proposal | None:
    """The neighbour with the largest expected improvement, if that is at least ``MIN_EXPECTED_GAIN``, among
    those the walk model puts within ``walk_limit`` (the least P(walk) the study accepts; None: any). A
    neighbour's simulated run is the trial's own on the nominal model, its preview: it is folded in at once.

    With ``least_walk`` (the grid's proposal is over the limit: its P(walk); 0 when the grid's proposals keep being
    withdrawn), the neighbour of the largest expected improvement whatever its size, among those within the limit
    if any is, else among those at least ``least_walk`` likely to walk (with 0: within ``OVER_LIMIT_BAND`` of the
    likeliest): near a controller that walked on this robot rather than a jump the walk model trusts less, and
    still the one that promises most there. ``scored``: ``_score``'s, when the caller has it already."""
    nb = neighbourhood
    sc = scored if scored is not None else _score(grid, nb, observations, walk_limit)
    if sc is None:
        return None
    p_walk = sc.p_walk
    if least_walk is not None:  # as likely to walk as the grid's proposal, or within the limit where some are
        within = p_walk >= (walk_limit if walk_limit is not None else 1.0)
        keep = within if within.any() else (p_walk >= least_walk) & (p_walk > 0.0)
        if least_walk <= 0.0 and not within.any():  # stay_near: the likeliest
            keep = p_walk >= p_walk.max() - OVER_LIMIT_BAND
    elif walk_limit is not None:
        keep = p_walk >= walk_limit
    else:
        keep = np.ones(len(sc.rows), dtype=bool)
    kept = np.flatnonzero(keep)
    if not len(kept):
        return None
    k = int(kept[np.argmax(sc.log_ei[kept])])
    if least_walk is None and float(np.exp(sc.log_ei[k])) < MIN_EXPECTED_GAIN:
        return None
    row = int(sc.rows[k])
    why = "the simulator's search around a known controller"
    if least_walk is not None:
        why += ("; the likeliest walker near controllers that walked on this robot, rather than a jump on the grid "
                "the walk model trusts less")
    seen = {"kernel": "neighbourhood", "why": why,
            "sim_cost": float(nb.sim_cost[row]), "mean": float(np.expm1(sc.mean[k])),
            "std": float(np.exp(sc.mean[k]) * sc.std[k]), "model": "log(1 + sim_cost) + residual",
            "expected_gain": float(np.exp(sc.log_ei[k])), "residual_offset": sc.offset,
            "best_cost": float(np.expm1(sc.best)), "robot_neighbours": sc.robot_neighbours,
            "neighbours_left": len(kept) - 1, "walk": sc.cards[k]}
    if nb.grid_rows[row] is not None:
        seen["phi_sim"] = nb.grid_rows[row].get("phi")
    return Proposal(None, [float(v) for v in nb.points[row]], TrialOrigin.NEIGHBOURHOOD, seen)


def _card(walk: WalkModel, nb: Neighbourhood, i: int, limit: float | None) -> dict:
    """A neighbour's walk card: its grid-window row on the nominal model, with its trial runs folded in as the
    preview: the nominal one (it walked: the search keeps walkers) and, on a robust table, the variants'."""
    params = [float(v) for v in nb.points[i]]
    row = nb.grid_rows[i]
    walked = not bool(row.get("fell")) if row is not None and row.get("fell") is not None else not bool(nb.fell[i])
    card = walk.describe_off_grid(params, float(walked), 1.0, limit)
    k = 0 if nb.variants is None else int(nb.variants[i])
    if k > 0:
        s = int(nb.variants_walked[i])  # type: ignore[index]
        return fold_preview(card, [True] + [True] * s + [False] * (k - s))
    return fold_preview(card, [True])


def propose(proposer: Proposer, grid: GridTable, candidates: np.ndarray, observations: list[Observation],
            pending: list[int], count: int, rng: np.random.Generator,
            neighbourhood: Neighbourhood | None = None, stay_near: bool = False) -> list[Proposal]:
    """A study's next ``count`` proposals: at most one from the neighbourhood (when it promises a gain, or when the
    grid's proposal is less likely to walk than a neighbour, or with ``stay_near``: the grid's proposals keep
    being withdrawn by their previews), the rest from ``proposer`` over the grid."""
    made: list[Proposal] = []
    limit = getattr(getattr(proposer, "settings", None), "walk_limit", None)
    scored = None
    if neighbourhood is not None:
        scored = _score(grid, neighbourhood, observations, limit)
        local = local_proposal(grid, neighbourhood, observations, limit, 0.0 if stay_near else None, scored)
        if local is not None:
            made.append(local)
    if len(made) < count:
        made.extend(proposer.propose(grid, candidates, observations, pending, count - len(made), rng))
    if neighbourhood is not None and limit is not None and made and made[0].origin != TrialOrigin.NEIGHBOURHOOD:
        walk = made[0].seen.get("walk") or {}
        if walk.get("over_limit"):  # no grid candidate within the limit: a likelier neighbour, if there is one
            local = local_proposal(grid, neighbourhood, observations, limit, walk["probability"], scored)
            if local is not None:
                made[0] = local
    return made
