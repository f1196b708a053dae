"""What a study's model says, for its plots: predictions over the grid, per-parameter importance, slices, a
2-D map, and leave-one-out predictions of the scored trials.

Everything comes from the proposer's own fit (``BOProposer.fit_model``: the same kernel, features,
hyperparameters and prior mean as the next proposal, before pending trials are believed). The DoG kernels see
a controller only through its simulated features (phi, ...), known at grid rows and trials alone, so nothing
here predicts off those points: per-parameter views bin the grid's predictions by the parameters instead.

Units: the "model scale" is the scale the GP models (the cost, or log(1 + cost) for ``LOG_COST_KERNELS``);
means and spreads are averaged there and mapped to costs last (``to_cost``), so for log-cost kernels a band
is [expm1(m - s), expm1(m + s)] and not symmetric.

Bounds: a cost is 0 (the targets met exactly) up to ``FALL_BASE`` (a fall at the start; a fall costs 100 minus
the distance walked), but a GP's mean is unbounded: far from the trials it extrapolated to 1,596 on a map, 1e4 on
a slice. Every prediction here is clamped to what a cost can be (``COST_BOUNDS``), on the model scale before
averaging and importance, and the answer says how many were (``Predictions.clamped``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dogbo_sim.costs import FALL_BASE

from dogbo.proposers import gp as gps
from dogbo.proposers.bo_proposer import FittedModel

COST_BOUNDS = (0.0, FALL_BASE)


@dataclass(frozen=True)
class Predictions:
    """Posterior mean and standard deviation of the latent cost on the model scale, at some grid rows."""

    rows: np.ndarray  # (m,) grid rows
    mean: np.ndarray  # (m,) clamped to COST_BOUNDS (on the model scale)
    std: np.ndarray  # (m,)
    clamped: int = 0  # how many means were outside COST_BOUNDS


def predict(model: FittedModel, rows: np.ndarray) -> Predictions:
    """The model's predictions at grid ``rows`` (its prior mean included), on the model scale."""
    pred = gps.Predictor.of(model.gp)
    mean, std = pred.at(model.features.grid[rows])
    mean = (mean + model.prior[rows]) * model.y_std + model.y_mean
    bounded = clamp(mean, model.log_cost)
    return Predictions(rows=rows, mean=bounded, std=std * model.y_std, clamped=int(np.sum(bounded != mean)))


def clamp(values: np.ndarray, log_cost: bool) -> np.ndarray:
    """Values on the model scale, within what a cost can be (``COST_BOUNDS``)."""
    lo, hi = (np.log1p(b) for b in COST_BOUNDS) if log_cost else COST_BOUNDS
    return np.clip(values, lo, hi)


def to_cost(values: np.ndarray, log_cost: bool) -> np.ndarray:
    """Model-scale values as costs, within ``COST_BOUNDS`` (a band's ends included)."""
    costs = np.expm1(values) if log_cost else np.asarray(values, dtype=float)
    return np.clip(costs, *COST_BOUNDS)


def bins_for(n: int) -> int:
    """Bins per parameter for ``n`` points: about nine points a bin (a bin mean of fewer is mostly noise,
    which ``first_order`` would count as importance), 4 to 20 bins."""
    return int(min(20, max(4, round(math.sqrt(n) / 3))))


def bin_of(values: np.ndarray, lo: float, hi: float, bins: int) -> np.ndarray:
    """Each value's bin among ``bins`` equal ones over [lo, hi] (the upper edge in the last)."""
    return np.clip(((np.asarray(values) - lo) / (hi - lo) * bins).astype(int), 0, bins - 1)


def first_order(mean: np.ndarray, points: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                bins: int) -> np.ndarray:
    """Per parameter, the share of the variance of ``mean`` over ``points`` explained by that parameter alone:
    the variance of the bin means of ``mean`` binned by the parameter (weighted by points per bin) over the
    total variance. This is the first-order Sobol index of the predicted mean, estimated by binning the
    grid's (Sobol) points; the shares sum to at most 1, the rest being interactions (and binning noise)."""
    total = float(np.var(mean))
    out = np.zeros(points.shape[1])
    if total <= 0.0:
        return out
    centre = float(mean.mean())
    for k in range(points.shape[1]):
        b = bin_of(points[:, k], lower[k], upper[k], bins)
        counts = np.bincount(b, minlength=bins)
        sums = np.bincount(b, weights=mean, minlength=bins)
        used = counts > 0
        between = float((counts[used] * (sums[used] / counts[used] - centre) ** 2).sum()) / len(mean)
        out[k] = min(1.0, between / total)
    return out


