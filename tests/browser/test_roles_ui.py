"""The UI follows the role the server reports (GET /me): a viewer sees the data and no operator action, a runner
the robot side only; signing out of a shared tablet ends its session."""

from __future__ import annotations

import httpx
from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect

# Every operator control, by id: none may be in a viewer's page (absent, not disabled).
OPERATOR_ONLY = ["#propose", "#propose-count", "#manual-trial", "#copy-study", "#invite", "#status-paused",
                 "#status-done", "#status-archived", "#approve", "#reject", "#retry", "#save-notes", "#notes",
                 "#grid-cancel", "#create-study", "#fall-risk-change"]
RUNNER_ONLY = ["#start", "#abort", "#score-form", "#correct"]


def scored_study(api, name: str):
    """A study whose trial 1 (the defaults) is scored, and trial 2 proposed after it; trial 1 carries a note."""
    study = api.create_study({"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 3,
                              "grid": {"space": "raibert5d", "size": 16, "seconds": 1.0},
                              "baselines": ["default"], "neighbourhood": 0, "fall_risk": 1})
    api.wait_for_grid(study.grid_id, timeout=300)
    (first,) = api.trials(study.id).items
    first = api.approve(first.id, first.version)
    first = api.start(first.id, first.version)
    api.post_result(first.id, first.version, fell=False, step_speeds=[0.38, 0.41, 0.43], notes="steady walk")
    return study


def absent(page, selectors: list[str]) -> None:
    for selector in selectors:
        expect(page.locator(selector)).to_have_count(0)


def test_a_viewer_sees_the_data_and_no_operator_action(browser, ui_server):
    with ui_server.client() as api:
        study = scored_study(api, "roles: viewer")
        building = api.create_study({"name": "roles: a build", "space": "raibert5d", "seconds": 2,
                                     "grid": {"space": "raibert5d", "size": 20_000, "seconds": 1.0}})
    ctx, page = signed_in(browser, ui_server, "watcher", role="viewer")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#study-header h1")).to_contain_text("roles: viewer")
        # The data is all there: the proposal with its parameters and prediction, the table, the best cost.
        expect(page.locator("#trial-card h2")).to_have_text("Trial 2")
        expect(page.locator("#trial-card .param")).to_have_count(5)
        expect(page.locator("#predicted")).not_to_be_empty()
        expect(page.locator("#trials tr[data-trial]")).to_have_count(2)
        expect(page.locator("#best-cost")).not_to_have_text("best cost –")
        expect(page.locator("#read-only")).to_have_text("read only")
        absent(page, OPERATOR_ONLY + RUNNER_ONLY)
        screenshot(page, "viewer_study_page")
        # The scored trial: its result and note shown, nothing to correct or edit.
        page.locator("#trials tr[data-trial]").filter(has_text="completed").click()
        expect(page.locator("#trial-card h2")).to_have_text("Trial 1")
        expect(page.locator("#result")).to_contain_text("walked 3 steps")
        expect(page.locator("#notes-text")).to_have_text("steady walk")
        absent(page, OPERATOR_ONLY + RUNNER_ONLY)
        # A grid that builds: its progress, and no cancel.
        page.goto(f"/#/studies/{building.id}")
        expect(page.locator("#grid-progress")).to_contain_text(f"Grid {building.grid_id} building")
        absent(page, OPERATOR_ONLY)
        # The studies list without the form.
        page.goto("/#/")
        expect(page.locator("#studies")).to_contain_text("roles: viewer")
        absent(page, ["#create-study"])
        expect(page.locator("#sign-out")).to_be_visible()
    finally:
        ctx.close()
        httpx.post(f"{ui_server.url}/api/v1/grids/{building.grid_id}/cancel",
                   headers={"Authorization": f"Bearer {ui_server.token}"}).raise_for_status()


def test_a_runner_sees_the_robot_side_only(browser, ui_server):
    with ui_server.client() as api:
        study = scored_study(api, "roles: runner")
    ctx, page = signed_in(browser, ui_server, "robot tablet", role="runner")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#trial-card h2")).to_have_text("Trial 2")
        expect(page.locator("#trial-status")).to_have_text("proposed")
        absent(page, [*OPERATOR_ONLY, "#start"])  # a proposal waits for an operator's approval
        with ui_server.client() as api:
            second = next(t for t in api.trials(study.id).items if t.number == 2)
            api.approve(second.id, second.version)
        expect(page.locator("#trial-status")).to_have_text("approved", timeout=5000)
        expect(page.locator("#start")).to_be_visible()
        expect(page.locator("#abort")).to_be_visible()
        absent(page, OPERATOR_ONLY)
        screenshot(page, "runner_study_page")
        page.locator("#trials tr[data-trial]").filter(has_text="completed").click()
        expect(page.locator("#trial-card h2")).to_have_text("Trial 1")
        expect(page.locator("#correct")).to_have_count(1)  # a runner may correct a result it posted
        absent(page, ["#save-notes", "#notes"])
    finally:
        ctx.close()


