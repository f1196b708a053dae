"""Sobol sampling of a parameter space and the walking landscape of the samples."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from dogbo_sim.contract import JobResult, JobSpec, iter_batch
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant


def sobol_points(space_name: str, n: int, seed: int) -> np.ndarray:
    """``n`` scrambled-Sobol points in the space's bounds (deterministic given the seed)."""
    space = get_space(space_name)
    # Draw the enclosing power of two (Sobol's balance needs it) and keep the first n: a prefix of the
    # same sequence, so a smaller grid is a subset of a larger one with the same seed.
    m = max(0, int(np.ceil(np.log2(max(n, 1)))))
    unit = qmc.Sobol(d=space.dim, scramble=True, seed=seed).random_base2(m)[:n]
    # Guard against rounding just past a bound.
    return np.clip(space.from_unit(unit), space.lower, space.upper)


def specs_for(points: np.ndarray, space: str, profile: str, seconds: float,
              variant: ModelVariant | None = None) -> list[JobSpec]:
    v = variant or ModelVariant()
    return [JobSpec(space=space, params=[float(x) for x in p], profile=profile, seconds=seconds, variant=v)
            for p in points]


def _chunk(specs: list[JobSpec]) -> list[JobResult]:
    return list(iter_batch(specs))


def evaluate_parallel(specs: list[JobSpec], workers: int, chunk: int = 25,
                      on_result: Callable[[int], None] | None = None) -> list[JobResult]:
    """Evaluate specs on a local process pool, in order; ``on_result(n)`` after each finished chunk."""
    chunks = [specs[i:i + chunk] for i in range(0, len(specs), chunk)]
    if workers <= 1:
        out: list[JobResult] = []
        for c in chunks:
            out += _chunk(c)
            if on_result:
                on_result(len(c))
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        results: list[JobResult] = []
        for part in _ordered(pool, chunks):
            results += part
            if on_result:
                on_result(len(part))
        return results


def _ordered(pool: ProcessPoolExecutor, chunks: list[list[JobSpec]]) -> Iterator[list[JobResult]]:
    futures = [pool.submit(_chunk, c) for c in chunks]
    for f in futures:
        yield f.result()


@dataclass(frozen=True)
class LandscapeSummary:
    n: int
    walked: int
    phi: np.ndarray
    cost: np.ndarray
    fell: np.ndarray

    @property
    def walk_fraction(self) -> float:
        return self.walked / self.n if self.n else 0.0

    def histogram(self, bins: int = 12) -> tuple[np.ndarray, np.ndarray]:
        return np.histogram(self.phi, bins=bins)


def summarize(results: list[JobResult]) -> LandscapeSummary:
    fell = np.array([r.record.fell for r in results])
    return LandscapeSummary(
        n=len(results), walked=int((~fell).sum()),
        phi=np.array([r.dog.phi for r in results]),
        cost=np.array([r.costs.simulation for r in results]),
        fell=fell,
    )
