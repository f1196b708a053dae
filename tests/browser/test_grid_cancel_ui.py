"""The grid build on the study page: the operator cancels it for good, and the page says what that means."""

from __future__ import annotations

from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect


def test_cancel_a_grid_build_from_the_study_page(browser, ui_server):
    with ui_server.client() as api:
        study = api.create_study({"name": "ui: a grid to cancel", "space": "raibert5d", "seconds": 2.0,
                                  "grid": {"space": "raibert5d", "size": 20_000, "seconds": 2.0}})
    ctx, page = signed_in(browser, ui_server, "operator cancelling a build")
    try:
        page.goto(f"/#/studies/{study.id}")
        progress = page.locator("#grid-progress")
        expect(progress).to_contain_text(f"Grid {study.grid_id} building")
        page.locator("#grid-cancel").click()
        dialog = page.locator("dialog")
        expect(dialog).to_contain_text("never resumed")
        dialog.get_by_role("button", name="Cancel").click()  # changed their mind: still building
        expect(progress).to_contain_text("building")
        page.locator("#grid-cancel").click()
        page.locator("dialog").get_by_role("button", name="OK").click()
        expect(progress).to_contain_text(f"Grid {study.grid_id} cancelled")
        expect(page.locator("#grid-cancelled")).to_contain_text("create a study with a new grid")
        expect(page.locator("#grid-cancel")).to_have_count(0)
        screenshot(page, "grid-cancelled")
        with ui_server.client() as api:
            assert api.grid(study.grid_id).status == "cancelled"
    finally:
        ctx.close()
