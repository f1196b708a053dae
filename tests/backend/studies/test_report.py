"""The study report (GET /studies/{id}/report, ``dogbo study report``) on a real server: a study of known trials,
read back from the page's own sections."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import httpx
import numpy as np
import pytest
from dogbo.cli.main import app
from dogbo_sim.spaces import get_space
from typer.testing import CliRunner

from tests.backend.studies.test_diagnostics import PROFILE_TARGET, STEP_SHARES

NAME = "report <b>knee</b> & co"
# (parameters as shares of the box, cost or None for a fall)
TRIALS = [(0.2, 1.4), (0.5, 0.8), (0.7, None), (0.3, 0.55), (0.9, 2.1), (0.6, 1.1)]


class Sections(HTMLParser):
    """The text of each <section id=...>, and the table rows and SVG marks inside them."""

    def __init__(self) -> None:
        super().__init__()
        self.section: str | None = None
        self.text: dict[str, str] = {}
        self.rows: dict[str, list[list[str]]] = {}
        self.marks: list[tuple[str, dict[str, str | None]]] = []
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "section":
            self.section = a["id"]
            self.text[self.section] = ""
            self.rows[self.section] = []
        elif tag == "tr" and self.section:
            self.rows[self.section].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag in ("circle", "path") and self.section == "report-history":
            self.marks.append((tag, a))

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._cell is not None and self.section:
            self.rows[self.section][-1].append("".join(self._cell).strip())
            self._cell = None
        elif tag == "section":
            self.section = None

    def handle_data(self, data: str) -> None:
        if self.section:
            self.text[self.section] += data
        if self._cell is not None:
            self._cell.append(data)


@pytest.fixture(scope="module")
def study(server, ready_study) -> dict:
    space = get_space("raibert5d")
    with server.client() as api:
        sid = api.create_study({"name": NAME, "space": "raibert5d", "profile": "0.4x10", "seconds": 6, "kernel": "se",
                                "grid_id": ready_study["grid_id"], "neighbourhood": 0, "trial_budget": 40}).id
        params = []
        for share, cost in TRIALS:
            x = [float(v) for v in space.lower + share * (space.upper - space.lower)]
            params.append(x)
            t = api.add_manual_trial(sid, x)
            t = api.start(t.id, api.approve(t.id, t.version).version)
            if cost is None:
                api.post_result(t.id, t.version, fell=True, x_fall=1.5)
            else:
                api.post_result(t.id, t.version, fell=False,
                                step_speeds=[float(v) for v in PROFILE_TARGET + cost * STEP_SHARES])
        api.add_manual_trial(sid, params[0], notes="not run yet")
        # Every preview in (the server's own proposal after the first result too), so that two reads of the page
        # see the same study.
        while waiting := [t.id for t in api.trials(sid, status="proposed").items
                          if t.preview_status not in ("done", "failed")]:
            for trial_id in waiting:  # a withdrawn proposal's replacement comes once its preview is in: look again
                api.wait_for_preview(trial_id, timeout=120)
        scored = {t.number: t for t in api.trials(sid, limit=100).items}
    return {"id": sid, "params": params, "trials": scored}


def get_report(server, sid: int, **params) -> httpx.Response:
    return httpx.get(f"{server.url}/api/v1/studies/{sid}/report", params=params, timeout=60,
                     headers={"Authorization": f"Bearer {server.token}"})


def test_the_report_sums_the_study_up(server, study):
    r = get_report(server, study["id"])
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
    page = r.text
    assert "<b>knee</b>" not in page and "report &lt;b&gt;knee&lt;/b&gt; &amp; co" in page  # the name is text
    assert "<script" not in page
    s = Sections()
    s.feed(page)
    assert list(s.text) == ["report-settings", "report-best", "report-history", "report-model", "report-trials"]

    settings = {row[0]: row[1] for row in s.rows["report-settings"]}
    assert settings["kernel"].startswith("se: squared exponential")
    assert settings["fall risk"] == "at most 10% predicted fall a proposal"
    assert settings["trial profile"] == "0.4x10, 6 s"

    trials = study["trials"]  # the server proposes too, between the manual trials
    scored = {n: t for n, t in trials.items() if t.cost is not None}
    best = min(scored.values(), key=lambda t: t.cost)
    assert best.params == pytest.approx(study["params"][3]) and best.cost == pytest.approx(0.55, abs=0.02)
    assert f"Trial #{best.number} (manual): cost {best.cost:.3f}".rstrip("0") in s.text["report-best"]
    space = get_space("raibert5d")
    table = s.rows["report-best"]
    assert table[0] == ["parameter", "value", "unit", "safe box"]
    for row, p, x in zip(table[1:], space.parameters, study["params"][3], strict=True):
        assert row[0] == p.name and row[2] == p.unit
        assert float(row[1]) == pytest.approx(x, rel=1e-3, abs=1e-3)

    dots = [m for m in s.marks if m[0] == "circle"]
    falls = [m for m in s.marks if m[0] == "path" and m[1].get("fill") == "#c0392b"]
    assert len(falls) == 1 and len(dots) == len(scored) - 1 == 5  # one mark a scored trial, the unscored have none
    assert "6 scored trials" in s.text["report-history"]

    # The model's check: the same verdict as the model endpoint's.
    model = httpx.get(f"{server.url}/api/v1/studies/{study['id']}/model", timeout=60,
                      headers={"Authorization": f"Bearer {server.token}"}).json()
    assert model["loo"]["verdict"] in s.text["report-model"]

    rows = s.rows["report-trials"]
    header, body = rows[0], rows[1:]
    assert header[:5] == ["#", "status", "origin", "outcome", "cost"]
    assert "phi_sim" in header and "preview_phi" in header
    assert [int(r[0]) for r in body] == sorted(trials)
    assert [r[3] for r in body] == [{None: "", True: "fell", False: "walked"}[trials[n].fell] for n in sorted(trials)]
    assert body[-1][1] == "proposed" and body[-1][-1] == "not run yet"
    fall = next(r for r in body if r[3] == "fell")
    assert float(fall[4]) == pytest.approx(98.5, abs=1e-3)  # a fall's cost: 100 - x_fall
    assert header[5 + 4:5 + 4 + space.dim] == [f"{p.name} ({p.unit})" if p.unit else p.name for p in space.parameters]


def test_download_names_the_file_and_an_unknown_study_is_404(server, study):
    r = get_report(server, study["id"], download="true")
    name = f"study_{study['id']}_report_b_knee_b_co_report.html"
    assert r.headers["content-disposition"] == f'attachment; filename="{name}"'
    missing = get_report(server, 999_999)
    assert missing.status_code == 404 and "study 999999" in missing.json()["error"]


def _without_stamp(page: str) -> str:
    return re.sub(r"made \d{4}-\d\d-\d\d \d\d:\d\d UTC", "made …", page)


def test_the_cli_writes_the_same_page_as_html_and_as_pdf(server, study, tmp_path):
    env = {"DOGBO_URL": server.url, "DOGBO_TOKEN": server.token}
    html_file = tmp_path / "r.html"
    done = CliRunner().invoke(app, ["study", "report", str(study["id"]), "--out", str(html_file)], env=env)
    assert done.exit_code == 0, done.output
    assert _without_stamp(html_file.read_text()) == _without_stamp(get_report(server, study["id"]).text)
    pdf = tmp_path / "r.pdf"
    done = CliRunner().invoke(app, ["study", "report", str(study["id"]), "--out", str(pdf)], env=env)
    assert done.exit_code == 0, done.output
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF-") and len(data) > 5_000
    assert f"wrote {pdf}" in done.stderr
    bad = CliRunner().invoke(app, ["study", "report", str(study["id"]), "--out", str(tmp_path / "r.docx")], env=env)
    assert bad.exit_code == 2 and "--out must end in .html or .pdf, got 'r.docx'" in bad.stderr


def test_a_50d_study_lists_its_parameters_in_one_cell(server):
    # A study without trials or grid: the page still renders, and says there is nothing yet.
    with server.client() as api:
        sid = api.create_study({"name": "vnmc empty", "space": "vnmc50", "profile": "0.4x10", "seconds": 6,
                                "kernel": "random", "trial_budget": 5}).id
        x = np.array(get_space("vnmc50").lower) * 0.5 + np.array(get_space("vnmc50").upper) * 0.5
        api.add_manual_trial(sid, [float(v) for v in x])
    s = Sections()
    s.feed(get_report(server, sid).text)
    assert "No scored trial yet." in s.text["report-best"]
    assert "No model check:" in s.text["report-model"]
    header = s.rows["report-trials"][0]
    assert header[-2].startswith("parameters (") and len(s.rows["report-trials"][1][-2].split()) == 50
