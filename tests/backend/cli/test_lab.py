"""``dogbo study ...`` and ``dogbo trial ...`` against a real server: the client's operations, the server's own
error messages as ``error: ...`` with exit 2, ids on stdout for scripts, and no optimizer loaded."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from dogbo.cli.main import app
from dogbo.client import ApiError
from dogbo.testing import RunningServer
from typer.testing import CliRunner

runner = CliRunner()


def dogbo(server: RunningServer, *args: str, token: str | None = None):  # type: ignore[no-untyped-def]
    """Run ``dogbo ARGS`` in-process with DOGBO_URL / DOGBO_TOKEN pointing at the server."""
    env = {"DOGBO_URL": server.url, "DOGBO_TOKEN": token or server.token}
    return runner.invoke(app, list(args), env=env)


def refused(result, message: str) -> None:  # type: ignore[no-untyped-def]
    assert result.exit_code == 2, result.output
    assert result.stderr.strip().splitlines()[-1] == f"error: {message}", result.stderr
    assert "Traceback" not in result.output


@pytest.fixture(scope="module")
def cli_study(server: RunningServer, tmp_path_factory: pytest.TempPathFactory) -> int:
    spec = tmp_path_factory.mktemp("lab_cli") / "study.json"
    spec.write_text(json.dumps({
        "name": "lab cli: 5-D stand-in", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
        "grid": {"space": "raibert5d", "size": 48, "seconds": 2.0},
        "robot": {"kind": "stand-in", "perturbed_seed": 3}, "trial_budget": 50,
        # No simulator search around a walker: an earlier test's scored walker would start one, and the
        # proposals these tests ask for would wait on it (409 "searching").
        "neighbourhood": 0,
    }))
    created = dogbo(server, "study", "create", str(spec), "--wait")
    assert created.exit_code == 0, created.output
    study_id = int(created.stdout.strip())  # only the id on stdout: STUDY=$(dogbo study create ...)
    assert f"created study {study_id} 'lab cli: 5-D stand-in'" in created.stderr
    with server.client() as api:
        assert api.grid(api.study(study_id).grid_id).status == "complete"
    return study_id


@pytest.mark.slow
def test_study_commands_create_list_show_and_propose(server: RunningServer, cli_study: int):
    listed = dogbo(server, "study", "list")
    assert listed.exit_code == 0, listed.output
    row = next(line for line in listed.stdout.splitlines() if line.split()[0] == str(cli_study))
    assert "raibert5d" in row and "lab cli: 5-D stand-in" in row

    as_json = json.loads(dogbo(server, "study", "list", "--json").stdout)
    assert any(s["id"] == cli_study and s["grid_id"] is not None for s in as_json)

    proposed = dogbo(server, "study", "propose", str(cli_study), "--count", "2", "--wait")
    assert proposed.exit_code == 0, proposed.output
    ids = [int(line) for line in proposed.stdout.split()]
    assert len(ids) == 2
    with server.client() as api:
        trials = [api.trial(i) for i in ids]
    assert all(t.study_id == cli_study and t.status == "proposed" and t.preview_status in ("done", "failed")
               for t in trials)

    shown = dogbo(server, "study", "show", str(cli_study))
    assert shown.exit_code == 0, shown.output
    assert shown.stdout.startswith(f"study {cli_study} 'lab cli: 5-D stand-in': active")
    assert "safe box: k [0, 1], T [0.1, 0.7]" in shown.stdout
    for t in trials:
        assert f"trial {t.id} (#{t.number} of study {cli_study}" in shown.stdout
        # Each phi under its own window's name (trials.phis): the grid's phi_sim, the preview's whole-trial phi.
        line = next(x for x in shown.stdout.splitlines() if f"trial {t.id} (" in x)
        assert f"phi_sim {t.proposal['phi_sim']:.2f}" in line
        if t.preview_status == "done":
            assert f"preview_phi {t.preview['phi']:.2f}" in line
    data = json.loads(dogbo(server, "study", "show", str(cli_study), "--json").stdout)
    assert data["study"]["id"] == cli_study and {t["id"] for t in data["trials"]} >= set(ids)


@pytest.mark.slow
def test_a_trial_approved_started_and_scored_by_summary_then_exported(server: RunningServer, cli_study: int,
                                                                      tmp_path: Path):
    (trial_id,) = (int(i) for i in dogbo(server, "study", "propose", str(cli_study)).stdout.split())

    approved = dogbo(server, "trial", "approve", str(trial_id))
    assert approved.exit_code == 0, approved.output
    assert f"trial {trial_id} " in approved.stdout and ": approved, version 2" in approved.stdout
    # A second approve gets the server's own refusal, word for word.
    with server.client() as api, pytest.raises(ApiError) as direct:
        api.approve(trial_id, api.trial(trial_id).version)
    refused(dogbo(server, "trial", "approve", str(trial_id)), direct.value.message)
    assert "approve is allowed from proposed" in direct.value.message

    refused(dogbo(server, "trial", "start", str(trial_id), "--expect-version", "1"),
            _message_of(server, "start", trial_id, 1))
    started = dogbo(server, "trial", "start", str(trial_id), "--json")
    assert started.exit_code == 0 and json.loads(started.stdout)["status"] == "running"

    scored = dogbo(server, "trial", "result", str(trial_id), "--walked", "--step-speeds", ",".join(["0.4"] * 12),
                   "--notes", "from the CLI", "--json")
    assert scored.exit_code == 0, scored.output
    trial = json.loads(scored.stdout)
    assert trial["status"] == "completed" and trial["fell"] is False and trial["cost"] is not None
    assert trial["result_source"] == "summary"

    shown = dogbo(server, "trial", "show", str(trial_id))
    assert f"robot walked, cost {trial['cost']:.3f}" in shown.stdout

    out = tmp_path / "trials.csv"
    exported = dogbo(server, "study", "export", str(cli_study), "--format", "csv", "--out", str(out))
    assert exported.exit_code == 0 and f"wrote {out}" in exported.stderr
    rows = {int(r["number"]): r for r in csv.DictReader(io.StringIO(out.read_text()))}
    with server.client() as api:
        number = api.trial(trial_id).number
        # The same export as the client's (the header; the rows can grow: a scored trial proposes the next).
        assert out.read_text().splitlines()[0] == api.export(cli_study, "csv").decode().splitlines()[0]
    assert rows[number]["status"] == "completed" and float(rows[number]["cost"]) == pytest.approx(trial["cost"])
    as_json = json.loads(dogbo(server, "study", "export", str(cli_study), "--format", "json").stdout)
    assert trial_id in {t["id"] for t in as_json}


def _message_of(server: RunningServer, action: str, trial_id: int, version: int) -> str:
    with server.client() as api, pytest.raises(ApiError) as exc:
        getattr(api, action)(trial_id, version)
    return exc.value.message


@pytest.mark.slow
def test_a_trial_scored_from_a_robot_log_file(server: RunningServer, cli_study: int, tmp_path: Path):
    from dogbo.trials.robot_logs import write_robot_log
    from dogbo_sim.contract import JobSpec, evaluate

    (trial_id,) = (int(i) for i in dogbo(server, "study", "propose", str(cli_study)).stdout.split())
    assert dogbo(server, "trial", "approve", str(trial_id)).exit_code == 0
    started = json.loads(dogbo(server, "trial", "start", str(trial_id), "--json").stdout)
    run = evaluate(JobSpec(space="raibert5d", params=started["params"], profile="0.4x10", seconds=6, keep_log=True,
                           trajectory_hz=50.0))
    log = tmp_path / "run.csv"
    log.write_bytes(write_robot_log(run.log))
    replay = tmp_path / "replay.json"
    replay.write_text(run.trajectory.model_dump_json())

    refused(dogbo(server, "trial", "result", str(trial_id), "--log", str(log), "--x-fall", "1"),
            "give either --log FILE or a summary (--fell --x-fall M, or --walked --step-speeds ...), not both")
    scored = dogbo(server, "trial", "result", str(trial_id), "--log", str(log), "--replay", str(replay), "--json")
    assert scored.exit_code == 0, scored.output
    trial = json.loads(scored.stdout)
    assert trial["status"] == "completed" and trial["result_source"] == "log" and trial["has_replay"] is True
    assert trial["fell"] == run.record.fell and trial["phi_hw"] is not None


def test_refusals_print_what_to_fix(server: RunningServer, tmp_path: Path):
    refused(dogbo(server, "study", "show", "999999"), "study 999999 does not exist")
    refused(dogbo(server, "trial", "approve", "999999"), "trial 999999 does not exist")
    refused(dogbo(server, "study", "list", token="not-a-token"),
            _server_message(server, "GET", "/studies", token="not-a-token"))

    bad_space = tmp_path / "bad.json"
    bad_space.write_text(json.dumps({"name": "x", "space": "hopper", "grid": {"space": "hopper", "size": 8}}))
    with server.client() as api, pytest.raises(ApiError) as direct:
        api.create_study(json.loads(bad_space.read_text()))
    refused(dogbo(server, "study", "create", str(bad_space)), direct.value.message)
    assert "hopper" in direct.value.message

    not_json = tmp_path / "spec.json"
    not_json.write_text("{name: 1")
    result = dogbo(server, "study", "create", str(not_json))
    assert result.exit_code == 2 and f"error: the study spec {not_json} is not JSON" in result.stderr
    result = dogbo(server, "study", "create", str(tmp_path / "missing.json"))
    assert result.exit_code == 2 and "cannot read the study spec" in result.stderr and "No such file" in result.stderr
    (tmp_path / "list.json").write_text("[1, 2]")
    refused(dogbo(server, "study", "create", str(tmp_path / "list.json")),
            f"the study spec {tmp_path / 'list.json'} must be a JSON object (name, space, grid, ...), got list")

    refused(dogbo(server, "trial", "result", "1"),
            "say how the trial went: --log FILE, --fell --x-fall M, or --walked --step-speeds v1,v2,...")
    refused(dogbo(server, "trial", "result", "1", "--walked", "--step-speeds", "0.4,fast"),
            "--step-speeds must be comma-separated numbers (m/s, one per step), got '0.4,fast'")
    refused(dogbo(server, "study", "export", "1", "--format", "xml"), "--format must be csv or json, got 'xml'")

    no_token = runner.invoke(app, ["study", "list", "--url", server.url], env={"DOGBO_TOKEN": ""})
    refused(no_token, "a token is required: --token or DOGBO_TOKEN (create one with 'dogbo token --role operator')")
    nobody = runner.invoke(app, ["study", "list", "--url", "http://127.0.0.1:1", "--token", "x"])
    assert nobody.exit_code == 2 and "error: cannot reach the server at http://127.0.0.1:1" in nobody.stderr
    assert "--url or DOGBO_URL" in nobody.stderr
    not_http = runner.invoke(app, ["study", "list", "--url", "ftp://robot", "--token", "x"])
    assert not_http.exit_code == 2 and "error: --url 'ftp://robot' is not a server address" in not_http.stderr


def _server_message(server: RunningServer, method: str, path: str, token: str) -> str:
    import httpx

    response = httpx.request(method, f"{server.url}/api/v1{path}", headers={"Authorization": f"Bearer {token}"})
    assert response.status_code >= 400
    return response.json()["error"]


def test_the_lab_commands_load_no_optimizer_and_print_the_version(server: RunningServer):
    """A robot-side script's commands stay light: run in a fresh process, ``study list`` loads no torch."""
    code = ("import sys\nfrom typer.testing import CliRunner\nfrom dogbo.cli.main import app\n"
            f"r = CliRunner().invoke(app, ['study', 'list', '--url', {server.url!r}, '--token', {server.token!r}])\n"
            "assert r.exit_code == 0, r.output\n"
            "print(sorted(m for m in ('torch', 'botorch', 'gpytorch', 'cma') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"

    from importlib.metadata import version

    printed = subprocess.run([sys.executable, "-m", "dogbo.cli", "--version"], capture_output=True, text=True,
                             timeout=60)
    assert printed.returncode == 0 and printed.stdout.strip() == f"dogbo {version('dogbo')}"


def test_the_fall_risk_is_shown_and_set_from_the_cli(server: RunningServer, cli_study: int):
    shown = dogbo(server, "study", "show", str(cli_study))
    assert "fall risk a proposal may carry: at most 10% (proposals at least 90% likely to walk)" in shown.stdout
    changed = dogbo(server, "study", "fall-risk", str(cli_study), "0.25")
    assert changed.exit_code == 0, changed.output
    assert changed.stdout.strip() == (f"study {cli_study}: fall risk a proposal may carry: at most 25% (proposals "
                                      "at least 75% likely to walk)")
    refused(dogbo(server, "study", "fall-risk", str(cli_study), "0"),
            "fall_risk: Input should be greater than 0")
    off = dogbo(server, "study", "fall-risk", str(cli_study), "1")
    assert off.stdout.strip() == f"study {cli_study}: fall risk a proposal may carry: no limit"
    proposed = dogbo(server, "study", "propose", str(cli_study))
    assert "P(walk) " in proposed.stderr and "OVER" not in proposed.stderr
    dogbo(server, "study", "fall-risk", str(cli_study), "0.1")
