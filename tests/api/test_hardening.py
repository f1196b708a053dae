"""What an attacker or a careless lab script tried (issue 10): no input gets a 500 or a fake best score,
no upload stalls the other writers, tokens that only do their job, and cookie writes from the server's own
pages only."""

from __future__ import annotations

import socket
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
from dogbo.core.bounds import MAX_INT
from dogbo.testing import start_server
from dogbo.trials.robot_logs import write_robot_log
from dogbo_sim.contract import JobSpec, evaluate

BIG = 2**63  # one above SQLite's largest integer (far above the API's MAX_INT, 2**53 - 1)
STUDY = {"name": "hardening probe", "space": "raibert5d"}
SAFE = [0.5, 0.3, 0.0, -1000, -150]


def bearer(server) -> dict:
    return {"Authorization": f"Bearer {server.token}"}


def running_trial(server, ready_study):
    with server.client() as api:
        t = api.add_manual_trial(ready_study["study_id"], SAFE)
        return api.start(t.id, api.approve(t.id, t.version).version)


def upload(server, trial, csv: bytes, **form: str) -> httpx.Response:
    return httpx.post(f"{server.url}/api/v1/trials/{trial.id}/result/log",
                      data={"version": str(trial.version), **form}, files={"file": ("log.csv", csv, "text/csv")},
                      headers=bearer(server), timeout=60)


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


@pytest.fixture(scope="module")
def run():
    """A 6 s simulated run: the study of ``ready_study`` runs 6 s trials."""
    return evaluate(JobSpec(space="raibert5d", profile="0.4x10", seconds=6, keep_log=True))


# ------------------------------------------------------------------------------------------- 64-bit ints

@pytest.mark.parametrize(("method", "path", "body"), [
    ("GET", f"/studies/{BIG}", None),
    ("GET", f"/trials/{BIG}", None),
    ("GET", "/studies/1/trials?offset=" + str(2**64), None),
    ("POST", "/studies", {**STUDY, "seed": 2**64}),
    ("POST", "/studies", {**STUDY, "grid_id": BIG}),
    ("PATCH", "/trials/1/notes", {"notes": "x", "notes_version": BIG}),
    ("POST", "/trials/1/approve", {"version": BIG}),
    ("POST", "/studies/1/status", {"status": "paused", "version": BIG}),
    ("GET", f"/grids/{BIG}", None),
    ("GET", f"/audit?entity=trial&entity_id={BIG}", None),
    ("DELETE", f"/tokens/{BIG}", None),
])
def test_integers_beyond_64_bits_get_422(server, method, path, body):
    r = httpx.request(method, f"{server.url}/api/v1{path}", json=body, headers=bearer(server))
    assert r.status_code == 422, r.text
    assert "less than or equal to 9007199254740991" in r.json()["error"]


def test_non_finite_numbers_are_refused(server):
    for value in ("Infinity", "NaN", "-Infinity"):
        body = '{"name": "inf probe", "space": "raibert5d", "hyper_threshold": ' + value + "}"
        r = httpx.post(f"{server.url}/api/v1/studies", content=body,
                       headers={**bearer(server), "content-type": "application/json"})
        assert r.status_code == 422, r.text
        assert "hyper_threshold" in r.json()["error"] and "finite" in r.json()["error"]


# ------------------------------------------------------------------------------------ fake best results

HEADER = b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n"


def test_a_two_sample_log_is_no_best_score(server, ready_study):
    t = running_trial(server, ready_study)
    r = upload(server, t, HEADER + b"0,0,0.9,0,0,0\n0.001,0,0.9,0,0,0\n")
    assert r.status_code == 422
    assert "covers 0.001 s; a run's log covers at least 0.5 s" in r.json()["error"]



def cut(log, n: int):
    """The first ``n`` samples of a run log."""
    return log.model_copy(update={"t": log.t[:n], "com_x": log.com_x[:n], "com_z": log.com_z[:n],
                                  "pitch": log.pitch[:n], "foot_z": tuple(f[:n] for f in log.foot_z),
                                  "contact": tuple(c[:n] for c in log.contact) if log.contact else None})


def test_a_walk_cut_short_is_no_best_score(server, ready_study, run):
    t = running_trial(server, ready_study)
    r = upload(server, t, write_robot_log(cut(run.log, 3000)))  # 3 s of the 6 s trial, walking
    assert r.status_code == 422
    assert "covers 3 s of this trial's 6 s and shows no fall" in r.json()["error"], r.text
    with server.client() as api:
        assert api.trial(t.id).status == "running" and api.trial(t.id).cost is None


