"""The walk model: the probability that a controller walks on *this* robot.

Three sources, in order of how much they know about the robot:

1. **The table** (before any trial). A grid row was run on the nominal model and, in a robust table, on K
   model variants (``dogbo_sim.grid_chunk.ROBUST_COLUMNS``): s of the n = K + 1 runs walked. Its estimate is
   the Jeffreys posterior mean (s + 1/2) / (n + 1): 0.95 when all nine runs of a K = 8 table walked, 0.75 for
   a walker of a nominal-only table (or a controller off the grid, which has its nominal row only).
2. **Calibration to this robot** (every scored grid trial). logit p = a + b logit(table estimate), a and b
   at their posterior mode under a ~ N(0, 0.5^2), b ~ N(1, 0.25^2) (the table is trusted as it stands until
   the robot says otherwise). A robot weaker than every variant makes its falls lower a, and with it
   every point's probability, including those far from any trial.
3. **Nearby robot trials.** Each scored trial counts, at a candidate, with weight w = exp(-d^2 / 2 l^2) (d
   the distance in the safe box scaled to [0, 1], l = ``LENGTHSCALE_PER_SQRT_DIM`` sqrt(dim): 0.075 in the 9-D
   box, where a robot's own outcomes predict its others best by leave-one-out on (a)'s robots,
   benchmarks/walk_lengthscale.py; an outcome carries little further, 0.3 predicted worse than none): P = (a0 p +
   sum w y) / (a0 + sum w), y = 1 for a walk, 0 for a fall,
   a0 = ``PRIOR_STRENGTH`` (the table's estimate counts as one robot trial at the point). A fall next to a
   candidate lowers it; a walker raises its neighbours: the region the model trusts grows from the known
   walkers.

4. **The trial's own run in simulation** (``fold_preview``, once a proposal's preview is known). On a robust
   table the preview runs the trial's whole profile on the nominal model and the table's K variants (a
   neighbour of a known controller has the same runs from its search): s of n walked. That says more than the
   table's 5 s window: its estimate q = (s + 1/2) / (n + 1) replaces the table's at the point, calibrated on its
   own, logit P = c + e logit q, with c, e at their posterior mode under c ~ N(2.36, 1), e ~ N(2.4, 0.5^2) (the
   fit on (a)'s robots of benchmarks/robust_preview_probe.py: 5 of 9 walking runs is 94% there, 2 of 9 is 43%;
   c's wider prior lets a robot unlike the model pull it down after a fall or two), given this robot's trials
   that had such runs, and at most ``TRIAL_RUNS_MAX``. It counts as ``TRIAL_RUNS_STRENGTH`` robot trials at the
   point against the nearby ones.
   A preview on the nominal model only (a nominal table) is one more run at the point, with weight 1.
5. **This robot against every simulated estimate** (``robot_factor``). Steps 2 and 4 recalibrate on a logit
   scale, where a share near 1 barely moves: a robot weaker than every variant (its motors, its floor) falls on
   controllers that walked on all nine runs, and no logistic offset learnt from a few trials says so. So the
   simulated part of every estimate (the table's, the trial runs') is multiplied by rho = min(1, (W + S) / (E + S)),
   W the robot's walks among its scored trials, E the walks the estimates without the nearby term expected of
   them, S = ``ROBOT_FACTOR_STRENGTH`` trials' worth of belief in the simulation: a robot that walks as predicted
   keeps rho = 1, one that fell twice in six trials predicted at 97% gets 0.78, and every point far from its
   walkers drops under a 10% risk limit: the study stays near the controllers that walked on it.
6. **A neighbour against how this robot's neighbours went** (``origin_offset``, applied by
   ``proposers.neighbourhood``). The simulator's search around a known controller is CMA-ES on the nominal model's
   cost, so it drives toward controllers the nominal model flatters, and a neighbour's card (its runs walked, a
   walker nearby) cannot see that: on (a)'s robots, neighbours offered at 0.83 walked 65% of the time (grid
   proposals offered at 0.92 walked 97%). So a neighbour's P(walk) is recalibrated by what this robot's neighbour
   trials offered and how they went: logit P' = c + logit P, c at its posterior mode under c ~
   N(``NEIGHBOUR_OFFSET_PRIOR_MEAN``, ``ORIGIN_PRIOR_STD``^2), the mean fitted on (a)'s robots. The grid's own
   proposals are not recalibrated so (measured in BENCHMARKS.md: recalibrating them too fell more often).

Every step counts each distinct controller once, its outcome the share of its robot trials that walked
(``distinct``): the best walker run again (``proposers.repeat``) is no new evidence about the simulation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dogbo.proposers.base import GridTable, Observation
from dogbo.statuses import TrialOrigin

PRIOR_STRENGTH = 1.0
LENGTHSCALE_PER_SQRT_DIM = 0.025
CALIBRATION_PRIOR_MEAN = np.array([0.0, 1.0])
CALIBRATION_PRIOR_STD = np.array([0.5, 0.25])
TRIAL_RUNS_PRIOR_MEAN = np.array([2.36, 2.4])
TRIAL_RUNS_PRIOR_STD = np.array([1.0, 0.5])
TRIAL_RUNS_STRENGTH = 2.0
ROBOT_FACTOR_STRENGTH = 3.0
# With no candidate within the study's fall risk, those this close to the likeliest walker's probability count as
# as safe, and the acquisition chooses among them: "the safest" should not mean the one best guess to 1e-9.
OVER_LIMIT_BAND = 0.02
# The most the trial's runs in simulation vouch for: the probe's best band (7 or more of 9 walking) walked 99% of
# the time on (a)'s robots. Beyond it only the robot's own trials nearby can raise a point.
TRIAL_RUNS_MAX = 0.99
# Step 6, in logit units: a neighbour's offset before this robot has run one, fitted on (a)'s robots, whose
# neighbour trials were offered at 0.87-0.88 on average and walked 77-78% of the time (a logit difference of -0.6 to
# -0.75): 95% reads 90%; and how far this robot's own neighbours move it (two falls at 90% take the next 90% to 58%).
NEIGHBOUR_OFFSET_PRIOR_MEAN = -0.7
ORIGIN_PRIOR_STD = 1.0
WALKING_COST = 50.0  # as bo_proposer: a walker's cost is its speed error, a fall's 100 - the distance
EPS = 1e-6


def _logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(p, EPS, 1.0 - EPS)
    return np.log(p) - np.log1p(-p)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-z))


def table_counts(grid: GridTable) -> tuple[np.ndarray, np.ndarray]:
    """Per row: how many of its simulated runs walked, and how many there were (nominal + variants)."""
    nominal = 1.0 - np.nan_to_num(grid.columns.get("fell", (grid.phi <= 0).astype(float)), nan=1.0)
    k = np.nan_to_num(grid.columns.get("variants", np.zeros(len(grid))), nan=0.0)
    walked = np.nan_to_num(grid.columns.get("variants_walked", np.zeros(len(grid))), nan=0.0)
    walked = np.where(k > 0, walked, 0.0)
    return nominal + walked, 1.0 + k


def table_estimate(grid: GridTable) -> np.ndarray:
    s, n = table_counts(grid)
    return (s + 0.5) / (n + 1.0)


def share_estimate(walked: np.ndarray | float, runs: np.ndarray | float) -> np.ndarray:
    """The Jeffreys posterior mean of a walk rate from ``walked`` of ``runs`` simulated runs."""
    return (np.asarray(walked, dtype=float) + 0.5) / (np.asarray(runs, dtype=float) + 1.0)


def calibrate(prior_p: np.ndarray, walked: np.ndarray, iterations: int = 25, mean: np.ndarray = CALIBRATION_PRIOR_MEAN,
              std: np.ndarray = CALIBRATION_PRIOR_STD) -> np.ndarray:
    """[a, b]: the posterior mode of logit P(walk) = a + b logit(prior_p), given the outcomes ``walked``
    (Newton's method on the log posterior, which is concave), under a ~ N(mean[0], std[0]^2), b likewise."""
    theta = mean.copy()
    if not len(walked):
        return theta
    x = np.stack([np.ones(len(prior_p)), _logit(prior_p)], axis=1)
    precision = np.diag(1.0 / std**2)
    for _ in range(iterations):
        p = _sigmoid(x @ theta)
        grad = x.T @ (walked - p) - precision @ (theta - mean)
        hess = -(x.T * (p * (1 - p))) @ x - precision
        step = np.linalg.solve(hess, grad)
        theta = theta - step
        if float(np.abs(step).max()) < 1e-10:
            break
    return theta


@dataclass(frozen=True)
class WalkModel:
    grid: GridTable  # with the off-grid observations' rows (``GridTable.with_observed_rows``)
    table: np.ndarray  # (N,) the table's estimate at every row
    theta: np.ndarray  # [a, b], calibration to this robot
    trial_theta: np.ndarray  # [c, e], the trial's own runs' calibration to this robot
    robot_factor: float  # rho: how often this robot walks where the simulation said it would (step 5)
    x_obs: np.ndarray  # (n, d) the scored trials, normalized
    y_obs: np.ndarray  # (n,) 1 walked, 0 fell
    lengthscale: float

    @classmethod
    def fit(cls, grid: GridTable, observations: list[Observation]) -> WalkModel:
        """On ``grid`` already holding the off-grid observations' rows (as the proposer's)."""
        table = table_estimate(grid)
        observations, walked = distinct(observations)
        # Calibration learns from the rows the table describes in full: off-grid rows (baselines, neighbours,
        # manual trials) have their nominal run only, a coarser estimate that would bias a.
        k = np.nan_to_num(grid.columns.get("variants", np.zeros(len(grid))), nan=0.0)
        full = [i for i, o in enumerate(observations) if o.grid_index is not None and o.grid_index < len(k)
                and (k[o.grid_index] > 0 or not np.any(k > 0))]
        theta = calibrate(table[[observations[i].grid_index for i in full]], walked[full])
        runs = [(i, o.trial_runs) for i, o in enumerate(observations) if o.trial_runs and o.trial_runs[1] > 1]
        trial_theta = calibrate(share_estimate(*np.array([r for _, r in runs]).T) if runs else np.zeros(0),
                                walked[[i for i, _ in runs]], mean=TRIAL_RUNS_PRIOR_MEAN, std=TRIAL_RUNS_PRIOR_STD)
        rows = np.array([grid.nearest(o.params) if o.grid_index is None else o.grid_index for o in observations],
                        dtype=int)
        expected = _sigmoid(theta[0] + theta[1] * _logit(table[rows])) if len(rows) else np.zeros(0)
        for i, (s, n) in runs:
            expected[i] = trial_runs_estimate(trial_theta, s, n)
        d = grid.points.shape[1]
        x = grid.normalized(np.array([o.params for o in observations], dtype=float).reshape(len(observations), d))
        return cls(grid, table, theta, trial_theta, robot_walk_factor(walked, expected), x, walked,
                   LENGTHSCALE_PER_SQRT_DIM * float(np.sqrt(d)))

    def weights(self, points: np.ndarray) -> np.ndarray:
        """(m, n) each scored trial's weight at each of ``points`` (raw parameters)."""
        if not len(self.y_obs):
            return np.zeros((len(points), 0))
        x = self.grid.normalized(points)
        sq = (x * x).sum(1)[:, None] + (self.x_obs * self.x_obs).sum(1)[None, :] - 2.0 * x @ self.x_obs.T
        return np.exp(-np.maximum(sq, 0.0) / (2.0 * self.lengthscale**2))

    def evidence(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per row: the calibrated table estimate, the weight of nearby walks, of nearby falls."""
        rows = np.asarray(rows, dtype=int)
        return self._evidence(self.grid.points[rows], self.table[rows])

    def _evidence(self, points: np.ndarray, table: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = self.robot_factor * _sigmoid(self.theta[0] + self.theta[1] * _logit(table))
        w = self.weights(points)
        return p, w @ self.y_obs, w @ (1.0 - self.y_obs)

    def probability(self, rows: np.ndarray) -> np.ndarray:
        return _combine(*self.evidence(rows))

    def describe(self, row: int, limit: float | None) -> dict:
        """What a proposal's card shows: the probability, the study's limit, and where it comes from."""
        s, n = (float(v[row]) for v in table_counts(self.grid))
        return self._describe(self.grid.points[[row]], np.array([self.table[row]]), s, n, limit)

    def describe_off_grid(self, params: list[float], walked: float, runs: float, limit: float | None) -> dict:
        """A controller off the grid (a neighbour of a known one) of which ``walked`` of ``runs`` simulated runs
        of the grid's window walked."""
        return self._describe(np.asarray([params], dtype=float), share_estimate(walked, runs)[None], walked, runs,
                              limit)

    def _describe(self, points: np.ndarray, table_p: np.ndarray, s: float, n: float, limit: float | None) -> dict:
        p, walks, falls = (float(v[0]) for v in self._evidence(points, table_p))
        prob = float(_combine(p, walks, falls))
        table = {"walked": round(s), "runs": round(n)}
        parts = [f"{table['walked']} of {table['runs']} simulated runs walked"
                 + (f" (the model and {table['runs'] - 1} variants)" if n > 1 else " (the model only)")]
        if abs(self.theta[0]) > 0.05 or abs(self.theta[1] - 1.0) > 0.05 or self.robot_factor < 0.995:
            parts.append(f"this robot's trials recalibrate it to {p:.0%}")
        if self.robot_factor < 0.995:
            parts.append(f"this robot walked less often than simulated: every simulated estimate x "
                         f"{self.robot_factor:.2f}")
        if walks + falls > 0.05:
            parts.append(f"nearby robot trials: {walks:.1f} walked, {falls:.1f} fell (weighted by distance)")
        return {"probability": prob, "limit": limit, "over_limit": limit is not None and prob < limit,
                "reason": "; ".join(parts), "table": table, "calibrated": p,
                "nearby": {"walked": walks, "fell": falls}, "prior_strength": PRIOR_STRENGTH,
                "trial_calibration": [float(v) for v in self.trial_theta], "robot_factor": self.robot_factor,
                "preview": None, "probability_before_preview": None, "trial_runs": None}


def controller_key(params: Sequence[float]) -> tuple[float, ...]:
    """What makes two trials the same controller: the same parameters."""
    return tuple(float(v) for v in params)


def distinct(observations: Sequence[Observation]) -> tuple[list[Observation], np.ndarray]:
    """Each distinct controller once (its first trial), with the share of its robot trials that walked: a controller
    run again (``proposers.repeat``) says how repeatable it is, not how the simulation holds at another point."""
    first: dict[tuple[float, ...], int] = {}
    kept: list[Observation] = []
    walks: list[list[float]] = []
    for o in observations:
        key = controller_key(o.params)
        if key not in first:
            first[key] = len(kept)
            kept.append(o)
            walks.append([])
        walks[first[key]].append(float(o.cost < WALKING_COST))
    return kept, np.array([np.mean(w) for w in walks], dtype=float)


def origin_offset(offered: Sequence[float], walked: Sequence[bool], mean: float = NEIGHBOUR_OFFSET_PRIOR_MEAN,
                  iterations: int = 25) -> float:
    """c (step 6): the posterior mode of logit P(walk) = c + logit(offered) given the outcomes ``walked`` (Newton's
    method; the log posterior is concave), under c ~ N(mean, ORIGIN_PRIOR_STD^2)."""
    z = _logit(np.asarray(offered, dtype=float))
    y = np.asarray(walked, dtype=float)
    precision = 1.0 / ORIGIN_PRIOR_STD**2
    c = mean
    for _ in range(iterations if len(z) else 0):
        p = _sigmoid(c + z)
        step = (float((y - p).sum()) - (c - mean) * precision) / (float((p * (1 - p)).sum()) + precision)
        c += step
        if abs(step) < 1e-10:
            break
    return c


def offered_walk(card: dict) -> float:
    """The P(walk) a trial's card offered before step 6: what ``origin_offset`` learns from, and applies to."""
    return float(card.get("probability_before_origin_offset", card["probability"]))


@dataclass(frozen=True)
class NeighbourOffset:
    """Step 6 for a study's neighbours: this robot's neighbour trials (what their cards offered, how many walked) and
    the offset they give."""

    offered: tuple[float, ...]
    walks: int
    offset: float

    @classmethod
    def of(cls, observations: Sequence[Observation]) -> NeighbourOffset:
        kept = [o for o in observations if o.p_walk is not None and o.origin == TrialOrigin.NEIGHBOURHOOD]
        offered = tuple(float(o.p_walk) for o in kept)  # type: ignore[arg-type]
        walked = [o.cost < WALKING_COST for o in kept]
        return cls(offered, sum(walked), origin_offset(offered, walked))

    def recalibrated(self, card: dict) -> dict:
        """A neighbour's ``card`` with its P(walk) recalibrated, saying so."""
        prob = float(_sigmoid(self.offset + _logit(np.array(card["probability"]))))
        out = {**card, "probability": prob, "origin_offset": self.offset,
               "probability_before_origin_offset": card["probability"],
               "over_limit": card.get("limit") is not None and prob < card["limit"]}
        if not self.offered:
            out["reason"] = (f"{card['reason']}; a neighbour walks less often than its simulation says (the search "
                             f"favours controllers the model flatters): {card['probability']:.0%} becomes {prob:.0%}")
        elif abs(prob - card["probability"]) >= 0.005:
            out["reason"] = (f"{card['reason']}; this robot's {len(self.offered)} neighbour trials walked {self.walks} "
                             f"times where their cards said {sum(self.offered):.1f}: {card['probability']:.0%} becomes "
                             f"{prob:.0%}")
        return out


def trial_runs_estimate(trial_theta: np.ndarray | Sequence[float], walked: float, runs: float) -> float:
    """P(walk) from the trial's own runs in simulation, ``walked`` of ``runs`` (step 4), before the robot factor."""
    c, e = trial_theta
    return min(TRIAL_RUNS_MAX, float(_sigmoid(c + e * _logit(share_estimate(walked, runs)))))


def robot_walk_factor(walked: np.ndarray, expected: np.ndarray) -> float:
    """rho (step 5): the robot's walks ``walked`` (1/0 per trial) against the estimates ``expected`` of them."""
    return float(min(1.0, (walked.sum() + ROBOT_FACTOR_STRENGTH) / (expected.sum() + ROBOT_FACTOR_STRENGTH)))


def _combine(p: np.ndarray, walks: np.ndarray, falls: np.ndarray) -> np.ndarray:
    return (PRIOR_STRENGTH * p + walks) / (PRIOR_STRENGTH + walks + falls)


def fold_preview(walk: dict, runs: Sequence[bool]) -> dict:
    """``WalkModel.describe``'s output with the trial's own simulated runs at the point, whether each walked:
    the nominal model's first, then the variants'. One run (a nominal-only preview) counts as one more run at
    the point, with weight 1; the nominal and K variants replace the table's estimate by their own calibrated
    share (the module's step 4)."""
    a0, p = walk["prior_strength"], walk["calibrated"]
    walks, falls = walk["nearby"]["walked"], walk["nearby"]["fell"]
    walked, n = sum(map(bool, runs)), len(runs)
    if n > 1:
        p_runs = walk.get("robot_factor", 1.0) * trial_runs_estimate(
            walk.get("trial_calibration") or TRIAL_RUNS_PRIOR_MEAN, walked, n)
        prob = (TRIAL_RUNS_STRENGTH * p_runs + walks) / (TRIAL_RUNS_STRENGTH + walks + falls)
    else:
        prob = (a0 * p + walks + float(walked)) / (a0 + walks + falls + 1.0)
    limit = walk.get("limit")
    said = (f"the trial's own run in simulation walked on {walked} of {n} (the model and {n - 1} variants)" if n > 1
            else f"the trial's own run in simulation {'walked' if walked else 'fell'}")
    return {**walk, "probability": prob, "probability_before_preview": walk["probability"],
            "reason": f"{walk['reason']}; {said}", "preview": "walked" if runs[0] else "fell",
            "trial_runs": {"walked": walked, "of": n},
            "over_limit": limit is not None and prob < limit}
