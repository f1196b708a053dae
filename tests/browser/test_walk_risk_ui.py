"""The operator sees the risk (issue 22, item 4): Approve waits for the preview, or for a second explicit click;
a proposal's predicted P(walk) against the study's risk limit; the limit on the study page, changed by an operator.
In a real browser against a real server."""

from __future__ import annotations

import re
from collections.abc import Iterator

import httpx
import pytest
from browser_helpers import screenshot, signed_in
from dogbo.core.config import DATABASE_FILE
from dogbo.core.db import Database
from dogbo.testing import RunningServer, start_server
from dogbo.trials import queries, reoffers, repeats
from dogbo.trials.models import Trial
from dogbo.trials.study import Study
from playwright.sync_api import expect

CONFIRM_MS = 6000  # risk.ts: how long an armed Approve waits for its second click


def small_study(api, name: str, **extra):
    study = api.create_study({"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 3,
                              "safe_lower": [0.1, 0.2, 0.0, -1000, -200], "safe_upper": [0.6, 0.5, 0.1, -300, -60],
                              "grid": {"space": "raibert5d", "size": 16, "seconds": 1.0}, "neighbourhood": 0, **extra})
    api.wait_for_grid(study.grid_id, timeout=300)
    return study


@pytest.fixture(scope="module")
def no_workers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[RunningServer, int]]:
    """A server whose previews never finish: a study's grid built by a server with workers, then the same data
    directory served with none (the preview jobs wait for a worker that never comes)."""
    data = tmp_path_factory.mktemp("no-workers") / "data"
    srv = start_server(data, workers=2, chunk_size=16)
    try:
        with srv.client() as api:
            study = small_study(api, "risk: previews never finish", fall_risk=1.0)  # the preview only
    finally:
        srv.stop()
    srv = start_server(data, workers=0, chunk_size=16)
    yield srv, study.id
    srv.stop()


def status_of(server: RunningServer, trial_id: int) -> tuple[str, int]:
    with server.client() as api:
        t = api.trial(trial_id)
    return t.status, t.version


def test_approve_before_the_preview_finishes_takes_a_second_click(browser, no_workers):
    server, study_id = no_workers
    with server.client() as api:
        (trial,) = api.propose(study_id)
    assert trial.preview_status == "pending"
    ctx, page = signed_in(browser, server, "operator in a hurry")
    try:
        page.goto(f"/#/studies/{study_id}")
        card = page.locator("#trial-card")
        expect(card.locator("h2")).to_have_text(f"Trial {trial.number}")
        expect(page.locator("#preview-outcome")).to_have_text("simulating…")
        approve = page.locator("#approve")
        # Said plainly, on the button and beside it.
        expect(approve).to_have_text("Approve without preview")
        expect(page.locator("#approve-caution")).to_contain_text("Preview still simulating")
        # The first click approves nothing: it asks for a second one.
        approve.click()
        expect(approve).to_have_text("Click again to approve before the preview finishes")
        expect(approve).to_have_attribute("data-armed", "1")
        screenshot(page, "approve_armed_preview_pending")
        page.wait_for_timeout(500)
        assert status_of(server, trial.id) == ("proposed", trial.version)
        expect(page.locator("#trial-status")).to_have_text("proposed")
        # Left alone, it reverts: the next click arms it again, never approves at once, nor does a double-click.
        expect(approve).to_have_text("Approve without preview", timeout=CONFIRM_MS + 3000)
        approve.dblclick()  # a double-click arms it only
        expect(approve).to_have_text("Click again to approve before the preview finishes")
        page.wait_for_timeout(500)
        assert status_of(server, trial.id)[0] == "proposed"
        # The second, explicit click approves.
        approve.click()
        expect(page.locator("#trial-status")).to_have_text("approved")
        assert status_of(server, trial.id) == ("approved", trial.version + 1)
    finally:
        ctx.close()


