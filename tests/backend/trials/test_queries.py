"""The trial list's sorts and filters (GET /studies/{id}/trials): any column, the parameters too, trials
without the value last either way; status, origin, outcome and words in the notes."""

from __future__ import annotations

import httpx
import pytest
from dogbo.testing import RunningServer

# Five manual trials: the second parameter differs on each; two walked, one fell, two unscored.
SECOND = [0.45, 0.25, 0.35, 0.2, 0.3]


@pytest.fixture(scope="module")
def listed(server: RunningServer, ready_study: dict) -> dict:
    h = {"Authorization": f"Bearer {server.token}"}
    with httpx.Client(base_url=f"{server.url}/api/v1", headers=h, timeout=120) as c:
        sid = c.post("/studies", json={"name": "trial list: sorts and filters", "space": "raibert5d",
                                       "profile": "0.4x10", "seconds": 2, "grid_id": ready_study["grid_id"],
                                       "trial_budget": 50}).json()["id"]

        def act(t: dict, action: str, **body: object) -> dict:
            r = c.post(f"/trials/{t['id']}/{action}", json={"version": t["version"], **body})
            assert r.status_code == 200, r.text
            return r.json()

        notes = ["left knee loose", "", "100% speed_ok", "LEFT hip warm", ""]
        made = [c.post(f"/studies/{sid}/trials", json={"params": [0.15, v, 0.0, -1000, -150], "notes": n}).json()
                for v, n in zip(SECOND, notes, strict=True)]
        act(act(act(made[0], "approve"), "start"), "result", fell=False, step_speeds=[0.4, 0.35, 0.41, 0.4])
        act(act(act(made[1], "approve"), "start"), "result", fell=True, x_fall=1.25)
        act(act(act(made[2], "approve"), "start"), "result", fell=False, step_speeds=[0.2, 0.2, 0.25, 0.2])
    return {"study_id": sid, "headers": h, "url": f"{server.url}/api/v1/studies/{sid}/trials"}


def numbers(listed: dict, **params: str) -> list[int]:
    r = httpx.get(listed["url"], params=params, headers=listed["headers"])
    assert r.status_code == 200, r.text
    return [t["number"] for t in r.json()["items"]]


def test_sorted_by_a_parameter_either_way(listed):
    ascending = numbers(listed, order="param:1")
    assert [SECOND[n - 1] for n in ascending] == sorted(SECOND)
    assert numbers(listed, order="-param:1") == ascending[::-1]


def test_unscored_trials_come_last_whichever_way_the_cost_is_sorted(listed):
    up, down = numbers(listed, order="cost"), numbers(listed, order="-cost")
    assert up[-2:] == [4, 5] and down[-2:] == [4, 5]  # unscored, then by number
    assert up[0] in (1, 3) and down[0] == 2  # a walker is cheapest, the fall dearest
    assert numbers(listed, order="outcome") == [1, 3, 2, 4, 5]  # walked (fell = 0), fell, unscored


def test_filters_by_origin_outcome_and_words_in_the_notes(listed):
    assert numbers(listed, outcome="walked") == [1, 3]
    assert numbers(listed, outcome="fell,unscored") == [2, 4, 5]
    assert numbers(listed, origin="manual", status="proposed") == [4, 5]
    assert numbers(listed, origin="grid") == []
    assert numbers(listed, notes="left") == [1, 4]  # any case
    assert numbers(listed, notes="100%") == [3] and numbers(listed, notes="_") == [3]  # taken literally


@pytest.mark.parametrize("params, says", [({"order": "speed"}, "cannot sort by 'speed'"),
                                          ({"order": "param:99"}, "param:K"),
                                          ({"outcome": "wobbled"}, "unknown outcome wobbled"),
                                          ({"origin": "dream"}, "unknown origin dream")])
def test_an_unknown_sort_or_filter_says_what_is_known(listed, params, says):
    r = httpx.get(listed["url"], params=params, headers=listed["headers"])
    assert r.status_code == 422 and says in r.text
