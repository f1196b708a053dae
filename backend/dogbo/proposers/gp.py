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


# Rows per block of the posterior: a (rows, n) kernel block and its products stay in a core's L2 cache (one
# block of 100,000 rows made the posterior at 50 observations 1.8 times slower).
CHUNK = 2048
EPS32 = float(np.finfo(np.float32).eps)
# Below the normal range (about 1e-308 in float64, 1e-38 in float32) exp, the products and the squares after
# it run 5-10 times slower: a short fitted length scale on a 250,000-point grid put a third of the kernel
# there (the float64 posterior took 0.26 s instead of 0.08). So log k is floored (k = e^-300 or e^-25
# instead of less: float32 squares of |W k| stay normal) and float32 weights under 1e-12 of the largest are
# zeroed; ``screen``'s bounds count both (e^-25 is under 3% of its rounding bound at the smallest outputscale).
LOG_K_FLOOR = -300.0
LOG_K_FLOOR32 = -25.0
WEIGHT_FLOOR32 = 1e-12


@dataclass(frozen=True)
class Predictor:
    """A GP's posterior at new points, from what it needs computed once in float64: the training inputs
    centred and divided by the length scales (small numbers, so that distances keep their digits),
    alpha = K^-1 (y - m) and W = L^-1 (K = L L^T). Then mean = m + k^T alpha and var = s^2 - |W k|^2, both
    from one matrix product per block of rows (BoTorch's batched posterior costs about 5 us per point, too
    slow for a 250,000-point grid every proposal; a triangular solve per block, twice this one)."""

    centre: np.ndarray  # (f,)
    lengthscale: np.ndarray  # (f,)
    x: np.ndarray  # (n, f + 2): the scaled training inputs b, then 1 and log(s^2) - |b|^2 / 2 (``_log_k``)
    alpha: np.ndarray  # (n,)
    w: np.ndarray  # (n, n)
    mean: float
    outputscale: float
    weights: np.ndarray  # (n, n + 1): [W^T, alpha]
    weights32: np.ndarray  # (n, n + 2): [W^T, alpha, |alpha|] in float32, the tiniest zeroed

    @classmethod
    def of(cls, gp: SingleTaskGP) -> Predictor:
        h = hypers_of(gp)
        x_train = gp.train_inputs[0].detach().numpy()
        y_train = gp.train_targets.detach().numpy()
        ls = np.asarray(h.lengthscale, dtype=float)
        centre = x_train.mean(axis=0)
        xs = (x_train - centre) / ls
        chol = np.linalg.cholesky(_se(xs, xs, h.outputscale) + h.noise * np.eye(len(xs)))
        w = solve_triangular(chol, np.eye(len(xs)), lower=True)
        alpha = w.T @ (w @ (y_train - h.mean))
        aug = np.hstack([xs, np.ones((len(xs), 1)), (math.log(h.outputscale) - 0.5 * (xs * xs).sum(1))[:, None]])
        weights = np.hstack([w.T, alpha[:, None]])
        weights32 = np.hstack([weights, np.abs(alpha)[:, None]])
        weights32[np.abs(weights32) < WEIGHT_FLOOR32 * np.abs(weights32).max(initial=0.0)] = 0.0
        return cls(centre=centre, lengthscale=ls, x=aug, alpha=alpha, w=w, mean=h.mean, outputscale=h.outputscale,
                   weights=weights, weights32=weights32.astype(np.float32))

    def _log_k(self, x: np.ndarray, floor: float, out: np.ndarray | None = None) -> np.ndarray:
        """log k(x_i, x_train_j), (m, n), at least ``floor``, as one float64 product [a, -|a|^2 / 2, 1] .
        [b, 1, log s^2 - |b|^2 / 2] of centred and scaled inputs (|a|, |b| of tens at most: the cancellation
        costs about 1e-13), into ``out`` (float32 for ``screen``) or a new float64 array."""
        a = (np.asarray(x, dtype=float) - self.centre) / self.lengthscale
        aug = np.hstack([a, -0.5 * np.einsum("ij,ij->i", a, a)[:, None], np.ones((len(a), 1))])
        prod = aug @ self.x.T
        return np.clip(prod, floor, math.log(self.outputscale), out=prod if out is None else out, casting="same_kind")

    def mean_at(self, x: np.ndarray) -> np.ndarray:
        """The posterior mean alone (float64)."""
        out = np.empty(len(x))
        for s in range(0, len(x), CHUNK):
            out[s:s + CHUNK] = np.exp(self._log_k(x[s:s + CHUNK], LOG_K_FLOOR)) @ self.alpha
        return out + self.mean

    def at(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and standard deviation of the latent function at each row of ``x`` (m, f), each point
        on its own (no joint covariance), in float64."""
        n = len(self.alpha)
        mean, var = np.empty(len(x)), np.empty(len(x))
        for s in range(0, len(x), CHUNK):
            g = np.exp(self._log_k(x[s:s + CHUNK], LOG_K_FLOOR)) @ self.weights
            mean[s:s + CHUNK] = g[:, n]
            var[s:s + CHUNK] = np.einsum("ij,ij->i", g[:, :n], g[:, :n])
        return mean + self.mean, np.sqrt(np.maximum(self.outputscale - var, 1e-12))

    def screen(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The posterior as ``at`` gives it but with the kernel block and its products in float32 (at 50
        observations a fifth less CPU: the float32 product costs half the float64 one), and per-point bounds
        on what that rounding can change: (mean, var, mean_error, var_error) with |mean - float64 mean| <=
        mean_error and |var - float64 var| <= var_error (worst case), so that a caller can recompute in
        float64 exactly the points whose order it could change."""
        n = len(self.alpha)
        s2 = self.outputscale
        mean, var, abs_k, norm_k = (np.empty(len(x)) for _ in range(4))
        k = np.empty((min(CHUNK, len(x)), n), dtype=np.float32)
        for s in range(0, len(x), CHUNK):
            kb = k[:len(x[s:s + CHUNK])]
            np.exp(self._log_k(x[s:s + CHUNK], LOG_K_FLOOR32, out=kb), out=kb)
            g = kb @ self.weights32
            mean[s:s + CHUNK] = g[:, n]
            abs_k[s:s + CHUNK] = g[:, n + 1]
            var[s:s + CHUNK] = np.einsum("ij,ij->i", g[:, :n], g[:, :n])
            norm_k[s:s + CHUNK] = np.einsum("ij,ij->i", kb, kb)
        mean += self.mean  # in float64, as is the difference below
        norm_v = np.sqrt(var)
        var = s2 - var
        norm_k = np.sqrt(norm_k)
        # Rounding, worst case (u = eps / 2): each k_ij above the floor carries the rounding of its exponent
        # to float32 (u |log k|) and exp's own (3 ulp at most; 4 with the float64 exponent's own error, under
        # 1e-10): a relative error under rel, with |log k| <= max(25, |log s^2|); a floored one is off by at
        # most e^-25. A float32 product of length n adds at most (n + 1) u of the sum of |terms| (Higham's
        # gamma_n and the weights' rounding), so for v = W k: |v' - v| <= dv with the norms of W and |W|;
        # then | |v'|^2 - |v|^2 | <= dv (2 |v'| + 3 dv), plus the float32 sum of squares' own rounding.
        u = EPS32 / 2
        rel = EPS32 * (max(-LOG_K_FLOOR32, abs(math.log(s2))) / 2 + 4.0)
        gamma = (n + 2) * u
        floor = math.exp(LOG_K_FLOOR32)
        zeroed = WEIGHT_FLOOR32 * float(np.abs(self.weights).max(initial=0.0))  # per zeroed weight, times k
        abs_k *= 1 + 2 * gamma  # the computed sum of |alpha_j| k_ij, made an upper bound of the exact one
        norm_k *= 1 + 2 * gamma
        mean_error = ((rel + gamma) * abs_k + math.sqrt(n) * zeroed * norm_k + floor * float(np.abs(self.alpha).sum())
                      + 2 * u * abs(self.mean))
        w2, w_abs2 = float(np.linalg.norm(self.w, 2)), float(np.linalg.norm(np.abs(self.w), 2))
        dv = w2 * (rel * norm_k + math.sqrt(n) * floor) + (gamma * w_abs2 + n * zeroed) * norm_k
        var_error = dv * (2 * norm_v + 3 * dv) + gamma * norm_v**2 + 2 * u * s2
        return mean, var, mean_error, var_error


def posterior(gp: SingleTaskGP, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and standard deviation of the latent function at each row of ``x`` (m, f), each
    point on its own (no joint covariance), in float64 (``Predictor.at``)."""
    return Predictor.of(gp).at(x)


def posterior_mean(gp: SingleTaskGP, x: np.ndarray) -> np.ndarray:
    return Predictor.of(gp).mean_at(x)


def _se(a: np.ndarray, b: np.ndarray, outputscale: float) -> np.ndarray:
    """s^2 exp(-|a - b|^2 / 2) between rows of already length-scaled inputs."""
    out = a @ b.T  # becomes -|a - b|^2 / 2 + log(s^2), then its exp
    out -= 0.5 * np.einsum("ij,ij->i", a, a)[:, None]
    out -= 0.5 * np.einsum("ij,ij->i", b, b)[None, :]
    np.minimum(out, 0.0, out=out)
    out += math.log(outputscale)
    return np.exp(out, out=out)
