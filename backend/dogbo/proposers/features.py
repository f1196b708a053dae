"""What each kernel compares: the feature a controller is mapped to before the SE kernel is applied.

- ``se``: the controller parameters, normalized to [0, 1] over the study's safe box (ARD over them).
- ``dog``: phi(x) from the grid (clipped at -10), scaled to [0, 1] by the grid's range (1-D).
- ``dog_adjusted``: [phi(x), g*(x)] where g*(x) is the posterior mean of a zero-mean GP on the normalized
  parameters fitted to the sim-to-robot mismatch d = phi_sim - phi_hw (both on the grid's window, in the
  same scaled units as phi), so that a point predicted to score worse on the robot than in simulation
  moves away from the good ones. With no robot scores g* = 0 everywhere: the DoG kernel exactly.
- ``dog_ard``: the four per-metric sums M1..M4 (scaled like phi), each scaled to [0, 1] by its grid range,
  with one length scale each: the paper's proposed extension, learning how much each determinant counts.
- ``dog_cost``: phi, plus what phi does not see but the paper's cost does, both from the grid's own
  simulations: how well the controller tracked its target speed (RMS per-step speed error) and its cost of
  transport per step (c_tr / steps: a trial's profile is counted in steps, so a controller's c_tr over a
  trial grows with its steps, not its seconds), plus the normalized parameters. phi tells walkers from
  fallers; the two cost terms rank the walkers; the parameters let the GP tell apart two controllers that
  simulate alike but behave differently on the robot. Each quality term is scaled by the 5th-95th
  percentiles of the grid's walkers; a faller's are set to the worst walker's (1). The proposer also makes
  the mean of the two terms its GP's prior mean (``kernels.PRIOR_WEIGHT``): with a few trials the GP
  alone cannot learn it.

Features are computed for grid rows; a trial off the grid (manual) takes the phi of its nearest row.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dogbo.proposers import gp as gps
from dogbo.proposers.base import PHI_FLOOR, GridTable, Observation

# The mismatch GP g: fixed hyperparameters (a handful of robot scores cannot fit them). Its length scale
# is per unit of normalized parameter, scaled by sqrt(d) so that "nearby" means the same share of the box
# in 5-D and 9-D; its prior variance is that of a mismatch of a fifth of the grid's phi range. The length
# scale is short on purpose: at 0.3 sqrt(d) a few falls of high-phi controllers raised g* over much of the
# 9-D box, walkers included, and walking was found later (38% of runs by trial 5 against 60% at 0.1 and
# 68% at 0.05, benchmarks/bo_experiments.py (a), 50 runs; plain DoG 80%).
MISMATCH_LENGTHSCALE_PER_SQRT_DIM = 0.1
MISMATCH_OUTPUTSCALE = 0.2**2
MISMATCH_NOISE = 1e-3


def _unit(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (values - lo) / (hi - lo) if hi > lo else np.zeros_like(values)


@dataclass
class Features:
    """The features of every grid row and of each observation, and what was learned to make them."""

    kind: str
    grid: np.ndarray  # (N, f), one row per grid row
    train: np.ndarray  # (n, f), one row per observation
    info: dict = field(default_factory=dict)

    @property
    def dim(self) -> int:
        return self.grid.shape[1]


def observation_rows(grid: GridTable, observations: list[Observation]) -> np.ndarray:
    return np.array([o.grid_index if o.grid_index is not None else grid.nearest(o.params) for o in observations],
                    dtype=int)


def scaled_phi(grid: GridTable) -> tuple[np.ndarray, float, float]:
    phi = np.maximum(grid.phi, PHI_FLOOR)
    lo, hi = float(phi.min()), float(phi.max())
    return _unit(phi, lo, hi), lo, hi


def mismatch_map(grid: GridTable, observations: list[Observation], phi_unit: np.ndarray, lo: float,
                 hi: float) -> tuple[np.ndarray, dict]:
    """g*(x) over every grid row, in the units of ``phi_unit`` (phi scaled by the grid's range lo..hi)."""
    scored = [(o, r) for o, r in zip(observations, observation_rows(grid, observations), strict=True)
              if o.phi_hw is not None]
    if not scored:
        return np.zeros(len(grid.phi)), {"mismatch_points": 0}
    x = grid.normalized(np.array([o.params for o, _ in scored]))
    d = np.array([phi_unit[r] - _unit(max(o.phi_hw, PHI_FLOOR), lo, hi) for o, r in scored])
    dim = grid.points.shape[1]
    hypers = gps.Hypers(lengthscale=(MISMATCH_LENGTHSCALE_PER_SQRT_DIM * np.sqrt(dim),),
                        outputscale=MISMATCH_OUTPUTSCALE, noise=MISMATCH_NOISE)
    g = gps.build_gp(x, d, hypers, zero_mean=True)
    g_star = gps.posterior_mean(g, grid.normalized(grid.points))  # its mean alone: no variance needed
    return g_star, {"mismatch_points": len(scored), "mismatch": [float(v) for v in d]}


def quality_terms(grid: GridTable) -> np.ndarray:
    """(N, 2): each grid row's tracking error and transport per step in [0, 1] (0 best), fallers at 1.
    Zeros for a grid built before these columns were kept."""
    c = grid.columns
    if not all(k in c for k in ("steps", "speed_error", "transport", "fell")):
        return np.zeros((len(grid.phi), 2))
    walked = (c["fell"] == 0) & (c["steps"] > 0)
    rms = c["speed_error"] / np.sqrt(np.maximum(c["steps"], 1.0))
    per_step = c["transport"] / np.maximum(c["steps"], 1.0)
    out = np.ones((len(grid.phi), 2))
    for k, v in enumerate((rms, per_step)):
        if walked.sum() >= 2:
            lo, hi = np.nanpercentile(v[walked], [5, 95])
            out[walked, k] = np.clip(_unit(v[walked], float(lo), float(hi)), 0.0, 1.0)
        else:
            out[walked, k] = 0.5
    return np.nan_to_num(out, nan=1.0)


# One builder a kernel (``kernels.KERNELS`` calls them): the features of every grid row, and of each observation.

def se(grid: GridTable, observations: list[Observation]) -> Features:
    train = grid.normalized(np.array([o.params for o in observations]).reshape(len(observations), -1))
    return Features("se", grid.normalized(grid.points), train)


def dog(grid: GridTable, observations: list[Observation]) -> Features:
    phi_unit, lo, hi = scaled_phi(grid)
    f = phi_unit[:, None]
    return Features("dog", f, f[observation_rows(grid, observations)], {"phi_range": [lo, hi]})


def dog_adjusted(grid: GridTable, observations: list[Observation]) -> Features:
    phi_unit, lo, hi = scaled_phi(grid)
    g_star, info = mismatch_map(grid, observations, phi_unit, lo, hi)
    f = np.stack([phi_unit, g_star], axis=1)
    return Features("dog_adjusted", f, f[observation_rows(grid, observations)], {"phi_range": [lo, hi], **info})


def dog_cost(grid: GridTable, observations: list[Observation]) -> Features:
    phi_unit, lo, hi = scaled_phi(grid)
    f = np.hstack([phi_unit[:, None], quality_terms(grid), grid.normalized(grid.points)])
    return Features("dog_cost", f, f[observation_rows(grid, observations)], {"phi_range": [lo, hi]})


def dog_ard(grid: GridTable, observations: list[Observation]) -> Features:
    m = grid.metrics
    f = np.stack([_unit(m[:, k], float(m[:, k].min()), float(m[:, k].max())) for k in range(4)], axis=1)
    return Features("dog_ard", f, f[observation_rows(grid, observations)])
