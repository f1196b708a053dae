"""The Gaussian processes of the proposers (BoTorch SingleTaskGP): an SE kernel with ARD over whatever
features the kernel choice maps a controller to, a constant (or zero) mean and Gaussian noise."""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import torch
from botorch.models import SingleTaskGP
from gpytorch.constraints import Interval
from gpytorch.kernels import RBFKernel, ScaleKernel
from gpytorch.likelihoods import GaussianLikelihood
from gpytorch.means import ConstantMean, ZeroMean
from scipy.linalg import solve_triangular
from scipy.optimize import minimize
from threadpoolctl import threadpool_limits

DTYPE = torch.float64
# The GPs here hold tens of points: torch's intra-op threads and OpenBLAS's only add contention with the
# simulation workers and the web server. OpenBLAS's spin in their wait: with two of them on a busy 2-core
# machine a 9-D proposal on a 100,000-point grid cost 0.46 s of CPU, with one 0.16 s.
torch.set_num_threads(1)
threadpool_limits(1, user_api="blas")
# Bounds that keep a fit on a handful of points sane: features live in about [0, 1].
LENGTHSCALE_BOUNDS = (0.01, 5.0)
OUTPUTSCALE_BOUNDS = (1e-3, 20.0)
NOISE_BOUNDS = (1e-6, 0.5)


@dataclass(frozen=True)
class Hypers:
    lengthscale: tuple[float, ...]  # one per feature dimension
    outputscale: float  # s^2
    noise: float  # Gaussian noise variance
    mean: float = 0.0  # the constant mean (ignored with a zero mean)

    def as_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def se_kernel(dim: int) -> ScaleKernel:
    """k(a, b) = s^2 exp(-sum_k (a_k - b_k)^2 / (2 l_k^2))."""
    return ScaleKernel(RBFKernel(ard_num_dims=dim, lengthscale_constraint=Interval(*LENGTHSCALE_BOUNDS)),
                       outputscale_constraint=Interval(*OUTPUTSCALE_BOUNDS))


def _tensor(a: np.ndarray) -> torch.Tensor:
    return torch.as_tensor(np.asarray(a, dtype=float), dtype=DTYPE)


def build_gp(x: np.ndarray, y: np.ndarray, hypers: Hypers, zero_mean: bool = False) -> SingleTaskGP:
    """A GP on features ``x`` (n, f) and targets ``y`` (n,), with the given hyperparameters."""
    dim = x.shape[1]
    kernel = se_kernel(dim)
    likelihood = GaussianLikelihood(noise_constraint=Interval(*NOISE_BOUNDS))
    mean = ZeroMean() if zero_mean else ConstantMean()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # BoTorch warns about unstandardized inputs: ours are features
        gp = SingleTaskGP(_tensor(x), _tensor(y).unsqueeze(-1), likelihood=likelihood, covar_module=kernel,
                          mean_module=mean, outcome_transform=None, input_transform=None)
    set_hypers(gp, hypers)
    gp.eval()
    return gp


def set_hypers(gp: SingleTaskGP, hypers: Hypers) -> None:
    dim = gp.covar_module.base_kernel.ard_num_dims
    ls = hypers.lengthscale if len(hypers.lengthscale) == dim else (hypers.lengthscale[0],) * dim
    gp.covar_module.base_kernel.lengthscale = torch.tensor(_inside(ls, LENGTHSCALE_BOUNDS), dtype=DTYPE)
    gp.covar_module.outputscale = torch.tensor(_inside((hypers.outputscale,), OUTPUTSCALE_BOUNDS)[0], dtype=DTYPE)
    gp.likelihood.noise = torch.tensor(_inside((hypers.noise,), NOISE_BOUNDS), dtype=DTYPE)
    if isinstance(gp.mean_module, ConstantMean):
        gp.mean_module.constant = torch.tensor(hypers.mean, dtype=DTYPE)


def neg_log_likelihood(theta: np.ndarray, sq: np.ndarray, y: np.ndarray, constant: bool) -> tuple[float, np.ndarray]:
    """-log p(y | theta) / n and its gradient, for theta = [log l_1..l_d, log s^2, log noise, (mean)] and
    ``sq`` the (n*n, d) squared differences of the inputs per dimension. With K = s^2 exp(-sum_k sq_k / 2l_k^2)
    + noise I, alpha = K^-1 r and W = K^-1 - alpha alpha^T: d/dtheta = tr(W dK/dtheta) / 2n."""
    n = len(y)
    dim = sq.shape[1]
    inv_ls2 = np.exp(-2.0 * theta[:dim])
    k_f = np.exp(theta[dim] - 0.5 * (sq @ inv_ls2)).reshape(n, n)
    noise = math.exp(theta[dim + 1])
    chol = np.linalg.cholesky(k_f + noise * np.eye(n))
    r = y - (theta[dim + 2] if constant else 0.0)
    alpha = solve_triangular(chol.T, solve_triangular(chol, r, lower=True), lower=False)
    nll = (0.5 * r @ alpha + np.log(np.diagonal(chol)).sum()) / n + 0.5 * math.log(2 * math.pi)
    chol_inv = solve_triangular(chol, np.eye(n), lower=True)
    w = chol_inv.T @ chol_inv - np.outer(alpha, alpha)
    wk = (w * k_f).reshape(-1)
    grad = np.empty_like(theta)
    grad[:dim] = 0.5 * (wk @ sq) * inv_ls2 / n  # dK/dlog l_k = K_f * sq_k / l_k^2
    grad[dim] = 0.5 * wk.sum() / n  # dK/dlog s^2 = K_f
    grad[dim + 1] = 0.5 * noise * np.trace(w) / n  # dK/dlog noise = noise I
    if constant:
        grad[dim + 2] = -alpha.sum() / n
    return float(nll), grad


