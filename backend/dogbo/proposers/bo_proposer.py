"""DoG-BO: Bayesian optimization over the remaining grid points (paper section III).

The cost is minimized. A GP (constant mean, learned noise, SE with ARD on the kernel's features) is fitted
to the standardized costs; the acquisition (log-EI, or a confidence bound) is evaluated on every candidate
row and the best one taken, ties broken at random. The first ``initial_random`` trials are random; with
none (the default) and no trial yet, the first is the grid's best-phi candidate (the SE kernel, which
knows no simulation, starts at random), and so are the next ones until a trial walks (``_grid_picks``).
Known controllers (baseline trials) are observations like any.
Hyperparameters: ``fixed`` keeps the defaults; ``learned`` refits them by marginal likelihood every
proposal; ``gated`` refits only once the observed costs span more than ``hyper_threshold`` (the authors:
50, that is, once something walked), since a GP fitted to a handful of falls learns nothing useful.
Batches (q > 1) and pending trials use the kriging believer: each pending or already picked point counts
as observed at its posterior mean, which shrinks the uncertainty there without moving the incumbent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dogbo.proposers import acquisition
from dogbo.proposers import features as feats
from dogbo.proposers import gp as gps
from dogbo.proposers.base import GridTable, Observation, Proposal
from dogbo.proposers.kernels import ACQUISITIONS, HYPER_POLICIES, KERNELS, MODEL_KERNELS, Kernel
from dogbo.proposers.random_proposer import RandomProposer
from dogbo.proposers.walk_model import OVER_LIMIT_BAND, WalkModel
from dogbo.statuses import TrialOrigin

# Until a trial walks, every kernel but SE (which knows no simulation) takes the best-phi candidate left. A
# GP with a constant prior mean knows nothing of phi before it has seen a walker: after one fall at the top
# of phi it rates the lowest-phi points (sure fallers in simulation) as the most promising, being the
# farthest from it. Experiment (d) (50-D, 30 robots): BENCHMARKS.md, "The rule: the grid's ranking until a
# trial walks".
# Paper eq. 1: a fall costs 100 - the distance walked, a walker its speed error (a few units). Below this
# is a walker for any trial shorter than 50 m.
WALKING_COST = 50.0
DEFAULT_OUTPUTSCALE = 1.0
DEFAULT_NOISE = 0.01
TIE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class BOSettings:
    kernel: str  # a name of kernels.MODEL_KERNELS
    acquisition: str = "log_ei"
    hyper_policy: str = "gated"
    hyper_threshold: float = 50.0
    initial_random: int = 0  # random first trials; 0: the first trial is the grid's best-phi point
    ucb_beta: float = 1.0
    # The predicted fall probability a proposal may carry (``walk_model``): candidates under 1 - fall_risk are
    # offered only when none meets it, and then say so. 1: no limit (every proposal still carries its P(walk)).
    fall_risk: float = 1.0

    @property
    def walk_limit(self) -> float | None:
        return 1.0 - self.fall_risk if self.fall_risk < 1.0 else None

    @property
    def model(self) -> Kernel:
        return KERNELS[self.kernel]

    def __post_init__(self) -> None:
        if self.kernel not in MODEL_KERNELS:
            raise ValueError(f"unknown kernel {self.kernel!r}; known: {', '.join(MODEL_KERNELS)}")
        if self.acquisition not in ACQUISITIONS:
            raise ValueError(f"unknown acquisition {self.acquisition!r}; known: {', '.join(ACQUISITIONS)}")
        if self.hyper_policy not in HYPER_POLICIES:
            raise ValueError(f"unknown hyperparameter policy {self.hyper_policy!r}; known: "
                             f"{', '.join(HYPER_POLICIES)}")

    def default_hypers(self, dim: int) -> gps.Hypers:
        return gps.Hypers(lengthscale=self.model.default_lengthscales(dim), outputscale=DEFAULT_OUTPUTSCALE,
                          noise=DEFAULT_NOISE)


def standardize(costs: np.ndarray) -> tuple[np.ndarray, float, float]:
    mean = float(costs.mean())
    std = float(costs.std()) if len(costs) > 1 else 1.0
    std = std if std > 1e-6 else 1.0
    return (costs - mean) / std, mean, std


def pick(values: np.ndarray, rng: np.random.Generator) -> int:
    """The index of the largest value; exact (to 1e-9) ties broken at random."""
    values = np.where(np.isnan(values), -np.inf, values)
    best = float(values.max())
    if not np.isfinite(best):  # nothing to prefer: any candidate
        return int(rng.integers(len(values)))
    ties = np.flatnonzero(values >= best - TIE_TOLERANCE * max(1.0, abs(best)))
    return int(ties[0] if len(ties) == 1 else rng.choice(ties))


@dataclass
class FittedModel:
    """A fitted GP and how its targets relate to costs: the GP models ``y_fit`` = y - prior(train), where y is
    the standardized cost (or log(1 + cost)): cost-model units = (latent + prior) * y_std + y_mean."""

    features: feats.Features
    gp: object  # SingleTaskGP
    hypers: gps.Hypers
    prior: np.ndarray  # (N,) the prior mean at every grid row, standardized units
    prior_train: np.ndarray  # (n,) at the observations
    costs: np.ndarray  # (n,) observed costs
    y: np.ndarray  # (n,) standardized (log) costs
    y_fit: np.ndarray  # (n,) the GP's targets
    y_mean: float
    y_std: float
    log_cost: bool  # the GP models log(1 + cost)
    span: float  # the observed costs' range
    fitted: bool  # the hyperparameters were fitted (``hyper_policy``)
    fit_error: str | None


class BOProposer:
    def __init__(self, settings: BOSettings) -> None:
        self.settings = settings

    def propose(self, grid: GridTable, candidates: np.ndarray, observations: list[Observation],
                pending: list[int], count: int, rng: np.random.Generator) -> list[Proposal]:
        s = self.settings
        grid, observations = grid.with_observed_rows(observations)
        walk = WalkModel.fit(grid, observations)
        made: list[Proposal] = []
        started = len(observations) + len(pending)
        made.extend(self._grid_start(grid, candidates, observations, pending, count, rng, walk))
        # Random points: the initial ones asked for, and SE's with no score to model yet.
        n_random = count - len(made) if not observations else min(count, max(0, s.initial_random - started))
        if n_random:
            taken = [p.grid_index for p in made]
            free = candidates[~np.isin(candidates, taken)]
            for p in RandomProposer().propose(grid, free, observations, pending, n_random, rng):
                made.append(Proposal(p.grid_index, p.params, TrialOrigin.RANDOM,
                                     {**p.seen, "kernel": s.kernel, "why": "initial random point"}))
        if len(made) < count:
            taken = {p.grid_index for p in made}
            remaining = candidates[~np.isin(candidates, list(taken))]
            made.extend(self._bo(grid, remaining, observations, [*pending, *taken], count - len(made), rng, walk))
        for p in made:
            if p.grid_index is not None and "walk" not in p.seen:
                p.seen["walk"] = walk.describe(p.grid_index, s.walk_limit)
        return made

    def _safe(self, walk: WalkModel, rows: np.ndarray) -> tuple[np.ndarray, bool]:
        """The rows of ``rows`` within the study's fall risk, and whether any is; with none, every row (the
        pick is then the likeliest walker, ``_over_limit``)."""
        limit = self.settings.walk_limit
        if limit is None or not len(rows):
            return rows, True
        ok = rows[walk.probability(rows) >= limit]
        return (ok, True) if len(ok) else (rows, False)

    def _over_limit(self, walk: WalkModel, rows: np.ndarray, rank: np.ndarray, rng: np.random.Generator) -> int:
        """With no candidate within the limit: among the likeliest walkers (within ``OVER_LIMIT_BAND`` of the
        likeliest), the best by ``rank`` (the acquisition, or phi before a walker)."""
        p = walk.probability(rows)
        best = np.flatnonzero(p >= p.max() - OVER_LIMIT_BAND)
        return int(rows[best[pick(rank[best], rng)]])

    def _grid_picks(self, observations: list[Observation], pending: list[int], count: int) -> tuple[int, str]:
        """How many of ``count`` proposals take the grid's best phi, and why: all of them until a trial walks,
        for every kernel but SE, unless random starts were asked for and are not all made."""
        s = self.settings
        if not s.model.simulated or len(observations) + len(pending) < s.initial_random:
            return 0, ""
        if any(o.cost < WALKING_COST for o in observations):
            return 0, ""
        return count, "no trial has walked yet" if observations else "no trial yet"

    def _grid_start(self, grid: GridTable, candidates: np.ndarray, observations: list[Observation],
                    pending: list[int], count: int, rng: np.random.Generator, walk: WalkModel) -> list[Proposal]:
        """The candidates of the highest phi within the study's fall risk, the controllers that walked best in
        simulation (exact ties at random), as many as ``_grid_picks`` says. A robust table ranks by the least
        phi over its variants (``phi_low``): the gait that holds up worst on the robots it may be."""
        n, why = self._grid_picks(observations, pending, count)
        made: list[Proposal] = []
        free = candidates
        rank = grid.columns.get("phi_low", grid.phi)
        rank = np.where(np.isnan(rank), grid.phi, rank)
        for _ in range(min(n, len(candidates))):
            safe, within = self._safe(walk, free)
            row = int(safe[pick(rank[safe], rng)]) if within else self._over_limit(walk, free, rank, rng)
            free = free[free != row]
            seen = {"kernel": self.settings.kernel, "why": f"highest phi in the safe box ({why})",
                    "phi_sim": float(grid.phi[row]), "observations": len(observations), "candidates": len(candidates),
                    "walk": walk.describe(row, self.settings.walk_limit)}
            if not within:
                seen["why"] += "; no candidate within the study's fall risk: the likeliest walker"
            made.append(Proposal(row, [float(v) for v in grid.points[row]], TrialOrigin.GRID, seen))
        return made

    def _bo(self, grid: GridTable, candidates: np.ndarray, observations: list[Observation], pending: list[int],
            count: int, rng: np.random.Generator, walk: WalkModel) -> list[Proposal]:
        s = self.settings
        t0 = time.perf_counter()
        model = self.fit_model(grid, observations)
        f, gp, prior, hypers, costs = model.features, model.gp, model.prior, model.hypers, model.costs
        y, y_mean, y_std, log_cost = model.y, model.y_mean, model.y_std, model.log_cost
        span, fitted, fit_error = model.span, model.fitted, model.fit_error
        x_train, y_train = f.train, model.y_fit
        if pending:
            believed, _ = gps.posterior(gp, f.grid[pending])
            x_train, y_train = np.vstack([x_train, f.grid[pending]]), np.concatenate([y_train, believed])
            gp = gps.build_gp(x_train, y_train, hypers)
        best_f = float(y.min())
        free = np.ones(len(candidates), dtype=bool)
        made = []
        for _ in range(count):
            # Constrained to the rows within the study's fall risk; with none, the likeliest walker.
            rows, within = self._safe(walk, candidates[free])
            values = self._acquisition(gp, f.grid[rows], best_f, prior[rows])
            if within:
                i = pick(values, rng)
            else:
                i = int(np.flatnonzero(rows == self._over_limit(walk, rows, values, rng))[0])
            row = int(rows[i])
            mean, std = gps.posterior(gp, f.grid[[row]])
            mu, sd = float((mean[0] + prior[row]) * y_std + y_mean), float(std[0] * y_std)
            if log_cost:  # the median cost the GP predicts, and its spread to first order
                mu, sd = float(np.expm1(mu)), float((1.0 + np.expm1(mu)) * sd)
            seen = {
                "kernel": s.kernel, "acquisition": s.acquisition, "value": float(values[i]),
                "mean": mu, "std": sd, **({"model": "log(1 + cost)"} if log_cost else {}),
                "best_cost": float(costs.min()), "phi_sim": float(grid.phi[row]),
                "feature": [float(v) for v in f.grid[row]], "observations": len(observations),
                "pending": len(pending) + len(made), "candidates": len(rows),
                "hyper_policy": s.hyper_policy, "fitted": fitted and fit_error is None, "cost_span": span,
                "hypers": hypers.as_dict(), **({"fit_error": fit_error} if fit_error else {}),
                **{k: v for k, v in f.info.items() if k != "mismatch"},
                "seconds": round(time.perf_counter() - t0, 4),
            }
            seen |= s.model.describe(f.grid[row])
            seen["walk"] = walk.describe(row, s.walk_limit)
            if not within:
                seen["why"] = "no candidate within the study's fall risk: the likeliest walker"
            made.append(Proposal(row, [float(v) for v in grid.points[row]], TrialOrigin.BO, seen))
            free[np.flatnonzero(candidates == row)[0]] = False
            if len(made) < count:  # believe the pick at its mean before choosing the next
                x_train, y_train = np.vstack([x_train, f.grid[[row]]]), np.concatenate([y_train, mean])
                gp = gps.build_gp(x_train, y_train, hypers)
        return made

    def fit_model(self, grid: GridTable, observations: list[Observation]) -> FittedModel:
        """The GP this study's next proposal uses, fitted to ``observations`` (on ``grid`` already holding the
        off-grid observations' own rows, ``GridTable.with_observed_rows``); pending trials not believed yet."""
        s = self.settings
        f = s.model.features(grid, observations)
        costs = np.array([o.cost for o in observations], dtype=float)
        log_cost = s.model.log_cost
        y, y_mean, y_std = standardize(np.log1p(np.maximum(costs, 0.0)) if log_cost else costs)
        y_fit = y - s.model.prior_mean(f.train)
        gp = gps.build_gp(f.train, y_fit, s.default_hypers(f.dim))
        span = float(np.ptp(costs))
        fit_error = None
        fitted = s.hyper_policy == "learned" or (s.hyper_policy == "gated" and span > s.hyper_threshold)
        if fitted:
            fit_error = gps.fit(gp)
        return FittedModel(features=f, gp=gp, hypers=gps.hypers_of(gp), prior=s.model.prior_mean(f.grid),
                           prior_train=s.model.prior_mean(f.train), costs=costs, y=y, y_fit=y_fit, y_mean=y_mean,
                           y_std=y_std, log_cost=log_cost, span=span, fitted=fitted, fit_error=fit_error)

    def _acquisition(self, gp: object, x: np.ndarray, best_f: float, prior: np.ndarray) -> np.ndarray:
        """The acquisition at every row of ``x``, exact (float64) wherever it decides the pick. The posterior
        is screened in float32 with bounds on its rounding (``gps.Predictor.screen``); since both scores fall
        as the mean rises and grow with the spread, each point's score lies between its value at the
        bounds' worst and best corners. Every point whose upper bound reaches the best lower bound (less
        ``pick``'s tie tolerance) is recomputed in float64; the others keep their upper bound, which stays
        below every point that can win. So ``pick`` chooses, ties and random draws included, what a float64
        computation everywhere would, at a float32 cost where the bounds are tight (tens of points
        recomputed) and at most the float64 one plus the screen where they are not."""
        pred = gps.Predictor.of(gp)
        mean, var, mean_error, var_error = pred.screen(x)
        mean += prior
        upper = self._score(mean - mean_error, np.sqrt(np.maximum(var + var_error, 1e-12)), best_f)
        lower = self._score(mean + mean_error, np.sqrt(np.maximum(var - var_error, 1e-12)), best_f)
        lower = np.where(np.isnan(lower), -np.inf, lower)
        finite = upper[np.isfinite(upper)]
        top = float(lower.max(initial=-np.inf))
        band = 2 * TIE_TOLERANCE * max(1.0, abs(top) if np.isfinite(top) else 0.0,
                                       float(np.abs(finite).max(initial=0.0)))
        near = np.flatnonzero(~(upper < top - band))  # NaN upper bounds too
        values = upper
        if len(near):
            m, sd = pred.at(x[near])
            values[near] = self._score(m + prior[near], sd, best_f)
        return values

    def _score(self, mean: np.ndarray, std: np.ndarray, best_f: float) -> np.ndarray:
        if self.settings.acquisition == "log_ei":
            return acquisition.log_ei(mean, std, best_f)
        return acquisition.ucb(mean, std, self.settings.ucb_beta)
