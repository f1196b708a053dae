"""Bad input gets a 4xx that says what to fix, and the database is unchanged."""

from __future__ import annotations

import sqlite3

import httpx
import pytest
from dogbo.core.errors import ErrorOut

TABLES = ("studies", "trials", "grids", "grid_chunks", "sim_jobs", "audit_log")


def snapshot(server) -> dict:
    with sqlite3.connect(f"file:{server.data_dir / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        return {t: db.execute(f"SELECT count(*), coalesce(max(id), 0) FROM {t}").fetchone() for t in TABLES} | {
            "trial_versions": db.execute("SELECT coalesce(sum(version), 0) FROM trials").fetchone()}


def post(server, path: str, json=None, content=None, **kw) -> httpx.Response:
    headers = {"Authorization": f"Bearer {server.token}"}
    if content is not None:
        headers["content-type"] = "application/json"
    return httpx.post(f"{server.url}/api/v1{path}", json=json, content=content, headers=headers, **kw)


STUDY = {"name": "bad-input probe", "space": "raibert5d"}
GRID = {"space": "raibert5d", "size": 16}


@pytest.mark.parametrize(("body", "message"), [
    ({**STUDY, "space": "hopper"}, "unknown controller space 'hopper'"),
    ({**STUDY, "profile": "0.4x"}, "'0.4x' is malformed"),
    ({**STUDY, "profile": "fast"}, "'fast' is malformed"),
    ({**STUDY, "safe_lower": [0, 0.1, 0, -1000]}, "safe_lower needs 5 values"),
    ({**STUDY, "safe_upper": [1, 0.7, 0.1, -200, 0]}, "'K_dt' = 0.0 is outside the space's bounds"),
    ({**STUDY, "safe_lower": [0.5, 0.1, 0, -1000, -200], "safe_upper": [0.4, 0.7, 0.1, -200, -50]},
     "safe box for 'k' is empty"),
    ({**STUDY, "kernel": "matern"}, "unknown kernel 'matern'"),
    ({**STUDY, "grid": {**GRID, "space": "raibert9d"}}, "differs from the study's"),
    ({**STUDY, "grid": {**GRID, "size": 0}}, "grid.size"),
    ({**STUDY, "robot": {"kind": "stand-in", "variant": {"torso_mass_scale": 9}}}, "torso_mass_scale"),
    ({**STUDY, "grid_id": 999}, "grid_id 999 does not exist"),
    ({**STUDY, "trial_budget": 0}, "trial_budget"),
    ({**STUDY, "seconds": 1e-300}, "seconds: Input should be greater than or equal to 0.001"),
    ({**STUDY, "grid": {**GRID, "seconds": 1e-300}}, "grid.seconds: Input should be greater than or equal to 0.001"),
    ({"space": "raibert5d"}, "name"),
])
def test_bad_study_is_refused_and_nothing_is_written(server, body, message):
    before = snapshot(server)
    r = post(server, "/studies", json=body)
    assert 400 <= r.status_code < 500, r.text
    assert message in r.json()["error"], r.json()
    assert snapshot(server) == before


@pytest.mark.parametrize(("params", "message"), [
    ("[0.5, 0.3, 0.0, -1000]", "takes 5 parameters"),
    ("[0.5, NaN, 0.0, -1000, -150]", "'T' must be finite"),
    ("[0.5, Infinity, 0.0, -1000, -150]", "'T' must be finite"),
    ("[1.5, 0.3, 0.0, -1000, -150]", "'k' = 1.5 is outside its bounds"),
    ('[0.5, "fast", 0.0, -1000, -150]', "params.1"),
])
def test_bad_manual_trial_is_refused(server, ready_study, params, message):
    before = snapshot(server)
    r = post(server, f"/studies/{ready_study['study_id']}/trials", content=f'{{"params": {params}}}')
    assert r.status_code == 422, r.text
    assert message in r.json()["error"]
    assert snapshot(server) == before


def test_manual_trial_outside_the_safe_box_is_refused(server):
    with server.client() as api:
        study = api.create_study({"name": "narrow box", "space": "raibert5d",
                                  "safe_lower": [0.2, 0.2, 0, -1000, -200], "safe_upper": [0.6, 0.4, 0.1, -200, -50]})
    before = snapshot(server)
    r = post(server, f"/studies/{study.id}/trials", json={"params": [0.7, 0.3, 0.0, -1000, -150]})
    assert r.status_code == 422
    assert "'k' = 0.7 is outside the study's safe box [0.2, 0.6]" in r.json()["error"]
    assert snapshot(server) == before