def test_a_proposal_over_the_risk_limit_warns_and_takes_a_second_click(browser, ui_server):
    with ui_server.client() as api:
        # No limit: P(walk) and why, no warning, one click.
        study = small_study(api, "risk: over the limit", fall_risk=1.0)
        (first,) = api.propose(study.id)
        first = api.wait_for_preview(first.id, timeout=120)
    walk = first.proposal["walk"]
    assert walk["limit"] is None and walk["preview"] in ("walked", "fell")
    ctx, page = signed_in(browser, ui_server, "careful operator")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#trial-card h2")).to_have_text(f"Trial {first.number}")
        expect(page.locator("#p-walk-value")).to_have_text(re.compile(r"^(\d+%|< 1%|> 99%)$"))
        expect(page.locator("#p-walk")).to_contain_text("the study sets no limit")
        expect(page.locator("#p-walk-reason")).to_have_text(walk["reason"])
        # The robust preview, folded in: how many of its runs (the model and the table's 8 variants) walked, and
        # what that did to the prediction.
        runs = walk["trial_runs"]
        assert runs["of"] == 9
        expect(page.locator("#p-walk-preview")).to_have_text(
            re.compile(rf"^preview walked on {runs['walked']} of 9 runs: .+% → .+%$"))
        expect(page.locator("#risk-warning")).to_have_count(0)
        expect(page.locator("#approve-caution")).to_have_count(0)
        expect(page.locator("#approve")).to_have_text("Approve")

        # A limit no candidate can meet (a fall of at most 0.1%): the next proposal is the safest one left.
        with ui_server.client() as api:
            api.reject(first.id, first.version, "not this one")
            study = api.study(study.id)
            assert set_fall_risk(ui_server, study.id, 0.001, study.version).status_code == 200
            trial = offered_proposal(api, study.id)
        walk = trial.proposal["walk"]
        assert walk["limit"] == pytest.approx(0.999) and walk["probability"] < 0.999 and walk["over_limit"]
        expect(page.locator("#trial-card h2")).to_have_text(f"Trial {trial.number}")
        expect(page.locator("#preview-outcome")).to_have_text(re.compile(r"^(walked|fell)"))
        expect(page.locator("#p-walk")).to_contain_text("the study accepts at least 99.9%")
        warning = page.locator("#risk-warning")
        expect(warning).to_contain_text(
            re.compile(r"Over the study's risk limit: predicted fall [\d.]+% > 0\.1% allowed"))
        expect(warning).to_contain_text("no candidate left meets the limit")
        approve = page.locator("#approve")
        expect(approve).to_have_text("Approve over the risk limit")
        expect(page.locator("#approve-caution")).to_contain_text("Over the study's risk limit")
        approve.click()
        expect(approve).to_have_text("Click again to approve over the risk limit")
        screenshot(page, "approve_armed_over_the_risk_limit")
        page.wait_for_timeout(500)
        assert status_of(ui_server, trial.id) == ("proposed", trial.version)
        # On a phone the warning, the caution and the armed button fit the card's width.
        page.set_viewport_size({"width": 390, "height": 844})
        assert page.evaluate("""() => [...document.querySelectorAll('#trial-card *')]
            .filter((el) => el.getBoundingClientRect().right > document.documentElement.clientWidth + 1)
            .map((el) => `${el.tagName}#${el.id}.${el.className}`)""") == []
        approve.click()
        expect(page.locator("#trial-status")).to_have_text("approved")
        assert status_of(ui_server, trial.id)[0] == "approved"
    finally:
        ctx.close()


def offered_proposal(api, study_id: int):
    """The study's next proposal that the server offers: one whose preview lowered its P(walk) under the limit is
    withdrawn, and the server proposes the next in its place."""
    import time

    (trial,) = api.propose(study_id)
    trial = api.wait_for_preview(trial.id, timeout=120)
    deadline = time.monotonic() + 300
    while trial.withdrawn and time.monotonic() < deadline:
        newer = [t for t in api.trials(study_id, limit=200).items if t.number > trial.number]
        if newer:
            trial = api.wait_for_preview(newer[0].id, timeout=120)
        else:
            time.sleep(0.2)
    assert not trial.withdrawn, "every proposal was withdrawn"
    return trial


def set_fall_risk(server: RunningServer, study_id: int, fall_risk: float, version: int) -> httpx.Response:
    return httpx.post(f"{server.url}/api/v1/studies/{study_id}/fall-risk",
                      json={"fall_risk": fall_risk, "version": version},
                      headers={"Authorization": f"Bearer {server.token}"})


