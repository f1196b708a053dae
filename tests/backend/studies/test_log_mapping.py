"""A study's log mapping through the API and ``dogbo study log-mapping``: shown, tried on a sample log, saved
only when the sample reads, and then used to score the robot's own logs."""

from __future__ import annotations

import json
import math

import httpx
import pytest
from dogbo.cli.main import app
from dogbo.client import ApiError
from dogbo.trials.log_formats import write_log
from dogbo.trials.log_formats.mapping import DEFAULT_MAPPING, LogMapping
from dogbo_sim.contract import JobSpec, evaluate
from typer.testing import CliRunner

from tests.backend.trials.log_formats.log_samples import (
    STATE_MAPPING,
    mat_without,
    running_trial,
    snapshot,
    state_bag,
)


@pytest.fixture(scope="module")
def run():
    return evaluate(JobSpec(space="raibert5d", profile="0.4x10", seconds=6, keep_log=True))


@pytest.fixture(scope="module")
def study(server, ready_study) -> int:
    with server.client() as api:
        return api.create_study({"name": "log mapping", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
                                 "grid_id": ready_study["grid_id"], "trial_budget": 200, "neighbourhood": 0}).id


def test_mapping_saved_against_a_sample_then_scores_the_robots_bags(server, study, run):
    with server.client() as api:
        shown = api.log_mapping(study)
        assert shown.default is True and shown.mapping == DEFAULT_MAPPING
        version = api.study(study).version
        # A degrees bag where radians are mapped: refused with the report, nothing saved.
        with pytest.raises(ApiError) as exc:
            api.set_log_mapping(study, STATE_MAPPING, version, sample=state_bag(run, "mcap", math.degrees(1)))
        assert exc.value.status == 422
        assert "the sample log does not fit this mapping, nothing was saved: robot log at " in exc.value.message
        assert "column pitch" in exc.value.message and "is it logged in degrees?" in exc.value.message
        report = exc.value.body["check"]
        assert report["ok"] is False and {f["column"] for f in report["found"]} == set(STATE_MAPPING)
        assert api.study(study).version == version and api.log_mapping(study).default is True
        # The right sample: saved, with what it found.
        saved = api.set_log_mapping(study, STATE_MAPPING, version, sample=state_bag(run, "sqlite3"))
        assert saved.default is False and saved.version == version + 1 and saved.check.ok
        assert saved.check.format == "sqlite3" and saved.check.samples == len(run.log.t)
        pitch = next(f for f in saved.check.found if f.column == "pitch")
        assert pitch.source == "/atrias/state data[2]" and pitch.max == pytest.approx(max(run.log.pitch))
        assert api.log_mapping(study).mapping == LogMapping.model_validate(STATE_MAPPING)
        audit = api.audit("study", study)
        assert any(a["action"] == "log_mapping" for a in audit)
        # The study's bags are read through it now, the default layout no longer.
        t = running_trial(server, study)
        before = snapshot(server)
        r = httpx.post(f"{server.url}/api/v1/trials/{t.id}/result/log", data={"version": str(t.version)},
                       files={"file": ("run.mcap", write_log(run.log, "mcap"))},
                       headers={"Authorization": f"Bearer {server.token}"}, timeout=60)
        assert r.status_code == 422 and "the bag has no topic /atrias/state (mapped for com_x)" in r.json()["error"]
        assert snapshot(server) == before
        done = api.post_log(t.id, t.version, state_bag(run, "mcap"))
        csv_trial = running_trial(server, study)
        no_contacts = run.log.model_copy(update={"contact": None})  # as the state bag: touch-downs from the feet
        csv_done = api.post_log(csv_trial.id, csv_trial.version, write_log(no_contacts, "csv"))  # CSV: as ever
        assert done.phi_hw == pytest.approx(csv_done.phi_hw, abs=0.05) and done.cost == pytest.approx(
            csv_done.cost, abs=1e-3)
        # Back to the default.
        reset = api.set_log_mapping(study, None, api.study(study).version)
        assert reset.default is True and reset.mapping == DEFAULT_MAPPING


def test_check_reports_what_is_found_and_missing_and_changes_nothing(server, study, run):
    with server.client() as api:
        version = api.study(study).version
        report = api.check_log_mapping(study, mat_without(run, "mat5", "pitch"),
                                       mapping=DEFAULT_MAPPING.model_dump(mode="json"))
        assert report.format == "mat5" and report.ok is False
        assert {f.column for f in report.found} == {"t", "com_x", "com_z", "foot_z_left", "foot_z_right"}
        assert [m.column for m in report.missing] == ["pitch", "contact_left", "contact_right"]
        assert "the .mat file has no variable atrias.pitch (mapped for pitch)" in report.missing[0].problem
        assert report.error == report.missing[0].problem
        good = api.check_log_mapping(study, write_log(run.log, "mat73"))
        assert good.ok and good.samples == len(run.log.t) and good.seconds == pytest.approx(run.log.t[-1])
        assert api.study(study).version == version


def test_a_mapping_that_is_not_one_is_refused(server, study):
    with server.client() as api:
        version = api.study(study).version
        bad = {**STATE_MAPPING, "com_x": {**STATE_MAPPING["com_x"], "unit": "deg"}}
        with pytest.raises(ApiError) as exc:
            api.set_log_mapping(study, bad, version)
        assert exc.value.status == 422 and "com_x is a length: its unit is one of m, cm, mm, not deg" in str(exc.value)
        lacking = {k: v for k, v in STATE_MAPPING.items() if k != "pitch"}
        with pytest.raises(ApiError, match="pitch: Field required"):
            api.set_log_mapping(study, lacking, version)
        assert api.study(study).version == version


def test_the_cli_shows_checks_and_sets_it(server, study, run, tmp_path):
    runner = CliRunner()
    env = {"DOGBO_URL": server.url, "DOGBO_TOKEN": server.token}
    shown = runner.invoke(app, ["study", "log-mapping", str(study)], env=env)
    assert shown.exit_code == 0 and "default mapping" in shown.stdout and "/atrias/odom" in shown.stdout
    sample = tmp_path / "run.mcap"
    sample.write_bytes(write_log(run.log, "mcap"))
    checked = runner.invoke(app, ["study", "log-mapping", str(study), "--sample", str(sample)], env=env)
    assert checked.exit_code == 0, checked.output
    assert "format mcap: the scorer takes it" in checked.stdout
    assert "found   pitch          /atrias/odom pose.pose.orientation" in checked.stdout
    spec = tmp_path / "mapping.json"
    spec.write_text(json.dumps(STATE_MAPPING))
    refused = runner.invoke(app, ["study", "log-mapping", str(study), "--set", str(spec), "--sample", str(sample)],
                            env=env)
    assert refused.exit_code == 2 and "error: the sample log does not fit this mapping" in refused.stderr
    state = tmp_path / "state.db3"
    state.write_bytes(state_bag(run, "sqlite3"))
    saved = runner.invoke(app, ["study", "log-mapping", str(study), "--set", str(spec), "--sample", str(state)],
                          env=env)
    assert saved.exit_code == 0, saved.output
    assert f"study {study}: saved the new log mapping" in saved.stdout and "format sqlite3" in saved.stdout
    reset = runner.invoke(app, ["study", "log-mapping", str(study), "--default"], env=env)
    assert reset.exit_code == 0 and "saved the default log mapping" in reset.stdout
