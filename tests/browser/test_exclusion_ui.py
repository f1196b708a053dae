"""A flagged result on the trial card in a real browser: its flags and that it is held out, the operator's Include
and Exclude buttons (with a reason), and the best cost that follows them."""

from __future__ import annotations

from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect


def test_a_flagged_result_is_held_out_until_the_operator_includes_it(browser, ui_server):
    with ui_server.client() as api:
        study = api.create_study({"name": "ui: a flagged result", "space": "raibert5d", "profile": "0.4x10",
                                  "seconds": 6, "neighbourhood": 0, "robot": {"kind": "stand-in"},
                                  "grid": {"space": "raibert5d", "size": 16, "seconds": 1.0}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        real = api.add_manual_trial(study.id, [0.1, 0.3, 0.0, -1000.0, -150.0])
        real = api.start(real.id, api.approve(real.id, real.version).version)
        api.post_result(real.id, real.version, fell=False, step_speeds=[0.31, 0.38, 0.42, 0.4, 0.37])
        fake = api.add_manual_trial(study.id, [0.2, 0.3, 0.0, -1000.0, -150.0])
        fake = api.start(fake.id, api.approve(fake.id, fake.version).version)
        fake = api.post_result(fake.id, fake.version, fell=False, step_speeds=[0.4] * 10)
        assert fake.excluded and fake.cost == 0.0
    ctx, page = signed_in(browser, ui_server, "operator checking results")
    page.goto(f"/#/studies/{study.id}")
    best = page.locator("#best-cost")
    expect(best).to_have_text("best cost 0.10")  # the real walk's (0.099), not the flagged 0
    page.locator(f"#trials tr[data-trial='{fake.id}']").click()
    card = page.locator("#trial-card")
    expect(card.locator("h2")).to_have_text(f"Trial {fake.number}")
    warnings = page.locator("#warnings")
    expect(warnings).to_contain_text("Flagged (speed_tracking): the 10 steps track the target speed within 0 m/s")
    expect(warnings).to_contain_text("Flagged (identical_step_speeds)")
    expect(warnings).to_contain_text("Held out of the model and the best cost until an operator includes it")
    expect(page.locator(f"#trials tr[data-trial='{fake.id}'] td").nth(3)).to_have_text("0.00 excluded")
    screenshot(page, "trial_card_flagged_1280x800")

    page.get_by_role("button", name="Include in the model…").click()
    page.locator("#ask-reason").fill("checked the video: a real walk")
    page.get_by_role("button", name="OK").click()
    expect(warnings).to_contain_text("Included in the model by operator checking results: checked the video: a real "
                                     "walk")
    expect(best).to_have_text("best cost 0.00")
    page.get_by_role("button", name="Exclude from the model…").click()
    page.locator("#ask-reason").fill("the log was edited")
    page.get_by_role("button", name="OK").click()
    expect(warnings).to_contain_text("Excluded from the model and the best cost by operator checking results: "
                                     "the log was edited")
    expect(best).to_have_text("best cost 0.10")
    ctx.close()