def _inside(values: tuple[float, ...], bounds: tuple[float, float]) -> tuple[float, ...]:
    """``values`` clamped just inside ``bounds`` (gpytorch's Interval constraints exclude the ends)."""
    lo, hi = bounds
    return tuple(min(max(v, lo * 1.001), hi * 0.999) for v in values)


def hypers_of(gp: SingleTaskGP) -> Hypers:
    mean = float(gp.mean_module.constant.detach()) if isinstance(gp.mean_module, ConstantMean) else 0.0
    return Hypers(
        lengthscale=tuple(float(v) for v in gp.covar_module.base_kernel.lengthscale.detach().reshape(-1)),
        outputscale=float(gp.covar_module.outputscale.detach()),
        noise=float(gp.likelihood.noise.detach().reshape(-1)[0]),
        mean=mean,
    )


def fit(gp: SingleTaskGP) -> str | None:
    """Maximize the exact marginal likelihood of ``gp`` over its hyperparameters, in place (the objective
    of BoTorch's ``fit_gpytorch_mll``: gpytorch's ExactMarginalLogLikelihood, these models carry no
    priors). Returns None, or why the fit failed (then the hyperparameters stay as they were).

    The likelihood is written out over log-hyperparameters and handed to L-BFGS-B with the
    bounds as box constraints: for the tens of points a study has, gpytorch's generic path spends about
    5 ms of overhead per evaluation (a 50-point fit took 0.3-0.5 s CPU, most of a proposal) where this one
    spends about 0.3 ms. One deterministic start (the current values): restarts from random draws would make
    proposals depend on the global seed."""
    before = hypers_of(gp)
    x = gp.train_inputs[0].detach().numpy()
    y = gp.train_targets.detach().numpy()
    n, dim = x.shape
    constant = isinstance(gp.mean_module, ConstantMean)
    theta0 = np.array([*np.log(_inside(before.lengthscale, LENGTHSCALE_BOUNDS)),
                       math.log(_inside((before.outputscale,), OUTPUTSCALE_BOUNDS)[0]),
                       math.log(_inside((before.noise,), NOISE_BOUNDS)[0]), *([before.mean] if constant else [])])
    bounds = ([tuple(map(math.log, LENGTHSCALE_BOUNDS))] * dim + [tuple(map(math.log, OUTPUTSCALE_BOUNDS)),
              tuple(map(math.log, NOISE_BOUNDS))] + ([(None, None)] if constant else []))
    sq = ((x[:, None, :] - x[None, :, :]) ** 2).reshape(n * n, dim)  # fixed over the fit

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        return neg_log_likelihood(theta, sq, y, constant)

    try:
        result = minimize(objective, theta0, jac=True, method="L-BFGS-B", bounds=bounds)
        theta = result.x
        if not np.all(np.isfinite(theta)):
            raise ValueError("the fit left the finite range")
    except Exception as exc:  # a failed fit must not stop a proposal: keep the previous values
        set_hypers(gp, before)
        return f"{type(exc).__name__}: {exc}"
    set_hypers(gp, Hypers(lengthscale=tuple(float(v) for v in np.exp(theta[:dim])),
                          outputscale=float(np.exp(theta[dim])), noise=float(np.exp(theta[dim + 1])),
                          mean=float(theta[dim + 2]) if constant else 0.0))
    return None


def posterior(gp: SingleTaskGP, x: np.ndarray, chunk: int = 131072) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation of the latent function at each row of ``x`` (m, f), each
    point on its own (no joint covariance). Computed from the GP's Cholesky factor directly: BoTorch's
    batched posterior costs about 5 us per point, too slow for a 250,000-point grid every proposal."""
    h = hypers_of(gp)
    x_train = gp.train_inputs[0].detach().numpy()
    y_train = gp.train_targets.detach().numpy()
    ls = np.asarray(h.lengthscale)
    k_train = _se(x_train / ls, x_train / ls, h.outputscale) + h.noise * np.eye(len(x_train))
    chol = np.linalg.cholesky(k_train)
    alpha = solve_triangular(chol.T, solve_triangular(chol, y_train - h.mean, lower=True), lower=False)
    means, stds = [], []
    for start in range(0, len(x), chunk):
        k_star = _se(np.asarray(x[start:start + chunk], dtype=float) / ls, x_train / ls, h.outputscale)
        v = solve_triangular(chol, k_star.T, lower=True, check_finite=False)
        means.append(h.mean + k_star @ alpha)
        stds.append(np.sqrt(np.maximum(h.outputscale - np.einsum("ij,ij->j", v, v), 1e-12)))
    if not means:
        return np.empty(0), np.empty(0)
    return np.concatenate(means), np.concatenate(stds)


def _se(a: np.ndarray, b: np.ndarray, outputscale: float) -> np.ndarray:
    """s^2 exp(-|a - b|^2 / 2) between rows of already length-scaled inputs (in place on one (m, n) array:
    on a 100,000-row grid the temporaries cost more than the arithmetic)."""
    out = a @ b.T  # becomes -|a - b|^2 / 2 + log(s^2), then its exp
    out -= 0.5 * np.einsum("ij,ij->i", a, a)[:, None]
    out -= 0.5 * np.einsum("ij,ij->i", b, b)[None, :]
    np.minimum(out, 0.0, out=out)
    out += math.log(outputscale)
    return np.exp(out, out=out)
