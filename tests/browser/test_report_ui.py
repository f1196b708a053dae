"""The study report in the browser: the study page's Report link opens the server's one-page report with Print
and Download, for a viewer too; the page's jobs panel counts the study's own jobs."""

from __future__ import annotations

from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect
from test_roles_ui import scored_study


def test_the_report_page_shows_the_study_on_one_page(browser, ui_server):
    with ui_server.client() as api:
        study = scored_study(api, "report: knee test")
        for trial in api.trials(study.id).items:  # both previews done: the panel's counts stay as read below
            api.wait_for_preview(trial.id)
    ctx, page = signed_in(browser, ui_server, "notebook", role="viewer")
    try:
        page.goto(f"/#/studies/{study.id}")
        # The jobs panel: this study's jobs, the pool's as the shared pool's.
        with ui_server.client() as api:
            previews = api.jobs(study.id)["previews"]
        assert sum(previews.values()) == 2  # trial 1's and trial 2's previews, not the other studies'
        expect(page.locator("#study-jobs")).to_contain_text(
            "its previews: " + ", ".join(f"{n} {k}" for k, n in previews.items()))
        expect(page.locator("#pool-line")).to_contain_text("The pool, shared by every study: ")
        page.locator("#report-link").click()
        expect(page).to_have_url(f"{ui_server.url}/#/studies/{study.id}/report")
        report = page.frame_locator("#report-frame")
        expect(report.locator("#report-title")).to_have_text(f"Study {study.id}: report: knee test")
        expect(report.locator("#report-best")).to_contain_text("Trial #1 (baseline)")
        expect(report.locator("#report-best tr")).to_have_count(6)  # a header and the 5 parameters with units
        expect(report.locator("#report-history circle")).to_have_count(1)
        expect(report.locator("#report-history circle")).to_be_visible()  # drawn, not swallowed by the line's tag
        expect(report.locator("#report-model")).to_contain_text("No model check")  # one scored trial: no model
        expect(report.locator("#report-trials tbody tr")).to_have_count(2)
        expect(page.locator("#report-print")).to_be_enabled()
        download = page.locator("#report-download")
        expect(download).to_have_attribute("download", f"study_{study.id}_report_knee_test_report.html")
        with page.expect_download() as got:
            download.click()
        saved = got.value.path().read_text()
        assert saved.startswith("<!doctype html>") and "report: knee test" in saved
        # The frame is as tall as the page it shows: nothing scrolls inside it.
        height = page.locator("#report-frame").evaluate("f => f.getBoundingClientRect().height")
        inner = page.locator("#report-frame").evaluate("f => f.contentDocument.documentElement.scrollHeight")
        assert height >= inner
        screenshot(page, "study_report")
        page.locator("#report-back").click()
        expect(page.locator("#study-header h1")).to_contain_text("report: knee test")
    finally:
        ctx.close()
