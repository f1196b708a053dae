"""The 3-D view embedded in the study page: each browser gets a scene of its own, behind the same sign-in."""

from __future__ import annotations

import httpx
from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect


def _two_trials_with_previews(server) -> tuple[int, list[int], list[int]]:
    with server.client() as api:
        study = api.create_study({"name": "ui: two 3-D scenes", "space": "raibert5d", "profile": "0.5", "seconds": 2.0,
                                  "grid": {"space": "raibert5d", "size": 32, "seconds": 1.0}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        trials = api.propose(study.id, count=2)
        for t in trials:
            api.wait_for_preview(t.id)
    return study.id, [t.id for t in trials], [t.number for t in trials]


def test_two_browsers_each_see_their_own_3d_scene(browser, ui_server):
    study_id, ids, numbers = _two_trials_with_previews(ui_server)
    ctx_a, a = signed_in(browser, ui_server, "operator at the robot")
    ctx_b, b = signed_in(browser, ui_server, "colleague at the desk")
    try:
        for page, trial_id in ((a, ids[0]), (b, ids[1])):
            page.goto(f"/#/studies/{study_id}")
            page.locator(f"tr[data-trial='{trial_id}']").click()
            expect(page.locator("#trial-card")).to_have_attribute("data-trial", str(trial_id))
            page.locator("#open-3d").click()
        for page, number in ((a, numbers[0]), (b, numbers[1])):
            expect(page.locator("#viewer-title")).to_contain_text(f"trial {number}, simulated preview")
            scene = page.frame_locator("#viewer-frame")
            # viser's panel names the trial its own scene loaded (a shared scene would show the last one opened)
            expect(scene.get_by_text(f"Trial {number} of study {study_id}: simulated preview")).to_be_visible(
                timeout=30_000)
        expect(a.frame_locator("#viewer-frame").get_by_text(f"Trial {numbers[1]} of study")).to_have_count(0)
        screenshot(a, "viewer-embedded")
        # The view's own address needs the sign-in: a browser without one gets the sign-in page, not the scene.
        anonymous = browser.new_context(base_url=ui_server.url)
        try:
            p = anonymous.new_page()
            response = p.goto(f"/viewer/trials/{ids[0]}/preview")
            assert response is not None and response.status == 401
            expect(p.locator("body")).to_contain_text("Sign in first")
        finally:
            anonymous.close()
        a.locator("#viewer-close").click()
        expect(a.locator("#viewer-frame")).to_have_count(0)
        assert httpx.get(f"{ui_server.url}/api/v1/health").status_code == 200
    finally:
        ctx_a.close()
        ctx_b.close()
