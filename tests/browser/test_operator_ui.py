"""The operator's day in a real browser: create a study, watch its grid build, review a proposal with its
preview, approve, start, score; a second browser follows live; refused actions say why."""

from __future__ import annotations

import re

from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect

LIVE = 2500  # ms: a change in one browser shows in the other within 2 s (+ rendering)


def create_study(page, name: str, *, from_defaults: bool) -> None:
    page.goto("/#/")
    # No risk limit: Approve is one click once the preview is done (the limit: test_walk_risk_ui).
    submit_study_form(page, name, from_defaults=from_defaults, profile="0.4x10", seconds="6", points="48",
                      grid_seconds="1.5", fall_risk="100")


def submit_study_form(page, name: str, *, from_defaults: bool, profile: str, seconds: str, points: str,
                      grid_seconds: str, fall_risk: str | None = None) -> None:
    """Fill the study form open on ``page`` (its space as chosen), with a stand-in robot; create; wait for the
    grid."""
    form = page.locator("#create-study")
    form.get_by_label("Name", exact=True).fill(name)
    form.get_by_label("Start from the space's defaults").set_checked(from_defaults)
    form.get_by_label("Simulations around each known controller").fill("4")
    form.get_by_label("Speed profile").fill(profile)
    form.get_by_label("Trial length (s)").fill(seconds)
    form.get_by_label("New grid: points").fill(points)
    form.get_by_label("New grid: seconds per run").fill(grid_seconds)
    form.get_by_label("Robot", exact=True).select_option("stand-in")
    if fall_risk is not None:
        form.get_by_label("Fall risk a proposal may carry").fill(fall_risk)
    form.get_by_role("button", name="Create study").click()
    expect(page.locator("#study-header h1")).to_contain_text(name)
    # The grid build shows its progress, then goes away when complete.
    expect(page.locator("#study-header")).to_contain_text("grid")
    expect(page.locator("#grid-bar")).to_have_count(0, timeout=120_000)


def test_review_approve_run_score_and_a_second_browser_follows(browser, ui_server):
    ctx_a, a = signed_in(browser, ui_server, "operator at the robot")
    create_study(a, "ui: full loop", from_defaults=True)
    study_url = a.url
    ctx_b, b = signed_in(browser, ui_server, "tablet", width=820, height=1180)
    b.goto(study_url)
    expect(b.locator("#study-header h1")).to_contain_text("ui: full loop")

    # Trial 1 is the space's defaults, waiting for the operator: no proposal before it is scored.
    card = a.locator("#trial-card")
    expect(card.locator("h2")).to_have_text("Trial 1")
    expect(a.locator("#trial-status")).to_have_text("proposed")
    expect(card).to_contain_text("Baseline")
    # The simulator's search around it ends on the card without a reload (4 simulations here).
    expect(card).to_contain_text("search around it: 4 simulations", timeout=60_000)
    expect(card.locator(".param")).to_have_count(5)
    expect(a.locator("#preview-outcome")).to_have_text(re.compile(r"^(walked|fell)"), timeout=60_000)
    expect(b.locator("#trial-status")).to_have_text("proposed", timeout=LIVE)
    screenshot(a, "study_page_proposal_1280x800")

    a.get_by_role("button", name="Approve").click()
    expect(a.locator("#trial-status")).to_have_text("approved")
    expect(b.locator("#trial-status")).to_have_text("approved", timeout=LIVE)
    a.get_by_role("button", name="Start").click()
    expect(a.locator("#trial-status")).to_have_text("running")
    expect(b.locator("#trial-status")).to_have_text("running", timeout=LIVE)

    assert a.locator("#plot-history").get_attribute("data-points") == "0"
    a.locator("#score-outcome").select_option("walked")
    a.locator("#score-speeds").fill("0.35, 0.41, 0.44, 0.40")
    a.locator("#score-notes").fill("clean walk, slight lean")
    a.locator("#score-submit").click()
    # Scoring proposes the next trial by itself; the table and the history plot take the result.
    expect(card.locator("h2")).to_have_text("Trial 2", timeout=10_000)
    row = a.locator("#trials tr[data-trial]").filter(has_text="completed")
    expect(row).to_have_count(1)
    expect(row.locator("td").nth(3)).to_have_text(re.compile(r"\d+\.\d\d"))
    expect(a.locator("#plot-history")).to_have_attribute("data-points", "1")
    expect(a.locator("#best-cost")).not_to_have_text("best cost –")
    # The second browser sees all of it without a reload.
    expect(b.locator("#trials tr[data-trial]").filter(has_text="completed")).to_have_count(1, timeout=LIVE)
    expect(b.locator("#plot-history")).to_have_attribute("data-points", "1", timeout=LIVE)
    screenshot(a, "study_page_after_result_1280x800")
    screenshot(b, "study_page_tablet_820x1180")
    ctx_a.close()
    ctx_b.close()