def test_values_outside_physical_ranges_are_refused(server, ready_study):
    t = running_trial(server, ready_study)
    r = upload(server, t, HEADER + b"0,0,1e308,0,0,0\n0.001,0,0.9,0,0,0\n")
    assert r.status_code == 422
    assert "line 2, column com_z: 1e+308 is outside its physical range -1 to 5" in r.json()["error"]


def test_a_log_much_longer_than_its_trial_is_refused(server, ready_study):
    t = running_trial(server, ready_study)
    rows = b"".join(b"%.3f,0,0.9,0,0,0\n" % (i / 500) for i in range(500 * 70))  # 70 s at 500 Hz
    r = upload(server, t, HEADER + rows)
    assert r.status_code == 422 and "covers more than 66 s" in r.json()["error"]


def test_a_fall_may_end_early(server, ready_study, run):
    t = running_trial(server, ready_study)
    r = upload(server, t, write_robot_log(cut(run.log, 3000)), fell="true")
    assert r.status_code == 200, r.text
    assert r.json()["fell"] is True and r.json()["cost"] > 90


# ------------------------------------------------------------------------------------------ body limits

def raw_request(server, head: str) -> str:
    """Send only the request line and headers; return the status line of the answer."""
    with socket.create_connection(("127.0.0.1", server.port), timeout=10) as s:
        s.sendall(head.encode())
        return s.recv(4096).decode().splitlines()[0]


def test_an_oversized_upload_is_refused_before_it_is_read(server, ready_study):
    t = running_trial(server, ready_study)
    pid = server.proc.pid
    before = rss_mb(pid)
    status = raw_request(server, f"POST /api/v1/trials/{t.id}/result/log HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                                 f"Authorization: Bearer {server.token}\r\n"
                                 "Content-Type: multipart/form-data; boundary=x\r\n"
                                 f"Content-Length: {200 * 1024 * 1024}\r\n\r\n")
    assert " 413 " in status
    assert rss_mb(pid) - before < 20


def test_a_huge_json_body_is_refused_by_its_length_and_while_it_streams(server):
    r = httpx.post(f"{server.url}/api/v1/studies", content=b"{" + b" " * (2 * 1024 * 1024) + b"}",
                   headers={**bearer(server), "content-type": "application/json"})
    assert r.status_code == 413 and "at most 1048576 bytes" in r.json()["error"]

    def chunks():  # no Content-Length: counted as it arrives
        for _ in range(64):
            yield b" " * 65536

    r = httpx.post(f"{server.url}/api/v1/studies", content=chunks(),
                   headers={**bearer(server), "content-type": "application/json"})
    assert r.status_code == 413 and "sent more" in r.json()["error"]


# ------------------------------------------------------------- an upload does not stall the other writers

def test_a_20_mb_log_does_not_stall_note_edits_or_grow_the_server(server, ready_study, run):
    t = running_trial(server, ready_study)
    rows = write_robot_log(run.log).splitlines()
    pad = rows[0].count(b",") + 1
    extra = (20 * 1024 * 1024) // len(rows) // 12  # ignored columns, about 12 bytes each
    header = rows[0] + b"," + b",".join(b"motor_%d" % i for i in range(extra))
    filler = b"," + b",".join([b"0.000000000"] * extra)
    log = b"\n".join([header, *(r + filler for r in rows[1:])]) + b"\n"
    assert len(log) > 20 * 1024 * 1024 and pad == 8
    with server.client() as api:
        note = api.add_manual_trial(ready_study["study_id"], SAFE, notes="start")
    waits: list[float] = []
    done = threading.Event()

    def edit_notes() -> None:
        version = note.notes_version
        with server.client() as api:
            while not done.is_set():
                t0 = time.perf_counter()
                version = api.update_notes(note.id, f"edit {len(waits)}", version).notes_version
                waits.append(time.perf_counter() - t0)

    before = rss_mb(server.proc.pid)
    editor = threading.Thread(target=edit_notes)
    editor.start()
    try:
        r = upload(server, t, log)
    finally:
        done.set()
        editor.join()
    assert r.status_code == 200, r.text
    assert len(waits) >= 5 and max(waits) < 0.5, waits
    assert rss_mb(server.proc.pid) - before < 100


# --------------------------------------------------------------------------------------------------- tokens

def login_link(server, role: str = "operator") -> str:
    r = httpx.post(f"{server.url}/api/v1/login-links", json={"name": "probe tablet", "role": role},
                   headers=bearer(server))
    assert r.status_code == 201
    return r.json()["path"].split("token=")[1]


