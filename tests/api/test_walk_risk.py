"""Risk-limited proposals through the API: a robust grid, the study's fall risk, each proposal's P(walk)."""

from __future__ import annotations

import numpy as np
import pytest
from dogbo.client import ApiError


@pytest.fixture(scope="module")
def robust_study(server) -> dict:
    with server.client() as api:
        study = api.create_study({
            "name": "walk risk: 5-D robust table", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
            "grid": {"space": "raibert5d", "size": 60, "seconds": 2.0, "variants": 3},
            "robot": {"kind": "stand-in", "perturbed_seed": 11}, "trial_budget": 60, "fall_risk": 0.1,
        })
        grid = api.wait_for_grid(study.grid_id, timeout=300)
        assert grid.status == "complete" and grid.variants == 3
    return {"study_id": study.id, "grid_id": study.grid_id}


def test_the_study_keeps_its_fall_risk_and_its_grid_its_variants(server, robust_study):
    with server.client() as api:
        study = api.study(robust_study["study_id"])
        assert study.fall_risk == pytest.approx(0.1)
        assert api.grid(robust_study["grid_id"]).variants == 3
        points = api.grid_points(robust_study["grid_id"])
        assert len(points.phi) == 60


def test_every_proposal_carries_its_walk_probability_and_respects_the_limit(server, robust_study):
    with server.client() as api:
        sid = robust_study["study_id"]
        made = []
        for _ in range(4):
            (t,) = api.propose(sid)
            made.append(t)
            api.reject(t.id, t.version, "checking the proposals only")
        for t in made:
            walk = t.proposal["walk"]
            assert walk["limit"] == pytest.approx(0.9)
            assert 0 < walk["probability"] < 1 and walk["table"]["runs"] == 4
            if walk["probability"] < 0.9:  # offered under the limit only when nothing meets it, and it says so
                assert walk["over_limit"] is True and "fall risk" in t.proposal["why"]
            else:
                assert walk["over_limit"] is False
        # The first proposal takes a controller that walked on every table run, if there is one.
        table = np.array([t.proposal["walk"]["table"]["walked"] for t in made])
        assert table[0] == table.max()


def test_the_fall_risk_is_changed_with_its_version_and_audited(server, robust_study):
    with server.client() as api:
        sid = robust_study["study_id"]
        study = api.study(sid)
        for bad in (0.0, 1.5, -0.1):
            with pytest.raises(ApiError) as err:
                api.set_fall_risk(sid, bad, study.version)
            assert err.value.status == 422
        with pytest.raises(ApiError) as err:
            api.set_fall_risk(sid, 0.3, study.version + 5)
        assert err.value.status == 409
        changed = api.set_fall_risk(sid, 0.3, study.version)
        assert changed.fall_risk == pytest.approx(0.3) and changed.version == study.version + 1
        (t,) = api.propose(sid)
        assert t.proposal["walk"]["limit"] == pytest.approx(0.7)
        api.reject(t.id, t.version, "checking the limit only")
        entry = next(a for a in api.audit("study", sid) if a["action"] == "fall_risk")
        assert entry["before"] == {"fall_risk": 0.1} and entry["after"] == {"fall_risk": 0.3}
        api.set_fall_risk(sid, 0.1, changed.version)


def test_a_proposal_whose_robust_preview_fell_short_is_withdrawn_and_replaced(server, robust_study):
    """With a limit no proposal meets (P(walk) >= 99.9%), the first proposal whose robust preview (the trial's own
    run on the model and the table's 3 variants) lowers its P(walk) is withdrawn by the server before anyone can
    approve it, and another takes its place; those whose preview raised it stay offered."""
    import time

    with server.client() as api:
        sid = robust_study["study_id"]
        api.set_fall_risk(sid, 0.001, api.study(sid).version)
        withdrawn = None
        for _ in range(16):
            (t,) = api.propose(sid)
            t = api.wait_for_preview(t.id)
            assert t.preview_status == "done" and t.preview["runs"]["of"] == 4  # the model and the 3 variants
            walk = t.proposal["walk"]
            if walk["probability"] < walk["probability_before_preview"]:
                withdrawn = api.trial(t.id)
                break
            assert t.status == "proposed" and not t.withdrawn
            api.reject(t.id, t.version, "looking for a preview that lowers P(walk)")
        assert withdrawn is not None, "no preview lowered P(walk) in 16 proposals"
        assert withdrawn.status == "rejected" and withdrawn.withdrawn is True
        walk = withdrawn.proposal["walk"]
        assert walk["trial_runs"] == withdrawn.preview["runs"] and walk["probability"] < 0.999
        assert withdrawn.reason.startswith(f"withdrawn before approval: its simulated preview walked on "
                                           f"{walk['trial_runs']['walked']} of 4 runs")
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            newer = [x for x in api.trials(sid, limit=200).items if x.number > withdrawn.number]
            if newer:
                break
            time.sleep(0.2)
        assert newer and newer[0].origin in ("grid", "bo") and newer[0].params != withdrawn.params
        audit = api.audit("trial", withdrawn.id)
        assert any(a["action"] == "reject" and a["actor"] == "server (the preview)" for a in audit)
        for x in newer:
            x = api.wait_for_preview(x.id)
            if x.status == "proposed":
                api.reject(x.id, api.trial(x.id).version, "done checking")
        api.set_fall_risk(sid, 0.1, api.study(sid).version)

