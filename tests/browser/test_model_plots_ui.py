"""The model's plots on the study page in a real browser: importance, slices, the 2-D map and predicted against
observed drawn from the study's data, walked and fell marked apart, downloads, two studies on one history,
and a line instead of plots while there is no model; on a desktop, a tablet and a phone."""

from __future__ import annotations

import re
from pathlib import Path

import httpx
import pytest
from browser_helpers import screenshot, signed_in
from playwright.sync_api import expect

# (walked?, cost or distance before the fall): on the profile "0.4x10" a three-step walk at 0.4 + c w costs c (w of
# norm 1, its steps apart: a one-step walk does not cover the trial, trials.plausibility).
STEP_SHARES = [1 / 14 ** 0.5, 2 / 14 ** 0.5, 3 / 14 ** 0.5]
RESULTS = [(True, 2.0), (True, 0.6), (False, 3.0), (True, 1.2)]


def scored_study(api, name: str, grid_id: int | None, results: list[tuple[bool, float]]) -> int:
    spec = {"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 4, "neighbourhood": 0,
            "robot": {"kind": "stand-in"}, "trial_budget": 30}
    spec.update({"grid_id": grid_id} if grid_id else {"grid": {"space": "raibert5d", "size": 48, "seconds": 1.5}})
    study = api.create_study(spec)
    assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
    for k, (walked, value) in enumerate(results):
        u = (k + 0.5) / len(results)
        t = api.add_manual_trial(study.id, [0.25 + 0.3 * u, 0.3, 0.05 * u, -1000.0 + 300 * u, -150.0])
        t = api.start(t.id, api.approve(t.id, t.version).version)
        if walked:
            api.post_result(t.id, t.version, fell=False, step_speeds=[0.4 + value * w for w in STEP_SHARES])
        else:
            api.post_result(t.id, t.version, fell=True, x_fall=value)
    return study.id


@pytest.fixture(scope="module")
def studies(ui_server) -> dict:
    with ui_server.client() as api:
        a = scored_study(api, "model: four trials", None, RESULTS)
        grid = api.study(a).grid_id
        b = scored_study(api, "model: other", grid, [(True, 1.5), (True, 0.9)])
        empty = scored_study(api, "model: none yet", grid, [(True, 1.0)])
    return {"a": a, "b": b, "empty": empty}


