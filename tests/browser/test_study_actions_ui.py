"""The operator's own controller as a trial, a scored trial corrected, a study archived, restored and copied:
in a real browser against a real server."""

from __future__ import annotations

import math
import re

from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect


def small_study(api, name: str):
    study = api.create_study({"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 3,
                              "safe_lower": [0.1, 0.2, 0.0, -1000, -200], "safe_upper": [0.6, 0.5, 0.1, -300, -60],
                              "grid": {"space": "raibert5d", "size": 16, "seconds": 1.0}, "neighbourhood": 0})
    api.wait_for_grid(study.grid_id, timeout=300)
    return study


def test_a_manual_trial_entered_scored_and_corrected(browser, ui_server):
    with ui_server.client() as api:
        study = small_study(api, "actions: manual")
    ctx, page = signed_in(browser, ui_server, "operator with a hunch")
    try:
        page.goto(f"/#/studies/{study.id}")
        page.locator("#manual-trial").click()
        dialog = page.locator("#manual-dialog")
        # Each parameter with its unit, starting from the defaults inside the safe box.
        expect(dialog.get_by_label("k (s)")).to_have_value("0.160")
        expect(dialog.get_by_label("K_pt (N/rad)")).to_have_value("-1000")
        expect(dialog).to_contain_text("safe 0.100 to 0.600")
        # Outside the safe box: refused with the reason, the dialog open and every value as typed.
        dialog.get_by_label("k (s)").fill("0.9")
        dialog.get_by_label("T (s)").fill("0.33")
        dialog.get_by_label("Notes").fill("my own gait")
        page.locator("#manual-submit").click()
        expect(page.locator("#manual-error")).to_contain_text("'k' = 0.9 is outside the study's safe box")
        expect(dialog.get_by_label("T (s)")).to_have_value("0.33")
        expect(dialog.get_by_label("Notes")).to_have_value("my own gait")
        dialog.get_by_label("k (s)").fill("0.42")
        page.locator("#manual-submit").click()
        expect(dialog).to_have_count(0)
        card = page.locator("#trial-card")
        expect(card.locator("h2")).to_have_text("Trial 1")
        expect(card).to_contain_text("Manual trial")
        expect(card.locator(".param").first).to_contain_text("0.420 s")
        expect(page.locator("#notes")).to_have_value("my own gait")
        with ui_server.client() as api:
            (made,) = api.trials(study.id).items
        assert made.origin == "manual" and made.params == [0.42, 0.33, 0.1, -1000.0, -150.0]

        # Run and score it (once its preview is done: before, Approve takes a second click; test_walk_risk_ui).
        expect(page.locator("#preview-outcome")).to_have_text(re.compile(r"^(walked|fell)"), timeout=60_000)
        page.get_by_role("button", name="Approve").click()
        expect(page.locator("#trial-status")).to_have_text("approved")
        page.get_by_role("button", name="Start").click()
        expect(page.locator("#trial-status")).to_have_text("running")
        page.locator("#score-outcome").select_option("walked")
        page.locator("#score-speeds").fill("0.35, 0.41, 0.44, 0.40")
        page.locator("#score-submit").click()
        expect(page.locator("#trial-status")).to_have_text("completed")
        walked = math.sqrt(0.05 ** 2 + 0.01 ** 2 + 0.04 ** 2)  # against the 0.4 m/s target
        expect(page.locator("#result")).to_have_text(f"walked 4 steps; cost {walked:.2f} (summary)")

        # The robot was caught at 1.5 m after all: correct the result, from the form filled with the old one.
        page.locator("#correct summary").click()
        expect(page.locator("#score-speeds")).to_have_value("0.35, 0.41, 0.44, 0.4")
        page.locator("#score-outcome").select_option("fell")
        page.locator("#score-x-fall").fill("1.5")
        page.locator("#score-submit").click()
        expect(page.locator(".toast").last).to_contain_text("Result corrected")
        expect(page.locator("#result")).to_have_text("fell at 1.50 m; cost 98.50 (summary)")
        screenshot(page, "manual_trial_corrected")
        with ui_server.client() as api:
            corrected = api.trial(made.id)
        assert corrected.status == "completed" and corrected.fell and corrected.cost == 98.5
        assert corrected.version == made.version + 4  # approve, start, score, correct
    finally:
        ctx.close()


def test_archive_restore_and_copy_a_study(browser, ui_server):
    with ui_server.client() as api:
        study = small_study(api, "actions: archive me")
    ctx, page = signed_in(browser, ui_server, "operator tidying up")
    try:
        page.goto(f"/#/studies/{study.id}")
        page.locator("#status-archived").click()
        page.locator("dialog").get_by_role("button", name="OK").click()
        expect(page.locator("#study-status")).to_have_text("archived")
        # Gone from the list; shown with "show archived".
        page.goto("/#/")
        expect(page.locator("#studies")).to_be_visible()
        expect(page.locator("#studies")).not_to_contain_text("actions: archive me")
        page.locator("#show-archived").check()
        row = page.locator("#studies tr").filter(has_text="actions: archive me")
        expect(row).to_contain_text("archived")
        screenshot(page, "studies_with_archived")
        row.get_by_role("link").click()
        page.locator("#status-active").click()  # "Restore"
        expect(page.locator("#study-status")).to_have_text("active")

        # Copy it: a taken name is refused and asked again as typed; then the copy opens.
        page.locator("#copy-study").click()
        name = page.locator("dialog").get_by_label("Name of the copy")
        expect(name).to_have_value("actions: archive me (copy)")
        name.fill("actions: archive me")
        page.locator("dialog").get_by_role("button", name="OK").click()
        expect(page.locator(".toast.error").last).to_contain_text("already exists")
        name = page.locator("dialog").get_by_label("Name of the copy")
        expect(name).to_have_value("actions: archive me")
        name.fill("actions: the copy")
        page.locator("dialog").get_by_role("button", name="OK").click()
        expect(page.locator("#study-header h1")).to_contain_text("actions: the copy")
        with ui_server.client() as api:
            copy = next(s for s in api.studies() if s.name == "actions: the copy")
            original = api.study(study.id)
        assert page.url.endswith(f"#/studies/{copy.id}") and copy.id != original.id
        assert (copy.grid_id, copy.safe_lower, copy.safe_upper, copy.profile, copy.seconds) == (
            original.grid_id, original.safe_lower, original.safe_upper, original.profile, original.seconds)
        assert copy.trial_counts == {} and original.status == "active"
    finally:
        ctx.close()
