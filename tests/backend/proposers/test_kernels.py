"""The kernel registry: each kernel one class registered once, the rest of the service reading it from there."""

from __future__ import annotations

import numpy as np
import pytest
from dogbo.proposers import kernels
from dogbo.proposers.base import Observation
from dogbo.proposers.bo_proposer import BOProposer, BOSettings
from dogbo.proposers.kernels import KERNELS, MODEL_KERNELS, Dog, get_kernel
from dogbo.studies.schemas import CHOICE_HELP, StudyCreate
from pydantic import ValidationError

from tests.backend.proposers.test_proposers import synthetic

PARAMS = ["a", "b", "c", "d", "e", "f"]


def test_every_kernel_says_what_it_is_and_its_features_match_their_names():
    grid, cost = synthetic(3, n=64)
    obs = [Observation(i, list(grid.points[i]), float(cost[i]), None) for i in (0, 5, 9)]
    assert list(KERNELS) == ["dog_cost", "dog", "dog_adjusted", "dog_ard", "se", "random"]
    assert MODEL_KERNELS == ("dog_cost", "dog", "dog_adjusted", "dog_ard", "se")
    assert [n for n, k in KERNELS.items() if k.log_cost] == ["dog_cost"]
    assert [n for n, k in KERNELS.items() if not k.simulated] == ["se", "random"]
    for name in MODEL_KERNELS:
        k = get_kernel(name)
        assert k.help and CHOICE_HELP["kernel"][name] == k.help
        f = k.features(grid, obs)
        assert f.grid.shape == (64, len(k.feature_names(PARAMS))) and f.train.shape == (3, f.dim), name
        assert len(k.default_lengthscales(f.dim)) == f.dim
        scales = k.parameter_lengthscales(tuple(range(f.dim)), len(PARAMS))
        assert len(scales) == len(PARAMS)
    # dog_cost: phi, its two quality terms, then the parameters, each with its own default length scale.
    assert get_kernel("dog_cost").default_lengthscales(9) == (0.2, 0.3, 0.3, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5)
    assert get_kernel("dog_cost").parameter_lengthscales(tuple(range(9)), 6) == [3, 4, 5, 6, 7, 8]
    assert get_kernel("se").default_lengthscales(6) == (0.5,) * 6
    assert get_kernel("dog").parameter_lengthscales((0.2,), 6) == [None] * 6
    with pytest.raises(ValueError, match="unknown kernel 'matern'; known: dog_cost, dog, dog_adjusted"):
        get_kernel("matern")


class HalfPhi(Dog):
    """A kernel a lab might add: the DoG kernel on phi's square root (phi is scaled to [0, 1] already)."""

    name = "half_phi"
    help = "DoG on the square root of the simulated phi"

    def features(self, grid, observations):  # type: ignore[no-untyped-def]
        f = super().features(grid, observations)
        return type(f)("half_phi", np.sqrt(f.grid), np.sqrt(f.train), f.info)


def test_a_kernel_added_in_one_place_is_known_everywhere(monkeypatch):
    monkeypatch.setitem(KERNELS, "half_phi", HalfPhi())
    monkeypatch.setattr(kernels, "MODEL_KERNELS", (*kernels.MODEL_KERNELS, "half_phi"))
    monkeypatch.setattr("dogbo.proposers.bo_proposer.MODEL_KERNELS", kernels.MODEL_KERNELS)
    spec = StudyCreate.model_validate({"name": "k", "space": "raibert5d", "kernel": "half_phi"})
    assert spec.kernel == "half_phi"
    grid, _ = synthetic(4, n=128)
    top = np.argsort(-grid.phi)[:2]
    obs = [Observation(int(i), list(grid.points[i]), c, None) for i, c in zip(top, (5.0, 8.0), strict=True)]
    (p,) = BOProposer(BOSettings(kernel="half_phi")).propose(grid, np.arange(128), obs, [], 1,
                                                             np.random.default_rng(0))
    assert p.origin == "bo" and p.seen["kernel"] == "half_phi" and len(p.seen["feature"]) == 1
    monkeypatch.undo()
    with pytest.raises(ValidationError, match="unknown kernel 'half_phi'"):
        StudyCreate.model_validate({"name": "k", "space": "raibert5d", "kernel": "half_phi"})


def test_the_api_lists_the_registries(server):
    with server.client() as api:
        meta = api._call("GET", "/spaces")
    assert meta["kernels"] == list(KERNELS)
    assert meta["choices"] == CHOICE_HELP
    assert list(meta["choices"]) == ["kernel", "acquisition", "hyper_policy", "cost_kind"]
    assert meta["defaults"] == {"kernel": "dog_cost", "acquisition": "log_ei", "hyper_policy": "gated",
                                "cost_kind": "hardware"}