@pytest.mark.slow
def test_the_model_plots_render_with_data_and_marked_outcomes(browser, ui_server, studies, tmp_path):
    ctx, page = signed_in(browser, ui_server, "model plots")
    page.goto(f"/#/studies/{studies['a']}")
    status = page.locator("#model-status")
    expect(status).to_contain_text("Kernel dog_cost on log(1 + cost), 4 scored trials", timeout=20_000)
    expect(status).to_contain_text("Predicted costs are clamped to what a cost can be, 0 to 100")
    # The leave-one-out check says in one line whether to trust the model: 4 trials are too few.
    expect(page.locator("#model-figures")).to_contain_text("The model is not trustworthy yet: 4 scored trials")
    # Importance: one bar per parameter, the most important named on the plot.
    importance = page.locator("#plot-importance svg")
    expect(importance.locator("rect.bar")).to_have_count(5)
    names = [page.locator("#contour-x option").nth(i).get_attribute("value") for i in range(5)]
    first = importance.get_attribute("data-first")
    assert first in names and importance.locator("rect.bar").first.get_attribute("data-parameter") == first
    # Predicted against observed: every scored trial, three walked and one fell, drawn apart.
    loo = page.locator("#plot-loo svg")
    expect(loo.locator(".trial.walked")).to_have_count(3)
    expect(loo.locator("path.trial.fell")).to_have_count(1)
    assert loo.locator("circle.trial").count() == 3  # a walk is a circle, a fall a triangle
    # A slice per parameter (5 here), each with the trials on it.
    slices = page.locator("#model-slices .plot-slice")
    expect(slices).to_have_count(5)
    for i in range(5):
        expect(slices.nth(i).locator(".trial.fell")).to_have_count(1)
        expect(slices.nth(i).locator("path.mean")).to_have_count(1)
    # The map: bins x bins cells (4 x 4 for this grid's 47 candidates), the empty ones shown as such; trials on it.
    contour = page.locator("#plot-contour svg")
    expect(contour).to_have_attribute("data-bins", "4")
    expect(contour.locator("rect.cell")).to_have_count(16)
    assert contour.locator("rect.cell:not(.empty)").count() > 0
    expect(contour.locator(".trial.fell")).to_have_count(1)
    # The user picks the map's parameters: it is fetched again for them.
    x_param = page.locator("#contour-x option").nth(4).get_attribute("value")
    y_param = page.locator("#contour-y option").nth(0).get_attribute("value")
    page.select_option("#contour-x", x_param)
    page.select_option("#contour-y", y_param)
    shown = page.locator("#plot-contour svg")
    expect(shown).to_have_attribute("aria-label", f"best predicted cost over {x_param} and {y_param}")
    page.select_option("#contour-show", "mean")
    expect(shown).to_have_attribute("aria-label", f"mean predicted cost over {x_param} and {y_param}")
    # The history plot marks falls too: a circle walked, a triangle fell, as in every plot.
    expect(page.locator("#plot-history")).to_have_attribute("data-points", "4")
    expect(page.locator("#plot-history circle.trial")).to_have_count(3)
    expect(page.locator("#plot-history path.trial.fell")).to_have_count(1)

    # Downloads: the SVG as drawn, and a PNG made from it.
    with page.expect_download() as got:
        page.locator("#plot-importance button[data-format=svg]").click()
    # Each download is titled with the study's name and id, and named after them.
    a = studies["a"]
    svg_file = Path(got.value.path())
    assert got.value.suggested_filename == f"study_{a}_model_four_trials_importance.svg"
    text = svg_file.read_text()
    assert "<svg" in text and 'class="bar"' in text
    assert f"model: four trials (study {a}): Parameter importance" in text
    with page.expect_download() as got:
        page.locator("#plot-loo button[data-format=png]").click()
    assert got.value.suggested_filename == f"study_{a}_model_four_trials_predicted_vs_observed.png"
    assert Path(got.value.path()).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with page.expect_download() as got:  # the optimizer's plots download as the model's do
        page.locator("#plots figure:has(#plot-history) button[data-format=svg]").click()
    assert got.value.suggested_filename == f"study_{a}_model_four_trials_history.svg"
    text = Path(got.value.path()).read_text()
    assert f"model: four trials (study {a}): Best cost so far" in text and text.count('class="trial ') == 4

    # Parallel coordinates: every parameter of a 5-D study by default; the operator picks the axes.
    parallel = page.locator("#plot-parallel")
    names = page.locator("#parallel-axes input[type=checkbox]")
    expect(names).to_have_count(5)
    all_axes = [names.nth(i).get_attribute("data-param") for i in range(5)]
    expect(parallel).to_have_attribute("data-axes", ",".join([*all_axes, "cost"]))
    page.locator("#parallel-axes summary").click()
    names.nth(1).uncheck()
    expect(parallel).to_have_attribute("data-axes", ",".join([all_axes[0], *all_axes[2:], "cost"]))
    expect(page.locator("#parallel-axes summary")).to_have_text("axes (4 of 5)")
    expect(parallel.locator("path.trial")).to_have_count(4)  # a line per scored trial
    expect(parallel.locator("path.trial.fell")).to_have_attribute("stroke-dasharray", "5 3")

    # Three studies on one history plot, each named whole in the legend with its falls.
    compare = page.locator("#plot-compare svg")
    expect(compare).to_have_attribute("data-studies", "1")
    page.locator("#compare-with summary").click()
    page.locator(f"#compare-with input[value='{studies['b']}']").check()
    expect(page.locator("#plot-compare svg")).to_have_attribute("data-studies", "2")
    page.locator(f"#compare-with input[value='{studies['empty']}']").check()
    expect(page.locator("#plot-compare svg")).to_have_attribute("data-studies", "3")
    series = page.locator("#plot-compare path.series")
    expect(series).to_have_count(3)
    assert [series.nth(i).get_attribute("data-points") for i in range(3)] == ["4", "2", "1"]
    expect(page.locator("#plot-compare .trial.fell")).to_have_count(1)
    expect(page.locator("#plot-compare .legend-name").first).to_have_text(
        f"model: four trials (study {a}): 4 scored, 1 fell")
    expect(page.locator("#plot-compare .legend-name").nth(1)).to_have_text(
        f"model: other (study {studies['b']}): 2 scored, 0 fell")
    page.locator("#diagnostics").scroll_into_view_if_needed()
    screenshot(page, "model_plots_1280x800")
    ctx.close()