def test_the_study_page_shows_the_risk_limit_and_an_operator_changes_it(browser, ui_server):
    with ui_server.client() as api:
        study = small_study(api, "risk: the limit", fall_risk=0.1)
    ctx, page = signed_in(browser, ui_server, "operator setting the limit")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#fall-risk")).to_have_text(re.compile(r"^Fall risk per proposal: at most 10%"))
        # Out of range: refused with the reason, nothing changed.
        page.locator("#fall-risk-change").click()
        dialog = page.locator("dialog")
        expect(dialog.get_by_label("At most this predicted fall")).to_have_value("10")
        dialog.get_by_label("At most this predicted fall").fill("150")
        dialog.get_by_role("button", name="OK").click()
        expect(page.locator(".toast.error").last).to_contain_text("above 0 and at most 100")
        expect(page.locator("#fall-risk-value")).to_have_text("at most 10%")
        # 25%: shown, stored, and still there after a reload.
        page.locator("#fall-risk-change").click()
        page.locator("dialog").get_by_label("At most this predicted fall").fill("25")
        page.locator("dialog").get_by_role("button", name="OK").click()
        expect(page.locator("#fall-risk-value")).to_have_text("at most 25%")
        with ui_server.client() as api:
            changed = api.study(study.id)
        assert changed.fall_risk == 0.25 and changed.version == study.version + 1
        page.reload()
        expect(page.locator("#fall-risk-value")).to_have_text("at most 25%")
        screenshot(page, "study_fall_risk")
        # The server's own answers, as the UI meets them: a stale version 409, out of range 422.
        assert set_fall_risk(ui_server, study.id, 0.3, study.version).status_code == 409
        assert set_fall_risk(ui_server, study.id, 1.5, changed.version).status_code == 422
        assert set_fall_risk(ui_server, study.id, 0, changed.version).status_code == 422
    finally:
        ctx.close()
    # A viewer sees it, read only.
    ctx, page = signed_in(browser, ui_server, "watching the limit", role="viewer")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#fall-risk-value")).to_have_text("at most 25%")
        expect(page.locator("#fall-risk-change")).to_have_count(0)
    finally:
        ctx.close()


def test_the_new_study_form_sends_the_fall_risk(browser, ui_server):
    with ui_server.client() as api:
        grid = small_study(api, "risk: a grid for the form").grid_id
    ctx, page = signed_in(browser, ui_server, "operator starting a study")
    try:
        page.goto("/#/")
        form = page.locator("#create-study")
        expect(form.get_by_label("Fall risk a proposal may carry")).to_have_value("10")
        form.get_by_label("Name", exact=True).fill("risk: from the form")
        form.get_by_label("Grid", exact=True).select_option(str(grid))
        form.get_by_label("Fall risk a proposal may carry").fill("0")
        form.get_by_role("button", name="Create study").click()
        expect(form.locator("#err-fall_risk")).to_contain_text("above 0 and at most 100")
        form.get_by_label("Fall risk a proposal may carry").fill("5")
        form.get_by_role("button", name="Create study").click()
        expect(page.locator("#study-header h1")).to_contain_text("risk: from the form")
        expect(page.locator("#fall-risk-value")).to_have_text("at most 5%")
        with ui_server.client() as api:
            made = next(s for s in api.studies() if s.name == "risk: from the form")
        assert made.fall_risk == 0.05
    finally:
        ctx.close()


def previewed_study(data, name: str, params: list[list[float]]):
    """A small study at a 10% fall risk with a manual trial of each of ``params``, their previews in, made by a
    server with workers on the SQLite file under ``data``; the server stopped again (the study's state is then set by
    the server's own code on that file, before a second run of the server shows it)."""
    srv = start_server(data, workers=2, chunk_size=16)
    try:
        with srv.client() as api:
            study = small_study(api, name, fall_risk=0.1)
            return study, [api.wait_for_preview(api.add_manual_trial(study.id, x).id, timeout=120) for x in params]
    finally:
        srv.stop()