@contextmanager
def signed_in(server) -> Iterator[httpx.Client]:
    """A browser with a session cookie."""
    with httpx.Client(base_url=server.url) as browser:
        assert browser.get(f"/login?token={login_link(server)}", follow_redirects=False).status_code == 303
        yield browser


def db_exec(server, sql: str, *args: object) -> None:
    with sqlite3.connect(server.data_dir / "dogbo.sqlite", timeout=10) as db:
        db.execute(sql, args)


def test_a_sign_in_link_is_no_bearer_token(server):
    link = login_link(server)
    r = httpx.get(f"{server.url}/api/v1/me", headers={"Authorization": f"Bearer {link}"})
    assert r.status_code == 401
    # ... and it still signs in once
    assert httpx.get(f"{server.url}/login?token={link}", follow_redirects=False).status_code == 303


def test_sign_in_links_and_idle_sessions_expire(server):
    link = login_link(server)
    db_exec(server, "UPDATE api_tokens SET expires_at = datetime('now', '-1 minute') WHERE kind = 'login' "
                    "AND revoked = 0")
    r = httpx.get(f"{server.url}/login?token={link}", follow_redirects=False)
    assert r.status_code == 401 and "expired" in r.json()["error"]
    with signed_in(server) as browser:
        assert browser.get("/api/v1/me").status_code == 200
        db_exec(server, "UPDATE api_tokens SET last_used_at = datetime('now', '-13 hours') WHERE kind = 'session'")
        r = browser.get("/api/v1/me")
        assert r.status_code == 401 and "expire" in r.json()["error"]


def test_tokens_are_listed_and_revoked(server):
    r = httpx.post(f"{server.url}/api/v1/tokens", json={"name": "lab script", "role": "viewer"},
                   headers=bearer(server))
    script = {"Authorization": f"Bearer {r.json()['token']}"}
    assert httpx.get(f"{server.url}/api/v1/me", headers=script).status_code == 200
    listed = httpx.get(f"{server.url}/api/v1/tokens", headers=bearer(server)).json()
    row = next(t for t in listed if t["name"] == "lab script")
    assert row["live"] and row["kind"] == "api" and "token" not in row and "token_hash" not in row
    r = httpx.delete(f"{server.url}/api/v1/tokens/{row['id']}", headers=bearer(server))
    assert r.status_code == 200 and r.json()["revoked"] and not r.json()["live"]
    assert httpx.get(f"{server.url}/api/v1/me", headers=script).status_code == 401
    assert httpx.delete(f"{server.url}/api/v1/tokens/{MAX_INT}", headers=bearer(server)).status_code == 404


def test_sign_out_ends_the_session(server):
    with signed_in(server) as browser:
        r = browser.post("/api/v1/logout", headers={"Origin": server.url})
        assert r.status_code == 204
        assert browser.get("/api/v1/me", cookies={"dogbo_session": ""}).status_code == 401


def test_each_start_replaces_the_printed_operator_token(tmp_path):
    data = tmp_path / "data"
    first = start_server(data, workers=1)
    first.stop()
    second = start_server(data, workers=1)
    try:
        assert first.token != second.token
        me = f"{second.url}/api/v1/me"
        assert httpx.get(me, headers={"Authorization": f"Bearer {first.token}"}).status_code == 401
        assert httpx.get(me, headers={"Authorization": f"Bearer {second.token}"}).status_code == 200
    finally:
        second.stop()


# ------------------------------------------------------------------------------------------------ CSRF

def test_cookie_writes_must_come_from_the_servers_own_page(server, ready_study):
    with server.client() as api:
        t = api.add_manual_trial(ready_study["study_id"], SAFE, notes="csrf")
    with signed_in(server) as browser:
        def edit(headers: dict) -> httpx.Response:
            return browser.patch(f"/api/v1/trials/{t.id}/notes", json={"notes": "x", "notes_version":
                                 browser.get(f"/api/v1/trials/{t.id}").json()["notes_version"]}, headers=headers)

        foreign = edit({"Origin": "http://127.0.0.1:1"})
        assert foreign.status_code == 403 and "own page" in foreign.json()["error"]
        assert edit({}).status_code == 403  # neither Origin nor Referer
        assert edit({"Referer": "http://evil.example/page"}).status_code == 403
        assert edit({"Origin": server.url.replace("http://", "https://", 1)}).status_code == 403  # the scheme too
        assert edit({"Origin": server.url}).status_code == 200
        assert edit({"Referer": f"{server.url}/#/studies/1"}).status_code == 200