@pytest.mark.slow
@pytest.mark.parametrize("width, height", [(820, 1180), (390, 844)])
def test_the_model_plots_fit_a_tablet_and_a_phone(browser, ui_server, studies, width, height):
    ctx, page = signed_in(browser, ui_server, f"model plots {width}", width=width, height=height)
    page.goto(f"/#/studies/{studies['a']}")
    expect(page.locator("#plot-importance svg rect.bar")).to_have_count(5, timeout=20_000)
    expect(page.locator("#model-slices .plot-slice")).to_have_count(5)
    # Nothing of the panel reaches past the screen's width (no horizontal scrolling for it).
    overflow = page.evaluate("""() => [...document.querySelectorAll(
            '#diagnostics, #diagnostics figure, #diagnostics svg, #diagnostics select')]
        .map(e => e.getBoundingClientRect().right)
        .filter(r => r > document.documentElement.clientWidth + 0.5).length""")
    assert overflow == 0
    page.locator("#diagnostics").scroll_into_view_if_needed()
    screenshot(page, f"model_plots_{width}x{height}")
    ctx.close()


@pytest.mark.slow
def test_no_model_yet_is_a_line_not_a_broken_plot(browser, ui_server, studies):
    ctx, page = signed_in(browser, ui_server, "model plots, none yet")
    page.goto(f"/#/studies/{studies['empty']}")
    expect(page.locator("#model-status")).to_contain_text("No model to show yet: the model needs 2 scored trials",
                                                          timeout=20_000)
    expect(page.locator("#model-figures")).to_be_hidden()
    expect(page.locator("#model-slices .plot-slice")).to_have_count(0)
    expect(page.locator("#plot-compare svg")).to_have_attribute("data-studies", "1")  # the history still shows
    ctx.close()


@pytest.mark.slow
def test_a_grid_build_shows_its_time_left(browser, ui_server):
    with ui_server.client() as api:  # 640 points: some seconds of building, cancelled once the ETA shows
        study = api.create_study({"name": "model: eta", "space": "raibert5d", "profile": "0.4x10", "seconds": 4,
                                  "grid": {"space": "raibert5d", "size": 640, "seconds": 2.0}, "neighbourhood": 0})
    ctx, page = signed_in(browser, ui_server, "grid eta")
    page.goto(f"/#/studies/{study.id}")
    expect(page.locator("#grid-eta")).to_have_text(re.compile(r"^ · about \d+ (s|min) left \([\d.]+ points/s\)$"),
                                                   timeout=30_000)
    r = httpx.post(f"{ui_server.url}/api/v1/grids/{study.grid_id}/cancel",
                   headers={"Authorization": f"Bearer {ui_server.token}"})
    assert r.status_code == 200
    expect(page.locator("#grid-cancelled")).to_be_visible(timeout=10_000)
    expect(page.locator("#grid-eta")).to_have_count(0)  # a cancelled build has no time left
    ctx.close()