def test_the_best_walker_run_again_in_place_of_a_proposal_under_half_says_why(browser, tmp_path_factory):
    """A study whose likeliest new controller is more likely to fall than to walk: the server withdraws it and
    proposes its best walker again (trials.repeats), and the card says which trial it repeats and why. The study's
    state is made by the server's own code on its SQLite file, between two runs of the server."""
    data = tmp_path_factory.mktemp("repeat") / "data"
    walker_params, other = [0.2, 0.3, 0.05, -900.0, -120.0], [0.5, 0.45, 0.02, -400.0, -80.0]
    study, (manual,) = previewed_study(data, "risk: the best walker again", [walker_params])
    db = Database(f"sqlite:///{data / DATABASE_FILE}")
    with db.session() as s:
        walker = s.get(Trial, manual.id)
        walker.status, walker.cost, walker.fell = "completed", 6.0, False
        card = {"probability": 0.3, "limit": 0.9, "over_limit": True, "reason": "no candidate within the limit",
                "preview": "walked", "probability_before_preview": 0.25}
        under = Trial(study_id=study.id, number=queries.next_number(s, study.id), params=other, grid_index=None,
                      origin="neighbourhood", status="proposed", proposal={"walk": card})
        s.add(under)
        s.flush()
        again = repeats.replace_with_repeat(s, s.get(Study, study.id), under, "test")
        assert again is not None
        number, under_number = again.number, under.number
    db.dispose()
    srv = start_server(data, workers=0)
    ctx, page = signed_in(browser, srv, "operator at a weak robot")
    try:
        page.goto(f"/#/studies/{study.id}")
        card_el = page.locator("#trial-card")
        expect(card_el.locator("h2")).to_have_text(f"Trial {number}")
        expect(page.locator("#warnings")).to_contain_text(
            f"A re-run of trial #{manual.number}: no new controller is within twice the study's 10% fall risk on this "
            f"robot (the likeliest left: 30% P(walk), under 80%)")
        expect(page.locator("#warnings")).to_contain_text("raise the fall risk to explore further")
        # The walker's own preview: Approve takes one click.
        expect(page.locator("#approve")).to_have_text("Approve")
        screenshot(page, "repeat_of_the_best_walker")
        with srv.client() as api:
            withdrawn = api.trial(next(t.id for t in api.trials(study.id).items if t.number == under_number))
        assert withdrawn.withdrawn and "run again in its place" in withdrawn.reason
    finally:
        ctx.close()
        srv.stop()


def test_a_withdrawn_proposal_offered_again_at_a_streaks_end_says_so(browser, tmp_path_factory):
    """A study with no walker: the last of a run of withdrawn proposals is less likely to walk than one withdrawn
    before it, so the server offers that one again in its place (trials.reoffers), and the card says which and why.
    The study's state is made by the server's own code on its SQLite file, between two runs of the server."""
    data = tmp_path_factory.mktemp("reoffer") / "data"
    likelier, last = [0.2, 0.3, 0.05, -900.0, -120.0], [0.5, 0.45, 0.02, -400.0, -80.0]
    study, made = previewed_study(data, "risk: offered again", [likelier, last])
    db = Database(f"sqlite:///{data / DATABASE_FILE}")
    with db.session() as s:
        first, second = (s.get(Trial, t.id) for t in made)
        for t, p in ((first, 0.62), (second, 0.31)):  # grid proposals whose previews took them under the limit
            t.origin, t.grid_index = "grid", None
            t.proposal = {"kernel": "dog_cost", "why": "highest phi in the safe box (no trial has walked yet)",
                          "walk": {"probability": p, "limit": 0.9, "over_limit": True, "reason": "test",
                                   "preview": "walked", "probability_before_preview": 0.7}}
        first.status, first.withdrawn, first.reason = "rejected", True, "withdrawn before approval: test"
        again = reoffers.reoffer_likeliest(s, s.get(Study, study.id), second, 8, "test")
        assert again is not None
        number, first_number, second_number = again.number, first.number, second.number
    db.dispose()
    srv = start_server(data, workers=0)
    ctx, page = signed_in(browser, srv, "operator at a robot with no walker yet")
    try:
        page.goto(f"/#/studies/{study.id}")
        expect(page.locator("#trial-card h2")).to_have_text(f"Trial {number}")
        expect(page.locator("#warnings")).to_contain_text(
            f"Offered again in place of #{second_number}: trial #{first_number}, withdrawn earlier in the same run of "
            "previews, is the likeliest of them to walk, and the study has no walker to run again.")
        expect(page.locator("#trial-card")).to_contain_text("62%")
        # Its own preview, shared: nothing to wait for; still over the study's limit, and the button says so.
        expect(page.locator("#approve")).to_have_text("Approve over the risk limit")
        screenshot(page, "offered_again_at_a_streaks_end")
        with srv.client() as api:
            withdrawn = api.trial(made[1].id)
        assert withdrawn.withdrawn and f"trial #{first_number}" in withdrawn.reason
        assert "62% against 31%" in withdrawn.reason
    finally:
        ctx.close()
        srv.stop()
