"""The new-study form: a line explaining each choice, bounds rounded to what a person reads (and sent exact),
every error at its field once, the grid's build time estimated from this server's pace, and no baseline trial of
the VNMC's defaults (they fall by design) unless asked."""

from __future__ import annotations

import re

from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect


def test_the_form_explains_rounds_reports_each_error_at_its_field_and_estimates_the_build(browser, ui_server):
    ctx, page = signed_in(browser, ui_server, "operator filling the form")
    try:
        page.goto("/#/")
        form = page.locator("#create-study")
        # Each choice explained in a line, following the option chosen.
        expect(form.locator("#explain-kernel")).to_contain_text("the default")
        form.get_by_label("Kernel").select_option("se")
        expect(form.locator("#explain-kernel")).to_contain_text("knows no simulation")
        expect(form.locator("#explain-acquisition")).to_contain_text("expected improvement")
        expect(form.locator("#explain-cost_kind")).to_contain_text("a fall costs 100 minus the distance walked")
        # The 9-D box: theta_des's bound as a person reads it.
        form.get_by_label("Controller space").select_option("raibert9d")
        expect(form.get_by_label("theta_des safe lower")).to_have_value("-0.392699")
        # The build time, from BENCHMARKS.md's pace until this server has built a grid, then from its own.
        form.get_by_label("New grid: points").fill("16384")
        form.get_by_label("New grid: seconds per run").fill("5")
        expect(form.locator("#grid-estimate")).to_have_text(re.compile(r"^build time about \d+(\.\d)? (s|min|h) \("))

        # Four mistakes: each at its field, counted once at the foot, no toast.
        form.get_by_label("Name", exact=True).fill("")
        form.get_by_label("Trial budget").fill("0")
        form.get_by_label("New grid: points").fill("2.5")
        form.get_by_label("k safe lower").fill("5")
        form.get_by_role("button", name="Create study").click()
        for field, text in [("name", "give the study a name"), ("trial_budget", "whole number from 1"),
                            ("grid_size", "the grid's points must be a whole number"),
                            ("lo_0", "k: the lower bound must be under the upper")]:
            expect(form.locator(f"#err-{field}")).to_contain_text(text)
            expect(form.locator(f"#new-{field}")).to_have_attribute("aria-invalid", "true")
        expect(form.locator("p.error[role=alert]")).to_have_text("4 fields to fix (marked above).")
        expect(page.locator("#toasts .toast")).to_have_count(0)
        screenshot(page, "study_form_errors_at_fields")

        # Fixed, left at the shown bounds: the study gets the space's exact bounds.
        form.get_by_label("Name", exact=True).fill("form: 9-D, exact bounds")
        form.get_by_label("Trial budget").fill("20")
        form.get_by_label("New grid: points").fill("16")
        form.get_by_label("New grid: seconds per run").fill("1")
        form.get_by_label("k safe lower").fill("0")
        form.get_by_label("Simulations around each known controller").fill("0")
        form.get_by_role("button", name="Create study").click()
        expect(page.locator("#study-header h1")).to_contain_text("form: 9-D, exact bounds")
        with ui_server.client() as api:
            made = next(s for s in api.studies() if s.name == "form: 9-D, exact bounds")
        assert made.safe_lower[5] == -0.39269908169872414
        assert made.safe_lower[0] == 0.0

        # The VNMC's defaults are no baseline unless asked.
        page.goto("/#/")
        form = page.locator("#create-study")
        form.get_by_label("Controller space").select_option("vnmc50")
        expect(form.get_by_label("Start from the space's defaults")).not_to_be_checked()
        form.get_by_label("Controller space").select_option("raibert5d")
        expect(form.get_by_label("Start from the space's defaults")).to_be_checked()
    finally:
        ctx.close()


def test_a_problem_the_server_finds_is_shown_at_its_field(browser, ui_server):
    ctx, page = signed_in(browser, ui_server, "operator with a bad profile")
    try:
        page.goto("/#/")
        form = page.locator("#create-study")
        form.get_by_label("Name", exact=True).fill("form: a bad profile")
        form.get_by_label("Speed profile").fill("fast please")
        form.get_by_role("button", name="Create study").click()
        expect(form.locator("#err-profile")).to_be_visible()
        expect(form.locator("#new-profile")).to_have_attribute("aria-invalid", "true")
        expect(form.locator("p.error[role=alert]")).to_have_text("1 field to fix (marked above).")
    finally:
        ctx.close()