def test_sign_out_returns_to_sign_in_and_the_old_cookie_is_dead(browser, ui_server):
    ctx, page = signed_in(browser, ui_server, "shared tablet")
    try:
        page.goto("/#/")
        expect(page.locator("#studies, #create-study").first).to_be_visible()
        cookie = next(c["value"] for c in ctx.cookies() if c["name"] == "dogbo_session")
        me = httpx.get(f"{ui_server.url}/api/v1/me", cookies={"dogbo_session": cookie})
        assert me.status_code == 200 and me.json()["name"] == "shared tablet"
        page.locator("#sign-out").click()
        expect(page.get_by_role("heading", name="Sign in")).to_be_visible()
        expect(page.locator("#whoami")).to_have_text("")
        expect(page.locator("#sign-out")).to_be_hidden()
        assert not [c for c in ctx.cookies() if c["name"] == "dogbo_session"]
        screenshot(page, "signed_out")
        # The session is ended on the server: the old cookie no longer works, and a reload stays signed out.
        again = httpx.get(f"{ui_server.url}/api/v1/me", cookies={"dogbo_session": cookie})
        assert again.status_code == 401
        page.reload()
        expect(page.get_by_role("heading", name="Sign in")).to_be_visible()
    finally:
        ctx.close()


def test_a_pasted_viewer_token_reads_only_and_sign_out_revokes_it(browser, ui_server):
    r = httpx.post(f"{ui_server.url}/api/v1/tokens", json={"name": "analyst laptop", "role": "viewer"},
                   headers={"Authorization": f"Bearer {ui_server.token}"})
    token = r.json()["token"]
    with ui_server.client() as api:
        study = api.create_study({"name": "roles: pasted token", "space": "raibert5d"})
    ctx = browser.new_context(base_url=ui_server.url)
    page = ctx.new_page()
    try:
        page.goto("/")
        page.locator("#token").fill(token)
        page.get_by_role("button", name="Sign in").click()
        expect(page.locator("#whoami")).to_have_text("analyst laptop (viewer)")
        expect(page.locator("#studies")).to_contain_text("roles: pasted token")
        absent(page, ["#create-study"])
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#study-header h1")).to_contain_text("roles: pasted token")
        absent(page, OPERATOR_ONLY)
        page.locator("#sign-out").click()
        expect(page.get_by_role("heading", name="Sign in")).to_be_visible()
        me = httpx.get(f"{ui_server.url}/api/v1/me", headers={"Authorization": f"Bearer {token}"})
        assert me.status_code == 401
    finally:
        ctx.close()


def test_sign_in_another_browser_asks_for_the_role_and_keeps_the_link_on_screen(browser, ui_server):
    with ui_server.client() as api:
        study = scored_study(api, "roles: invite")
    ctx, page = signed_in(browser, ui_server, "inviting operator")
    other = browser.new_context(base_url=ui_server.url)
    try:
        page.goto(f"/#/studies/{study.id}")
        page.locator("#invite").click()
        expect(page.locator("#ask-role")).to_have_value("viewer")  # the least a link gives unless chosen
        page.locator("#ask-name").fill("runner laptop")
        page.select_option("#ask-role", "runner")
        page.locator("dialog button[type=submit]").click()
        dialog = page.locator("#invite-dialog")
        expect(dialog).to_contain_text("Sign-in link for runner laptop (runner)")
        link = page.locator("#invite-link").input_value()
        assert "/login?token=" in link
        page.wait_for_timeout(6000)  # longer than a toast: the link is still there to copy
        expect(dialog).to_be_visible()
        screenshot(page, "invite_link_dialog")
        dialog.locator("button", has_text="Close").click()
        expect(dialog).to_have_count(0)
        # The link signs the other browser in with the role chosen.
        tab = other.new_page()
        tab.goto(link)
        expect(tab.locator("#whoami")).to_contain_text("runner laptop (runner)")
    finally:
        other.close()
        ctx.close()


def test_a_study_that_is_not_active_offers_no_proposal_or_new_trial(browser, ui_server):
    with ui_server.client() as api:
        study = scored_study(api, "roles: archived")
        study = api.set_study_status(study.id, "archived", api.study(study.id).version)
    ctx, page = signed_in(browser, ui_server, "archive reader")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#study-status")).to_have_text("archived")
        expect(page.locator("#not-active")).to_have_text("archived: no proposals or new trials until resumed")
        absent(page, ["#propose", "#propose-count", "#manual-trial", "#status-archived"])
        expect(page.locator("#status-active")).to_have_text("Restore")
        page.locator("#status-active").click()
        expect(page.locator("#study-status")).to_have_text("active")
        expect(page.locator("#propose")).to_be_visible()
        expect(page.locator("#not-active")).to_have_count(0)
    finally:
        ctx.close()
