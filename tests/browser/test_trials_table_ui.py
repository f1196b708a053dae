"""The trials table at 5,000 trials: sort by any column (a parameter too, unscored last), parameter columns the
operator picks, filters by status, origin and outcome, and the selected trial in the page's address."""

from __future__ import annotations

import re

import dogbo.models  # noqa: F401  (every table, for the trials' foreign key)
import numpy as np
import pytest
from browser_helpers import screenshot, signed_in
from dogbo.core.db import Database
from dogbo.trials.models import Trial
from playwright.sync_api import expect

N = 5000


@pytest.fixture(scope="module")
def big_study(ui_server) -> dict:
    """A 9-D study with 5,000 trials written straight into the server's SQLite file (scoring that many through
    the API would take minutes): a third unscored proposals, the rest walked or fell, from two origins."""
    with ui_server.client() as api:
        study = api.create_study({"name": "table: 5,000 trials", "space": "raibert9d", "profile": "0.5",
                                  "seconds": 2, "grid": {"space": "raibert9d", "size": 16, "seconds": 1.0,
                                                         "variants": 0}, "neighbourhood": 0, "trial_budget": 6000})
        api.wait_for_grid(study.grid_id, timeout=300)
    rng = np.random.default_rng(23)
    lower, upper = np.array(study.safe_lower), np.array(study.safe_upper)
    params = lower + rng.random((N, len(lower))) * (upper - lower)
    kinds = rng.integers(0, 3, N)  # 0 unscored, 1 walked, 2 fell
    db = Database(f"sqlite:///{ui_server.data_dir / 'dogbo.sqlite'}")
    try:
        with db.session() as s:
            for i in range(N):
                scored = kinds[i] > 0
                s.add(Trial(study_id=study.id, number=i + 1, params=[float(v) for v in params[i]],
                            origin="grid" if i % 2 else "bo", status="completed" if scored else "proposed",
                            fell=None if not scored else bool(kinds[i] == 2),
                            x_fall=float(rng.uniform(0.2, 3.0)) if kinds[i] == 2 else None,
                            cost=None if not scored else float(rng.uniform(90, 99) if kinds[i] == 2
                                                               else rng.uniform(2, 9)),
                            proposal={"phi_sim": float(rng.uniform(0, 200))}, notes=f"run {i + 1}"))
    finally:
        db.dispose()
    return {"id": study.id, "params": params, "kinds": kinds}


def test_five_thousand_trials_sorted_filtered_and_linked(browser, ui_server, big_study):
    sid, params, kinds = big_study["id"], big_study["params"], big_study["kinds"]
    ctx, page = signed_in(browser, ui_server, "table reader", width=1400, height=900)
    try:
        page.goto(f"/#/studies/{sid}")
        expect(page.locator("#trials-count")).to_have_text(f"1–50 of {N}", timeout=30_000)
        rows = page.locator("#trials tbody tr")
        expect(rows.first).to_have_attribute("data-trial", re.compile(r"\d+"))
        expect(rows.first.locator("td").first).to_have_text(str(N))  # newest first

        # Pick a parameter column (the third), sort by it: the smallest value first, then the largest.
        picker = page.locator("#param-columns")
        picker.locator("summary").click()
        third = picker.locator("input[type=checkbox]").nth(2)
        name = third.get_attribute("data-param")
        third.check()
        header = page.locator("#trials th button[data-sort='param:2']")
        expect(header).to_have_text(name)
        header.click()
        expect(header).to_have_text(f"{name} ▲")
        first_value = float(rows.first.locator("td").nth(8).inner_text())
        assert first_value == pytest.approx(params[:, 2].min(), abs=0.006)
        header.click()
        expect(header).to_have_text(f"{name} ▼")
        expect(rows.first.locator("td").nth(8)).to_have_text(f"{params[:, 2].max():.2f}")

        # Cost, both ways: the unscored trials come last.
        cost = page.locator("#trials th button[data-sort='cost']")
        cost.click()
        expect(cost).to_have_text("cost ▲")
        expect(rows.first.locator("td").nth(4)).to_have_text("walked")
        cost.click()
        expect(cost).to_have_text("cost ▼")
        expect(rows.first.locator("td").nth(4)).to_have_text(re.compile(r"^fell at"))
        page.locator("#trials-count + div button", has_text="next").click()
        expect(page.locator("#trials-count")).to_have_text(f"51–100 of {N}")

        # Filters: outcome and origin together.
        page.select_option("#outcome-filter", "fell")
        expect(page.locator("#trials-count")).to_have_text(f"1–50 of {int((kinds == 2).sum())}")
        page.select_option("#origin-filter", "grid")
        fell_grid = int(sum(1 for i in range(N) if kinds[i] == 2 and i % 2))
        expect(page.locator("#trials-count")).to_have_text(f"1–50 of {fell_grid}")
        expect(page.locator("#trials tbody tr td:nth-child(3)")).to_have_text(["grid"] * 50)
        screenshot(page, "trials_table_5000_sorted_filtered")

        # The selected trial goes into the page's address; that address opens on the same trial.
        row = rows.nth(3)
        number = row.locator("td").first.inner_text()
        row.click()
        expect(page.locator("#trial-card h2")).to_have_text(f"Trial {number}")
        assert page.url.endswith(f"#/studies/{sid}/trials/{number}")
        other = ctx.new_page()
        other.goto(f"/#/studies/{sid}/trials/{number}")
        expect(other.locator("#trial-card h2")).to_have_text(f"Trial {number}", timeout=30_000)
    finally:
        ctx.close()