def test_refused_actions_say_why(browser, ui_server):
    ctx_a, a = signed_in(browser, ui_server, "operator A")
    create_study(a, "ui: refusals", from_defaults=False)
    a.get_by_role("button", name="Propose").click()
    expect(a.locator("#trial-status")).to_have_text("proposed")
    expect(a.locator("#trial-card")).to_contain_text("highest phi")
    # Approve is one click once the preview is done (before, it takes a second one: test_walk_risk_ui).
    expect(a.locator("#preview-outcome")).to_have_text(re.compile(r"^(walked|fell)"), timeout=60_000)
    ctx_b, b = signed_in(browser, ui_server, "operator B")
    b.goto(a.url)
    expect(b.locator("#trial-status")).to_have_text("proposed")
    expect(b.locator("#preview-outcome")).to_have_text(re.compile(r"^(walked|fell)"), timeout=60_000)

    # A starts a note; B saves one first; A's save is refused, A's text is kept.
    a.locator("#notes").fill("A: the left foot scuffs")
    b.locator("#notes").fill("B: battery at 60%")
    b.locator("#save-notes").click()
    expect(b.locator(".toast")).to_contain_text("Notes saved")
    a.locator("#save-notes").click()
    expect(a.locator(".toast.error").first).to_contain_text("edited by someone else")
    expect(a.locator("#notes")).to_have_value("A: the left foot scuffs")
    expect(a.locator("#stale")).to_contain_text("changed in another browser")

    # B approves; A, still on the card it is editing, presses Approve too: refused with the reason.
    b.get_by_role("button", name="Approve").click()
    expect(b.locator("#trial-status")).to_have_text("approved")
    a.get_by_role("button", name="Approve").click()
    expect(a.locator(".toast.error").last).to_contain_text(re.compile(r"Not done: .*(version|approved)"))
    screenshot(a, "study_page_refused_action")
    ctx_a.close()
    ctx_b.close()


def test_a_vnmc_study_from_the_form(browser, ui_server):
    """The 50-D VNMC space is in the form like the others: its 50 parameters in the safe box, a proposal."""
    ctx, page = signed_in(browser, ui_server, "operator VNMC")
    page.goto("/#/")
    form = page.locator("#create-study")
    form.get_by_label("Controller space").select_option("vnmc50")
    expect(form.get_by_label("Tr_Sw safe upper")).to_have_value("1.25")
    expect(form.get_by_label("theta0 safe lower")).to_have_value("0.75")
    expect(form.locator("input[name^='lo_']")).to_have_count(50)
    # the space's set-up: 30 s after the switch for its grid as for its trials, 0.5 m/s
    expect(form.get_by_label("New grid: seconds per run")).to_have_value("30")
    expect(form.get_by_label("Speed profile")).to_have_value("0.5")
    submit_study_form(page, "ui: VNMC", from_defaults=False, profile="0.5", seconds="2", points="16", grid_seconds="1")
    page.get_by_role("button", name="Propose").click()
    expect(page.locator("#trial-status")).to_have_text("proposed")
    expect(page.locator("#trial-card")).to_contain_text("Tr_Sw")
    ctx.close()