@pytest.mark.parametrize(("csv", "message"), [
    (b"", "robot log is empty"),
    (b"t,com_x,com_z,pitch\n0,0,1,0\n", "lacks the columns foot_z_left, foot_z_right"),
    (b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n0,0,1,0,0,0.1\n0.001,0,1,0\n", "line 3 has 4 fields"),
    (b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n0,0,1,0,0,abc\n", "'abc' is not a number"),
    (b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n0,0,1,0,0,0\n0,0,1,0,0,0\n", "time must increase"),
    (b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n0,0,1,0,0,0\n1,0,1,0,0,0\n", "200 to 2000 Hz is needed"),
    (b"\xff\xfe\x00", "not UTF-8"),
])
def test_malformed_robot_log_is_refused(server, ready_study, csv, message):
    with server.client() as api:
        t = api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
        t = api.approve(t.id, t.version)
        t = api.start(t.id, t.version)
    before = snapshot(server)
    r = httpx.post(f"{server.url}/api/v1/trials/{t.id}/result/log", data={"version": str(t.version)},
                   files={"file": ("log.csv", csv, "text/csv")}, headers={"Authorization": f"Bearer {server.token}"})
    assert r.status_code == 422, r.text
    assert message in r.json()["error"]
    assert snapshot(server) == before
    with server.client() as api:
        assert api.trial(t.id).status == "running"


def test_truncated_robot_log_is_refused(server, ready_study):
    from dogbo.trials.robot_logs import write_robot_log
    from dogbo_sim.contract import JobSpec, evaluate

    log = evaluate(JobSpec(space="raibert5d", profile="0.5", seconds=1, keep_log=True)).log
    data = write_robot_log(log)
    truncated = data[: len(data) // 2].rsplit(b",", 1)[0]  # cut mid-line
    with server.client() as api:
        t = api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
        t = api.start(t.id, api.approve(t.id, t.version).version)
    before = snapshot(server)
    r = httpx.post(f"{server.url}/api/v1/trials/{t.id}/result/log", data={"version": str(t.version)},
                   files={"file": ("log.csv", truncated, "text/csv")},
                   headers={"Authorization": f"Bearer {server.token}"})
    assert r.status_code == 422 and "truncated" in r.json()["error"]
    assert snapshot(server) == before


@pytest.mark.parametrize(("body", "message"), [
    ({"fell": True}, "a fall needs x_fall"),
    ({"fell": False}, "a walk needs step_speeds"),
    ({"fell": False, "step_speeds": [0.4, 99]}, "step_speeds[1] = 99.0 is not a plausible speed"),
])
def test_bad_result_summary_is_refused(server, ready_study, body, message):
    with server.client() as api:
        t = api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
        t = api.start(t.id, api.approve(t.id, t.version).version)
    before = snapshot(server)
    r = post(server, f"/trials/{t.id}/result", json={"version": t.version, **body})
    assert r.status_code == 422 and message in r.json()["error"], r.text
    assert snapshot(server) == before


def test_a_grid_shorter_than_one_control_tick_is_refused(server):
    """A run of less than one tick (1 ms) has no result: refused at the edge, not failed on every worker."""
    before = snapshot(server)
    r = post(server, "/grids", json={**GRID, "seconds": 1e-300})
    assert r.status_code == 422
    assert r.json()["problems"] == ["seconds: Input should be greater than or equal to 0.001"]
    assert snapshot(server) == before


def error_body(r: httpx.Response) -> ErrorOut:
    """The answer's body as the document declares every error: ``{"error": ...}``, never FastAPI's
    ``{"detail": ...}``."""
    assert r.headers["content-type"] == "application/json"
    assert "detail" not in r.json(), r.text
    return ErrorOut.model_validate(r.json())


@pytest.mark.parametrize(("content", "content_type", "message"), [
    (b'{"name": "x", "space": ', "application/json", "the body is not valid JSON: Expecting value at character 23"),
    (b"{name: x}", "application/json", "the body is not valid JSON: Expecting property name enclosed in double "
     "quotes at character 1"),
    (b"\xff\xfe", "application/json", "the body is not valid JSON"),
    (b'{"name": "x", "space": "raibert5d"}', "text/plain",
     "the body must be JSON sent with 'Content-Type: application/json' (its Content-Type: text/plain)"),
    (b"name=x&space=raibert5d", "application/x-www-form-urlencoded", "the body must be JSON sent with"),
])
def test_a_body_that_is_not_json_gets_a_400_that_says_so(server, content, content_type, message):
    before = snapshot(server)
    r = httpx.post(f"{server.url}/api/v1/studies", content=content,
                   headers={"Authorization": f"Bearer {server.token}", "content-type": content_type})
    assert r.status_code == 400, r.text
    assert message in error_body(r).error
    assert snapshot(server) == before


def test_a_malformed_upload_gets_a_400_error_body(server, ready_study):
    headers = {"Authorization": f"Bearer {server.token}"}
    url = f"{server.url}/api/v1/trials/1/result/log"
    for content_type, message in (("multipart/form-data; boundary=xyz", "Invalid multipart data"),
                                  ("multipart/form-data", "Missing boundary in multipart")):
        r = httpx.post(url, content=b"garbage", headers={**headers, "content-type": content_type})
        assert r.status_code == 400
        assert error_body(r).error == f"the request's body could not be read: {message}."


def test_unknown_routes_and_methods_get_the_error_body(server):
    headers = {"Authorization": f"Bearer {server.token}"}
    r = httpx.get(f"{server.url}/api/v1/no-such-thing", headers=headers)
    assert r.status_code == 404
    assert error_body(r).error == "there is nothing at /api/v1/no-such-thing; the API's routes are listed at /docs"
    r = httpx.put(f"{server.url}/api/v1/health", headers=headers)
    assert r.status_code == 405 and r.headers["allow"] == "GET"
    assert error_body(r).error == "PUT is not allowed on /api/v1/health; its methods are listed at /docs"
    assert error_body(httpx.delete(f"{server.url}/api/v1/studies", headers=headers)).error.startswith("DELETE is not")
    r = httpx.get(f"{server.url}/assets/no-such-file.js")
    assert r.status_code == 404 and error_body(r).error.startswith("there is nothing at /assets/no-such-file.js")

