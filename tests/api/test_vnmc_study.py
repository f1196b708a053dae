"""A study on the 50-D virtual neuromuscular controller, end to end through the API."""

from __future__ import annotations

import httpx
import pytest
from dogbo.robot.stand_in import run_one


def test_the_spaces_say_what_a_study_on_them_starts_from(server):
    spaces = httpx.get(f"{server.url}/api/v1/spaces", headers={"Authorization": f"Bearer {server.token}"},
                       timeout=10).json()["spaces"]
    assert spaces["vnmc50"]["controller"] == "vnmc" and len(spaces["vnmc50"]["names"]) == 50
    assert spaces["vnmc50"]["suggested"] == {"profile": "0.5", "seconds": 30.0, "grid_seconds": 30.0}
    assert spaces["raibert9d"]["suggested"]["profile"] == "speed-up-down"
    assert spaces["raibert5d"]["controller"] == "reactive"


@pytest.mark.slow
def test_a_vnmc50_study_runs_end_to_end(server):
    with server.client() as api:
        study = api.create_study({"name": "VNMC 50-D", "space": "vnmc50", "profile": "0.5", "seconds": 3,
                                  "grid": {"space": "vnmc50", "size": 16, "seconds": 2.0},
                                  "robot": {"kind": "stand-in", "perturbed_seed": 5}, "seed": 1,
                                  "fall_risk": 1})  # no limit: the first proposal stays, whatever its robust preview
        grid = api.wait_for_grid(study.grid_id, timeout=300)
        assert grid.status == "complete" and grid.size == 16
        (trial,) = api.propose(study.id)
        assert len(trial.params) == 50
        assert all(0.75 <= v <= 1.25 for v in trial.params)
        trial = api.wait_for_preview(trial.id)
        assert trial.preview_status == "done"
        frames = api.preview(trial.id)["trajectory"]["frames"]
        # The replay holds the reactive start-up's ten steps (about 3 s) and the VNMC's part after the switch.
        assert frames[0][0] == 0.0 and frames[-1][0] > 3.0
        api.approve(trial.id, trial.version)
        assert run_one(api, study.id) == trial.id
        done = api.trial(trial.id)
        assert done.status == "completed" and done.cost is not None and done.phi_hw is not None
        if done.fell:
            assert done.cost == pytest.approx(100 - done.x_fall)
