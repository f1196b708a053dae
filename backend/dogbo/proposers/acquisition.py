"""Acquisition values from a posterior mean and standard deviation, for a cost that is minimized.

log-EI: log E[max(best - f, 0)] = log(sigma) + log h(z), z = (best - mean) / sigma, h(z) = z Phi(z) + phi(z).
For z far below zero h underflows; there h(z) = phi(z) (1 + z sqrt(pi/2) erfcx(-z / sqrt(2))) keeps it in
log space (the same stabilization as BoTorch's LogExpectedImprovement, whose values the tests compare with).
UCB for a minimized cost: -(mean - sqrt(beta) sigma), so that larger is better for both.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import erfcx, log_ndtr

_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)
_SWITCH = -1.0
_TAIL = -1.0 / math.sqrt(np.finfo(float).eps)  # about -6.7e7


def log_h(z: np.ndarray) -> np.ndarray:
    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    hi = z > _SWITCH
    zh = z[hi]
    # log(z Phi(z) + phi(z)) computed as log(phi(z)) + log(1 + z Phi(z) / phi(z)) is unstable for z > 0;
    # take it directly there.
    out[hi] = np.log(zh * np.exp(log_ndtr(zh)) + np.exp(-0.5 * zh * zh - _LOG_SQRT_2PI))
    mid = ~hi & (z > _TAIL)
    zm = z[mid]
    out[mid] = -0.5 * zm * zm - _LOG_SQRT_2PI + np.log1p(zm * math.sqrt(math.pi / 2) * erfcx(-zm / math.sqrt(2)))
    # Far tail: h(z) ~ phi(z) / z^2, where log1p above loses every digit.
    zt = z[z <= _TAIL]
    out[z <= _TAIL] = -0.5 * zt * zt - _LOG_SQRT_2PI - 2.0 * np.log(-zt)
    return out


def log_ei(mean: np.ndarray, std: np.ndarray, best: float) -> np.ndarray:
    std = np.maximum(std, 1e-12)
    return np.log(std) + log_h((best - mean) / std)


def ucb(mean: np.ndarray, std: np.ndarray, beta: float) -> np.ndarray:
    return -(mean - math.sqrt(beta) * std)
