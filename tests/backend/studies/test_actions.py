"""What a caller may do (GET /me), copying a study, archiving one, and phi in the exports: against a real server."""

from __future__ import annotations

import csv
import io

import httpx
import pytest
from dogbo.client import ApiError

# StudyOut fields a copy carries over unchanged (the rest are the new study's own).
COPIED = ("space", "parameter_names", "safe_lower", "safe_upper", "profile", "seconds", "cost_kind", "kernel",
          "acquisition", "hyper_policy", "hyper_threshold", "initial_random", "neighbourhood", "seed", "grid_id",
          "robot", "trial_budget")
KNOWN = [0.2, 0.35, 0.05, -900.0, -120.0]


def _token(server, role: str) -> str:
    r = httpx.post(f"{server.url}/api/v1/tokens", json={"name": f"a {role}", "role": role},
                   headers={"Authorization": f"Bearer {server.token}"})
    r.raise_for_status()
    return r.json()["token"]


def _study(api, ready_study: dict, name: str, **extra):
    """A study on the shared finished grid (nothing to build), with no neighbourhood search."""
    return api.create_study({"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 4,
                             "grid_id": ready_study["grid_id"], "neighbourhood": 0, **extra})


@pytest.mark.parametrize(("role", "permissions"), [("operator", ["read", "run", "operate"]),
                                                    ("runner", ["read", "run"]), ("viewer", ["read"])])
def test_me_says_what_the_caller_may_do(server, role, permissions):
    me = httpx.get(f"{server.url}/api/v1/me", headers={"Authorization": f"Bearer {_token(server, role)}"}).json()
    assert me == {"name": f"a {role}", "role": role, "permissions": permissions}


def test_a_copy_has_the_settings_and_known_controllers_but_no_trials(server, ready_study):
    with server.client() as api:
        original = _study(api, ready_study, "copy me", kernel="dog", acquisition="ucb", hyper_policy="fixed",
                          seed=3, trial_budget=7, safe_lower=[0.1, 0.2, 0.0, -1000, -200],
                          safe_upper=[0.6, 0.5, 0.1, -300, -60], baselines=["default", KNOWN],
                          robot={"kind": "stand-in", "perturbed_seed": 5})
        api.set_study_status(original.id, "paused", original.version)
        copy = api.copy_study(original.id, "copy me (again)")
        assert copy.id != original.id and copy.name == "copy me (again)"
        assert {f: getattr(copy, f) for f in COPIED} == {f: getattr(original, f) for f in COPIED}
        assert copy.status == "active" and copy.trial_counts == {"proposed": 2}
        trials = api.trials(copy.id).items
        assert [(t.number, t.origin, t.params) for t in trials] == [
            (1, "baseline", [0.16, 0.3, 0.1, -1000.0, -150.0]), (2, "baseline", KNOWN)]
        assert len(api.trials(original.id).items) == 2  # the original keeps its own


def test_copy_refuses_bad_requests_with_what_to_fix(server, ready_study):
    with server.client() as api:
        original = _study(api, ready_study, "copy refusals")
        with pytest.raises(ApiError) as taken:
            api.copy_study(original.id, "copy refusals")
        assert taken.value.status == 409 and "already exists" in taken.value.message
        with pytest.raises(ApiError) as missing:
            api.copy_study(10**9, "copy of nothing")
        assert missing.value.status == 404 and "study" in missing.value.message
        names = {s.name for s in api.studies(include_archived=True)}
    assert "copy of nothing" not in names
    headers = {"Authorization": f"Bearer {server.token}"}
    r = httpx.post(f"{server.url}/api/v1/studies/{original.id}/copy", json={}, headers=headers)
    assert r.status_code == 422 and "name" in r.text
    r = httpx.post(f"{server.url}/api/v1/studies/{original.id}/copy", json={"name": ""}, headers=headers)
    assert r.status_code == 422
    r = httpx.post(f"{server.url}/api/v1/studies/{original.id}/copy", json={"name": "by a viewer"},
                   headers={"Authorization": f"Bearer {_token(server, 'viewer')}"})
    assert r.status_code == 403 and "viewer" in r.json()["error"]


def test_a_study_whose_grid_was_cancelled_is_not_copied(server):
    with server.client() as api:
        study = api.create_study({"name": "copy: cancelled grid", "space": "raibert5d", "seconds": 2,
                                  "grid": {"space": "raibert5d", "size": 20_000, "seconds": 1.0}})
        r = httpx.post(f"{server.url}/api/v1/grids/{study.grid_id}/cancel",
                       headers={"Authorization": f"Bearer {server.token}"})
        assert r.status_code == 200 and r.json()["status"] == "cancelled"
        with pytest.raises(ApiError) as refused:
            api.copy_study(study.id, "copy: cancelled grid (2)")
    assert refused.value.status == 409 and "cancelled" in refused.value.message
    assert "new grid" in refused.value.message


def test_an_archived_study_leaves_the_list_and_proposes_nothing_until_restored(server, ready_study):
    with server.client() as api:
        study = _study(api, ready_study, "to archive")
        study = api.set_study_status(study.id, "archived", study.version)
        assert study.status == "archived"
        assert study.id not in [s.id for s in api.studies()]
        assert study.id in [s.id for s in api.studies(include_archived=True)]
        for act in (lambda: api.propose(study.id), lambda: api.add_manual_trial(study.id, KNOWN)):
            with pytest.raises(ApiError) as refused:
                act()
            assert refused.value.status == 409 and "archived" in refused.value.message
        assert api.trials(study.id).total == 0
        study = api.set_study_status(study.id, "active", study.version)
        assert study.id in [s.id for s in api.studies()]
        (proposed,) = api.propose(study.id)
        assert proposed.status == "proposed"
    r = httpx.post(f"{server.url}/api/v1/studies/{study.id}/status", json={"status": "deleted", "version": 1},
                   headers={"Authorization": f"Bearer {server.token}"})
    assert r.status_code == 422 and "archived" in r.text


def test_the_csv_and_json_exports_give_phi_alike(server, ready_study):
    """One convention: the raw phi, each column on its named window (phi_sim: the grid's; preview_phi: the trial's)."""
    with server.client() as api:
        study = _study(api, ready_study, "export: phi", baselines=["default"])
        (trial,) = api.trials(study.id).items
        trial = api.wait_for_preview(trial.id)
    headers = {"Authorization": f"Bearer {server.token}"}
    rows = list(csv.DictReader(io.StringIO(httpx.get(
        f"{server.url}/api/v1/studies/{study.id}/export?format=csv", headers=headers).text)))
    (record,) = httpx.get(f"{server.url}/api/v1/studies/{study.id}/export?format=json", headers=headers).json()
    assert trial.preview_status == "done" and record["preview"]["phi"] == trial.preview["phi"]
    assert float(rows[0]["preview_phi"]) == record["preview"]["phi"]
    assert float(rows[0]["phi_sim"]) == record["proposal"]["phi_sim"] == trial.grid_row["phi"]
    # the grid's window (4 s trial, 2 s grid): not the same run, so not the same score
    assert record["proposal"]["phi_sim"] != record["preview"]["phi"]
    assert rows[0]["phi_hw"] == rows[0]["phi_hw_comparable"] == ""  # not run on the robot yet
