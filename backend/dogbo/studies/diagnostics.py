"""A study's model for its plots (``GET /studies/{id}/model``): the proposer's own fit, read back over the grid.

The database is read once (study, grid, scored trials, candidates); everything else is arithmetic on the grid
file (cached) and a GP of tens of points. Grids over ``MAX_POINTS`` candidates are subsampled (seeded by the
study's seed, so the same study answers the same).
"""

from __future__ import annotations

import math

import numpy as np
from dogbo_sim.spaces import get_space
from sqlalchemy.orm import Session

from dogbo.core.errors import conflict, invalid
from dogbo.proposers import diagnostics as diag
from dogbo.proposers.base import GridTable, Observation
from dogbo.proposers.bo_proposer import BOProposer
from dogbo.proposers.kernels import get_kernel
from dogbo.proposers.registry import get_proposer
from dogbo.studies import diagnostics_schemas as out
from dogbo.studies.models import Study
from dogbo.trials import queries
from dogbo.trials.models import Trial

MIN_OBSERVATIONS = 2
MAX_POINTS = 100_000  # the proposer scores this many in well under a second; beyond, a seeded subset
MAX_MAP_BINS = 16
def map_bins_for(n: int) -> int:
    """Map bins per axis for ``n`` points: about four points a cell, 4 to ``MAX_MAP_BINS`` bins."""
    return int(min(MAX_MAP_BINS, max(4, round(math.sqrt(n / 4)))))


def _parameter(names: list[str], value: str | None, what: str) -> int | None:
    if value is None:
        return None
    if value in names:
        return names.index(value)
    raise invalid(f"{what} {value!r} is not a parameter of this study; use one of {', '.join(names)}")


def study_model(session: Session, study: Study, x: str | None = None, y: str | None = None,
                map_bins: int | None = None) -> out.StudyModel:
    names = get_space(study.space).names
    for value, axis in ((x, "x"), (y, "y")):  # a 422 before any work
        _parameter(names, value, axis)
    if x is not None and x == y:
        raise invalid(f"the map needs two different parameters; both are {x!r}")
    if not get_kernel(study.kernel).has_model:
        raise conflict(f"study {study.id} proposes at random (kernel random): it has no model to show", status="random")
    scored = queries.scored_trials(session, study)
    if len(scored) < MIN_OBSERVATIONS:
        raise conflict(f"the model needs {MIN_OBSERVATIONS} scored trials; study {study.id} has {len(scored)}",
                       status="no model yet", observations=len(scored))
    grid_row, table = queries.grid_table(session, study)  # 409 while the grid builds, or without one
    rows = queries.candidates(session, study, table)
    if not len(rows):  # the safe box is used up: show the model over all of it
        rows = np.flatnonzero(np.all((table.points >= table.lower) & (table.points <= table.upper), axis=1))
    return describe(study, table, rows, scored, queries.observations(session, study, grid_row), x, y, map_bins)