@dataclass(frozen=True)
class Slice:
    """One parameter's bins: the average predicted cost of the grid points in each, the band of their average
    standard deviation around it, and the best (lowest) predicted cost in it; None where a bin is empty."""

    edges: list[float]
    count: list[int]
    mean: list[float | None]
    lower: list[float | None]
    upper: list[float | None]
    best: list[float | None]


def _listed(values: np.ndarray, used: np.ndarray) -> list[float | None]:
    return [float(v) if u else None for v, u in zip(values, used, strict=True)]


def slice_of(pred: Predictions, values: np.ndarray, lo: float, hi: float, bins: int, log_cost: bool) -> Slice:
    b = bin_of(values, lo, hi, bins)
    counts = np.bincount(b, minlength=bins)
    used = counts > 0
    n = np.maximum(counts, 1)
    mean = np.bincount(b, weights=pred.mean, minlength=bins) / n
    std = np.bincount(b, weights=pred.std, minlength=bins) / n
    best = np.full(bins, np.inf)
    np.minimum.at(best, b, pred.mean)
    return Slice(edges=[float(v) for v in np.linspace(lo, hi, bins + 1)], count=[int(c) for c in counts],
                 mean=_listed(to_cost(mean, log_cost), used), lower=_listed(to_cost(mean - std, log_cost), used),
                 upper=_listed(to_cost(mean + std, log_cost), used), best=_listed(to_cost(best, log_cost), used))


@dataclass(frozen=True)
class Map2D:
    """Grid predictions binned over two parameters; ``cells[y][x]`` (rows along the second parameter)."""

    x_edges: list[float]
    y_edges: list[float]
    count: list[list[int]]
    mean: list[list[float | None]]  # the average predicted cost of the grid points in the cell
    best: list[list[float | None]]  # the lowest predicted cost among them


def map_2d(pred: Predictions, x: np.ndarray, y: np.ndarray, x_range: tuple[float, float],
           y_range: tuple[float, float], bins: int, log_cost: bool) -> Map2D:
    cell = bin_of(y, *y_range, bins) * bins + bin_of(x, *x_range, bins)
    counts = np.bincount(cell, minlength=bins * bins)
    used = counts > 0
    mean = np.bincount(cell, weights=pred.mean, minlength=bins * bins) / np.maximum(counts, 1)
    best = np.full(bins * bins, np.inf)
    np.minimum.at(best, cell, pred.mean)

    def rows(values: np.ndarray) -> list[list[float | None]]:
        flat = _listed(to_cost(values, log_cost), used)
        return [flat[r * bins:(r + 1) * bins] for r in range(bins)]

    return Map2D(x_edges=[float(v) for v in np.linspace(*x_range, bins + 1)],
                 y_edges=[float(v) for v in np.linspace(*y_range, bins + 1)],
                 count=[[int(c) for c in counts[r * bins:(r + 1) * bins]] for r in range(bins)],
                 mean=rows(mean), best=rows(best))


def leave_one_out(model: FittedModel) -> tuple[np.ndarray, np.ndarray]:
    """Each observation's prediction by the model without it, on the model scale: (mean, std), the std that of
    the observation (the GP's noise included). Closed form (Rasmussen and Williams, eq. 5.12): with
    K^-1 the inverse of the training covariance (noise included) and alpha = K^-1 (y - m),
    mean_i = y_i - alpha_i / [K^-1]_ii and var_i = 1 / [K^-1]_ii. It is exactly a refit without the point that
    keeps the hyperparameters, the cost standardization and the features (dog_adjusted's g*) as fitted to all."""
    pred = gps.Predictor.of(model.gp)
    k_inv_diag = np.einsum("ij,ij->j", pred.w, pred.w)  # K^-1 = W^T W
    latent = model.y_fit - pred.alpha / k_inv_diag
    mean = (latent + model.prior_train) * model.y_std + model.y_mean
    return mean, np.sqrt(1.0 / k_inv_diag) * model.y_std


def spearman(a: np.ndarray, b: np.ndarray) -> float | None:
    """Rank correlation (average ranks for ties); None for fewer than 3 points or a constant side."""
    if len(a) < 3:
        return None

    def ranks(v: np.ndarray) -> np.ndarray:
        order = np.argsort(v, kind="stable")
        r = np.empty(len(v))
        r[order] = np.arange(len(v), dtype=float)
        for value in np.unique(v):  # ties share their average rank
            same = v == value
            r[same] = r[same].mean()
        return r

    ra, rb = ranks(np.asarray(a, dtype=float)), ranks(np.asarray(b, dtype=float))
    if ra.std() == 0 or rb.std() == 0:
        return None
    return float(np.corrcoef(ra, rb)[0, 1])
