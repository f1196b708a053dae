"""The Gaussian processes of the proposers (BoTorch SingleTaskGP): an SE kernel with ARD over whatever
features the kernel choice maps a controller to, a constant (or zero) mean and Gaussian noise."""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
import torch
from botorch.fit import fit_gpytorch_mll
from botorch.models import SingleTaskGP
from gpytorch.constraints import Interval
from gpytorch.kernels import RBFKernel, ScaleKernel
from gpytorch.likelihoods import GaussianLikelihood
from gpytorch.means import ConstantMean, ZeroMean
from gpytorch.mlls import ExactMarginalLogLikelihood
from scipy.linalg import solve_triangular

DTYPE = torch.float64
# The GPs here hold tens of points: torch's intra-op threads only add contention with the simulation
# workers and the web server (a 20-point fit takes 3x longer with two threads on a busy 2-core machine).
torch.set_num_threads(1)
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
    lo, hi = LENGTHSCALE_BOUNDS
    gp.covar_module.base_kernel.lengthscale = torch.tensor([min(max(v, lo * 1.001), hi * 0.999) for v in ls],
                                                           dtype=DTYPE)
    lo, hi = OUTPUTSCALE_BOUNDS
    gp.covar_module.outputscale = torch.tensor(min(max(hypers.outputscale, lo * 1.001), hi * 0.999), dtype=DTYPE)
    lo, hi = NOISE_BOUNDS
    gp.likelihood.noise = torch.tensor([min(max(hypers.noise, lo * 1.001), hi * 0.999)], dtype=DTYPE)
    if isinstance(gp.mean_module, ConstantMean):
        gp.mean_module.constant = torch.tensor(hypers.mean, dtype=DTYPE)


def hypers_of(gp: SingleTaskGP) -> Hypers:
    mean = float(gp.mean_module.constant.detach()) if isinstance(gp.mean_module, ConstantMean) else 0.0
    return Hypers(
        lengthscale=tuple(float(v) for v in gp.covar_module.base_kernel.lengthscale.detach().reshape(-1)),
        outputscale=float(gp.covar_module.outputscale.detach()),
        noise=float(gp.likelihood.noise.detach().reshape(-1)[0]),
        mean=mean,
    )


def fit(gp: SingleTaskGP) -> str | None:
    """Maximize the marginal likelihood in place; returns None, or why the fit failed (then the
    hyperparameters stay as they were)."""
    before = hypers_of(gp)
    gp.train()
    mll = ExactMarginalLogLikelihood(gp.likelihood, gp)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # One attempt: BoTorch's retries restart from random draws, which would make proposals depend
            # on the global torch seed.
            fit_gpytorch_mll(mll, max_attempts=1)
    except Exception as exc:  # a failed fit must not stop a proposal: keep the previous values
        set_hypers(gp, before)
        gp.eval()
        return f"{type(exc).__name__}: {exc}"
    gp.eval()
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