def describe(study: Study, table: GridTable, rows: np.ndarray, scored: list[Trial], observations: list[Observation],
             x: str | None = None, y: str | None = None, map_bins: int | None = None) -> out.StudyModel:
    """The model's diagnostics over grid ``rows`` (the candidates), from the study's settings and its scored trials
    (``observations`` are the same trials as the proposer sees them). No database: what a request costs beyond
    its reads (benchmarks/model_diagnostics.py)."""
    names = get_space(study.space).names
    candidates = len(rows)
    if candidates > MAX_POINTS:
        rows = np.sort(np.random.default_rng(study.seed).choice(rows, MAX_POINTS, replace=False))
    proposer = get_proposer(study.kernel, study.acquisition, study.hyper_policy, study.hyper_threshold,
                            study.initial_random)
    if not isinstance(proposer, BOProposer):
        raise conflict(f"kernel {study.kernel!r} has no model to show", status=study.kernel)
    grid, observations = table.with_observed_rows(observations)
    model = proposer.fit_model(grid, observations)
    pred = diag.predict(model, rows)
    points = table.points[rows]
    lower, upper = table.lower, table.upper
    bins = diag.bins_for(len(rows))

    shares = diag.first_order(pred.mean, points, lower, upper, bins)
    scales = get_kernel(study.kernel).parameter_lengthscales(model.hypers.lengthscale, len(names))
    importance = sorted((out.ParameterImportance(parameter=n, index=k, first_order=float(shares[k]),
                                                 lengthscale=scales[k]) for k, n in enumerate(names)),
                        key=lambda p: (-p.first_order, p.index))
    slices = []
    for k, n in enumerate(names):
        cut = diag.slice_of(pred, points[:, k], lower[k], upper[k], bins, model.log_cost)
        slices.append(out.ParameterSlice(parameter=n, index=k, **vars(cut)))
    # Unnamed axes take the most important parameters the other axis does not show.
    xi, yi = _parameter(names, x, "x"), _parameter(names, y, "y")
    if xi is None:
        xi = next(p.index for p in importance if p.index != yi)
    if yi is None:
        yi = next(p.index for p in importance if p.index != xi)
    if xi == yi:
        raise invalid(f"the map needs two different parameters; both are {names[xi]!r}")
    grid_map = diag.map_2d(pred, points[:, xi], points[:, yi], (lower[xi], upper[xi]), (lower[yi], upper[yi]),
                           map_bins or map_bins_for(len(rows)), model.log_cost)

    loo_mean, loo_std = diag.leave_one_out(model)
    loo_mean = diag.clamp(loo_mean, model.log_cost)
    to_cost = lambda v: diag.to_cost(v, model.log_cost)  # noqa: E731
    checks = [out.TrialCheck(trial_id=t.id, number=t.number, status=t.status, params=list(t.params), cost=float(t.cost),
                         fell=bool(t.fell), loo_mean=float(to_cost(m)), loo_lower=float(to_cost(m - s)),
                         loo_upper=float(to_cost(m + s)))
              for t, m, s in zip(scored, loo_mean, loo_std, strict=True)]
    predicted = np.array([c.loo_mean for c in checks])
    observed = np.array([c.cost for c in checks])
    return out.StudyModel(
        study_id=study.id, kernel=study.kernel, scale="log(1 + cost)" if model.log_cost else "cost",
        observations=len(observations), fitted=model.fitted and model.fit_error is None, fit_error=model.fit_error,
        hypers=model.hypers.as_dict(), feature_names=get_kernel(study.kernel).feature_names(names), parameters=names,
        points=out.PointsUsed(candidates=candidates, used=len(rows), subsampled=len(rows) < candidates),
        importance=importance, interactions=max(0.0, 1.0 - float(shares.sum())), slices=slices,
        contour=out.ModelMap(x=names[xi], y=names[yi], x_index=xi, y_index=yi, **vars(grid_map)),
        trials=checks, loo=loo_summary(predicted, observed), cost_bounds=diag.COST_BOUNDS, clamped=pred.clamped)


# When the leave-one-out check calls the model trustworthy: enough trials to rank, and ranked mostly right (a rank
# correlation of 0.5 puts a trial the model has not seen on the right side of most others).
TRUST_MIN_TRIALS = 5
TRUST_MIN_SPEARMAN = 0.5


def loo_summary(predicted: np.ndarray, observed: np.ndarray) -> out.LooSummary:
    rmse = float(np.sqrt(np.mean((observed - predicted) ** 2)))
    rho = diag.spearman(predicted, observed)
    n = len(observed)
    if n < TRUST_MIN_TRIALS:
        verdict = (f"not trustworthy yet: {n} scored trials; the check needs {TRUST_MIN_TRIALS} to say whether the "
                   "model ranks unseen controllers as the robot does")
    elif rho is None or rho < TRUST_MIN_SPEARMAN:
        verdict = (f"not trustworthy yet: it ranks the trials it has not seen poorly (rank correlation "
                   f"{'n/a' if rho is None else f'{rho:.2f}'}, under {TRUST_MIN_SPEARMAN}); its proposals are "
                   "closer to exploration than to a prediction")
    else:
        verdict = (f"trustworthy: it ranks the trials it has not seen as the robot did (rank correlation {rho:.2f} "
                   f"over {n} trials; RMSE {rmse:.2f})")
    return out.LooSummary(rmse=rmse, spearman=rho, trustworthy=verdict.startswith("trustworthy"), verdict=verdict)
