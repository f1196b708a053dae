"""GET /studies/{id}/model on a real server: trials posted with known costs, the answer recomputed here from
the study's own data (grid rows, trials) and the hyperparameters the server reports."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from dogbo.proposers import gp as gps
from scipy.stats import qmc

PROFILE_TARGET = 0.4  # the shared study's profile "0.4x10"
# A walk of three steps at 0.4 + c w (w of norm 1, its entries apart) costs c. Three steps cover the 6 s trial (a
# one-step walk is refused: trials.plausibility), and differing steps raise no flag.
STEP_SHARES = np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)


def known_cost(u: np.ndarray) -> float:
    """The cost depends on the first parameter alone (normalized to [0, 1] by the box)."""
    return float(0.3 + 2.0 * u[0])


def run_manual(api, study_id: int, params: list[float], cost: float) -> None:
    t = api.add_manual_trial(study_id, params)
    t = api.approve(t.id, t.version)
    t = api.start(t.id, t.version)
    api.post_result(t.id, t.version, fell=False, step_speeds=[float(v) for v in PROFILE_TARGET + cost * STEP_SHARES])


def get_model(server, study_id: int, token: str | None = None, **params) -> httpx.Response:
    return httpx.get(f"{server.url}/api/v1/studies/{study_id}/model", params=params, timeout=60,
                     headers={"Authorization": f"Bearer {token or server.token}"})


def new_study(api, ready_study: dict, name: str, kernel: str) -> int:
    return api.create_study({"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 6, "kernel": kernel,
                             "hyper_policy": "learned", "grid_id": ready_study["grid_id"], "neighbourhood": 0,
                             "robot": {"kind": "stand-in"}, "trial_budget": 40}).id


@pytest.fixture(scope="module")
def se_study(server, ready_study) -> dict:
    """An SE study with 10 manual trials whose cost depends on the first parameter alone."""
    with server.client() as api:
        space = httpx.get(f"{server.url}/api/v1/spaces", headers={"Authorization": f"Bearer {server.token}"}
                          ).json()["spaces"]["raibert5d"]
        lower, upper = np.array(space["lower"]), np.array(space["upper"])
        sid = new_study(api, ready_study, "model: cost on the first parameter", "se")
        units = qmc.Sobol(5, seed=11).random(16)[:10]
        for u in units:
            run_manual(api, sid, list(lower + u * (upper - lower)), known_cost(u))
        viewer = httpx.post(f"{server.url}/api/v1/tokens", json={"name": "model viewer", "role": "viewer"},
                            headers={"Authorization": f"Bearer {server.token}"}).json()["token"]
    return {"id": sid, "lower": lower, "upper": upper, "names": space["names"], "viewer": viewer}


@pytest.mark.slow
def test_importance_puts_the_parameter_the_cost_depends_on_first(server, se_study):
    r = get_model(server, se_study["id"], token=se_study["viewer"])  # a viewer may read it
    assert r.status_code == 200, r.text
    m = r.json()
    assert m["kernel"] == "se" and m["scale"] == "cost" and m["observations"] == 10 and m["fitted"]
    first = m["importance"][0]
    assert first["parameter"] == se_study["names"][0] and first["first_order"] > 0.7, m["importance"]
    assert all(p["first_order"] < 0.15 for p in m["importance"][1:]), m["importance"]
    # SE's length scales are over the parameters: the one the cost depends on is the shortest.
    assert first["lengthscale"] == min(p["lengthscale"] for p in m["importance"])
    # Its slice rises with it: the cheapest bin is the first, the dearest the last.
    cut = m["slices"][0]
    assert cut["parameter"] == se_study["names"][0] and len(cut["edges"]) == len(cut["mean"]) + 1
    assert np.argmin(cut["mean"]) == 0 and np.argmax(cut["mean"]) == len(cut["mean"]) - 1
    assert all(lo <= mu <= hi for lo, mu, hi in zip(cut["lower"], cut["mean"], cut["upper"], strict=True))
    assert len(m["trials"]) == 10 and not any(t["fell"] for t in m["trials"])  # (trial 2 is the auto-proposal)


def se_refit(se_study: dict, m: dict, keep: np.ndarray | None = None):
    """The SE model rebuilt here: normalized parameters, standardized costs, the reported hyperparameters."""
    x = (np.array([t["params"] for t in m["trials"]]) - se_study["lower"]) / (se_study["upper"] - se_study["lower"])
    cost = np.array([t["cost"] for t in m["trials"]])
    mean, std = cost.mean(), cost.std()
    h = gps.Hypers(lengthscale=tuple(m["hypers"]["lengthscale"]), outputscale=m["hypers"]["outputscale"],
                   noise=m["hypers"]["noise"], mean=m["hypers"]["mean"])
    keep = np.ones(len(cost), dtype=bool) if keep is None else keep
    return gps.Predictor.of(gps.build_gp(x[keep], (cost[keep] - mean) / std, h)), x, mean, std, h


@pytest.mark.slow
def test_the_model_is_the_one_the_next_proposal_uses(server, se_study):
    m = get_model(server, se_study["id"]).json()
    with server.client() as api:
        (made,) = api.propose(se_study["id"])
    assert made.origin == "bo" and made.proposal["observations"] == m["observations"]
    assert made.proposal["hypers"] == pytest.approx(m["hypers"], rel=1e-12)


@pytest.mark.slow
def test_leave_one_out_equals_a_refit_without_the_trial(server, se_study):
    m = get_model(server, se_study["id"]).json()
    for i, t in enumerate(m["trials"]):
        pred, x, mean, std, h = se_refit(se_study, m, keep=np.arange(len(m["trials"])) != i)
        mu, sd = pred.at(x[[i]])
        assert t["loo_mean"] == pytest.approx(mu[0] * std + mean, rel=1e-6)
        assert (t["loo_upper"] - t["loo_lower"]) / 2 == pytest.approx(np.sqrt(sd[0] ** 2 + h.noise) * std, rel=1e-6)
        assert t["cost"] == pytest.approx(known_cost((np.array(t["params"]) - se_study["lower"])
                                                     / (se_study["upper"] - se_study["lower"])))
    errors = np.array([t["cost"] - t["loo_mean"] for t in m["trials"]])
    assert m["loo"]["rmse"] == pytest.approx(float(np.sqrt(np.mean(errors**2))))
    assert m["loo"]["spearman"] > 0.8  # a cost linear in one parameter is predicted in order


@pytest.mark.slow
def test_the_map_bins_the_predictions_of_the_grid_candidates(server, ready_study, se_study):
    names = se_study["names"]
    m = get_model(server, se_study["id"], x=names[3], y=names[1], bins=3).json()
    c = m["contour"]
    assert (c["x"], c["y"], c["x_index"], c["y_index"]) == (names[3], names[1], 3, 1)
    with server.client() as api:
        grid = api.grid_points(ready_study["grid_id"], indices=list(range(96)))
        held = {t.grid_index for t in api.trials(se_study["id"], limit=100).items if t.grid_index is not None}
    rows = [r for r in grid.indices if r not in held]  # the whole space is the safe box here
    assert m["points"] == {"candidates": len(rows), "used": len(rows), "subsampled": False}
    pred, _, mean, std, _ = se_refit(se_study, m)
    pts = np.array(grid.params)[rows]
    mu = pred.at((pts - se_study["lower"]) / (se_study["upper"] - se_study["lower"]))[0] * std + mean
    u = (pts - se_study["lower"]) / (se_study["upper"] - se_study["lower"])
    cx, cy = np.minimum((u[:, 3] * 3).astype(int), 2), np.minimum((u[:, 1] * 3).astype(int), 2)
    for r in range(3):
        for k in range(3):
            inside = (cy == r) & (cx == k)
            assert c["count"][r][k] == inside.sum()
            if inside.any():
                assert c["mean"][r][k] == pytest.approx(mu[inside].mean(), rel=1e-6)
                assert c["best"][r][k] == pytest.approx(mu[inside].min(), rel=1e-6)
            else:
                assert c["mean"][r][k] is None
    assert c["x_edges"] == pytest.approx(np.linspace(se_study["lower"][3], se_study["upper"][3], 4).tolist())
    # By default the map shows the two most important parameters.
    default = get_model(server, se_study["id"]).json()["contour"]
    assert default["x"] == m["importance"][0]["parameter"] and default["y"] == m["importance"][1]["parameter"]
    assert len(default["count"]) == len(default["count"][0]) == round(np.sqrt(len(rows) / 4))  # ~4 points a cell
    top = m["importance"][0]["parameter"]
    only_y = get_model(server, se_study["id"], y=top).json()["contour"]  # x: the most important left
    assert (only_y["x"], only_y["y"]) == (m["importance"][1]["parameter"], top)


@pytest.mark.slow
def test_no_model_yet_and_bad_parameters_say_why(server, ready_study, se_study):
    with server.client() as api:
        fresh = new_study(api, ready_study, "model: one trial", "dog_cost")
        r = get_model(server, fresh)
        assert r.status_code == 409 and "needs 2 scored trials" in r.json()["error"] and r.json()["observations"] == 0
        run_manual(api, fresh, list(se_study["lower"] + 0.5 * (se_study["upper"] - se_study["lower"])), 1.0)
        assert "has 1" in get_model(server, fresh).json()["error"]
        t = api.add_manual_trial(fresh, list(se_study["lower"] + 0.2 * (se_study["upper"] - se_study["lower"])))
        t = api.start(t.id, api.approve(t.id, t.version).version)
        api.post_result(t.id, t.version, fell=True, x_fall=3.0)
        m = get_model(server, fresh).json()  # two scored: a model, on log(1 + cost) for dog_cost
        assert m["scale"] == "log(1 + cost)" and [x["fell"] for x in m["trials"]] == [False, True]
        assert [x["cost"] for x in m["trials"]] == pytest.approx([1.0, 97.0])
        assert m["feature_names"][:3] == ["phi", "speed error", "transport per step"]
        assert len(m["hypers"]["lengthscale"]) == 3 + 5 and all(p["lengthscale"] for p in m["importance"])
        randomly = new_study(api, ready_study, "model: random", "random")
        r = get_model(server, randomly)
        assert r.status_code == 409 and "no model" in r.json()["error"]
    r = get_model(server, se_study["id"], x="stiffness of nothing")
    assert r.status_code == 422 and "not a parameter" in r.json()["error"]
    name = se_study["names"][2]
    r = get_model(server, se_study["id"], x=name, y=name)
    assert r.status_code == 422 and "two different parameters" in r.json()["error"]
    assert get_model(server, se_study["id"], bins=1).status_code == 422
    assert get_model(server, 987654).status_code == 404
    assert httpx.get(f"{server.url}/api/v1/studies/{se_study['id']}/model").status_code == 401
