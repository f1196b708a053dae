"""The study page on a tablet at the robot (820x1180) and on a phone (390 wide): everything fits the width,
no horizontal scrolling, with a trial's card, the 3-D view, the table and the plots all showing data."""

from __future__ import annotations

import pytest
from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect

SIZES = {"tablet": (820, 1180), "phone": (390, 844)}


@pytest.fixture(scope="module")
def scored_study(ui_server) -> int:
    """A study with a finished grid, two scored trials (one walked, one fell) and a proposal waiting."""
    with ui_server.client() as api:
        study = api.create_study({"name": "layout: a study with history", "space": "raibert5d", "profile": "0.5",
                                  "seconds": 2.0, "grid": {"space": "raibert5d", "size": 48, "seconds": 1.0},
                                  "neighbourhood": 0, "fall_risk": 1})  # no proposal withdrawn by its preview
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        for outcome in ({"fell": False, "x_fall": None, "step_speeds": [0.45, 0.5, 0.52, 0.49]},
                        {"fell": True, "x_fall": 0.8, "step_speeds": [0.3, 0.6]}):
            (trial,) = api.propose(study.id)
            api.wait_for_preview(trial.id)
            trial = api.approve(trial.id, trial.version)
            trial = api.start(trial.id, trial.version)
            api.post_result(trial.id, trial.version, **outcome)
        (waiting,) = api.propose(study.id)
        api.wait_for_preview(waiting.id)
    return study.id


def _horizontal_overflow(page) -> list[str]:
    """What sticks out past the viewport's right edge (empty when the page needs no horizontal scrolling)."""
    return page.evaluate("""() => {
        const width = document.documentElement.clientWidth;
        if (document.documentElement.scrollWidth <= width) return [];
        return [...document.querySelectorAll('body *')].filter((el) => el.getBoundingClientRect().right > width + 1)
            .slice(0, 8).map((el) => `${el.tagName.toLowerCase()}#${el.id}.${el.className}`);
    }""")


@pytest.mark.parametrize("size", list(SIZES))
def test_the_study_page_fits_a_tablet_and_a_phone(browser, ui_server, scored_study, size):
    width, height = SIZES[size]
    ctx, page = signed_in(browser, ui_server, f"layout on a {size}", width=width, height=height)
    try:
        # The finished grid's points are fetched once, for the phi-against-cost plot (the grid under the trials).
        with page.expect_response(lambda r: "/api/v1/grids/" in r.url and "/points" in r.url) as points:
            page.goto(f"/#/studies/{scored_study}")
        assert points.value.ok and len(points.value.json()["phi"]) == 48
        expect(page.locator("#trial-card")).to_have_attribute("data-status", "proposed")
        page.locator("#open-3d").click()
        expect(page.frame_locator("#viewer-frame").get_by_text("simulated preview")).to_be_visible(timeout=30_000)
        expect(page.locator("#table-slot tr[data-status='completed']")).to_have_count(2)
        page.wait_for_timeout(500)  # the plots draw on the next frames
        assert _horizontal_overflow(page) == []
        screenshot(page, f"study-page-{size}-{width}x{height}")
        page.goto("/#/")
        expect(page.get_by_text("layout: a study with history")).to_be_visible()
        assert _horizontal_overflow(page) == []
        screenshot(page, f"studies-{size}-{width}x{height}")
    finally:
        ctx.close()
