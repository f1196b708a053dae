"""Without a token every mutating endpoint is refused; roles limit what a token may do."""

from __future__ import annotations

import re

import httpx
import pytest
from dogbo.core.config import Settings
from dogbo.service.app import create_app

MUTATING = {"POST", "PUT", "PATCH", "DELETE"}


def mutating_routes() -> list[tuple[str, str]]:
    """Every mutating operation the app declares (from its OpenAPI document; no route is hidden from it
    except the GET sign-in link)."""
    doc = create_app(Settings(data_dir="/nonexistent")).openapi()
    out = []
    for path, ops in doc["paths"].items():
        for method in ops:
            if method.upper() in MUTATING:
                out.append((method.upper(), re.sub(r"\{[^}]+\}", "1", path)))
    return sorted(out)


def test_there_are_mutating_routes_to_check():
    paths = {p for _, p in mutating_routes()}
    assert {"/api/v1/studies", "/api/v1/trials/1/approve", "/api/v1/trials/1/result/log", "/api/v1/grids",
            "/api/v1/tokens", "/api/v1/trials/1/notes"} <= paths


@pytest.mark.parametrize(("method", "path"), mutating_routes())
def test_mutating_endpoint_refuses_without_token(server, method, path):
    r = httpx.request(method, f"{server.url}{path}", json={})
    assert r.status_code == 401, (method, path, r.text)
    assert "token" in r.json()["error"]
    r = httpx.request(method, f"{server.url}{path}", json={}, headers={"Authorization": "Bearer not-a-token"})
    assert r.status_code == 401


def test_reads_need_a_token_too(server):
    assert httpx.get(f"{server.url}/api/v1/studies").status_code == 401
    assert httpx.get(f"{server.url}/api/v1/health").status_code == 200


def test_roles(server, ready_study):
    with server.client() as api:
        viewer = httpx.post(f"{server.url}/api/v1/tokens", json={"name": "analyst", "role": "viewer"},
                            headers={"Authorization": f"Bearer {server.token}"}).json()["token"]
        runner = httpx.post(f"{server.url}/api/v1/tokens", json={"name": "robot", "role": "runner"},
                            headers={"Authorization": f"Bearer {server.token}"}).json()["token"]
        t = api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
    as_viewer = {"Authorization": f"Bearer {viewer}"}
    as_runner = {"Authorization": f"Bearer {runner}"}
    assert httpx.get(f"{server.url}/api/v1/trials/{t.id}", headers=as_viewer).status_code == 200
    r = httpx.post(f"{server.url}/api/v1/trials/{t.id}/approve", json={"version": t.version}, headers=as_viewer)
    assert r.status_code == 403 and "viewer" in r.json()["error"]
    # A runner works the robot side but cannot approve: a hardware trial never runs unapproved.
    r = httpx.post(f"{server.url}/api/v1/trials/{t.id}/approve", json={"version": t.version}, headers=as_runner)
    assert r.status_code == 403
    with server.client() as api:
        t = api.approve(t.id, t.version)
    r = httpx.post(f"{server.url}/api/v1/trials/{t.id}/start", json={"version": t.version}, headers=as_runner)
    assert r.status_code == 200 and r.json()["operator"] == "robot"


def test_tokens_are_stored_hashed(server):
    import sqlite3

    with sqlite3.connect(f"file:{server.data_dir / 'dogbo.sqlite'}?mode=ro", uri=True) as db:
        hashes = [h for (h,) in db.execute("SELECT token_hash FROM api_tokens")]
    assert server.token not in hashes
    assert all(re.fullmatch(r"[0-9a-f]{64}", h) for h in hashes)


def test_login_link_is_one_time_and_gives_a_session_cookie(server):
    with httpx.Client(base_url=server.url) as browser:
        r = browser.get(f"/login?token={server.login_token}", follow_redirects=False)
        assert r.status_code == 303 and "dogbo_session" in r.cookies
        assert browser.get("/api/v1/me").json()["role"] == "operator"
    r = httpx.get(f"{server.url}/login?token={server.login_token}", follow_redirects=False)
    assert r.status_code == 401 and "already used" in r.json()["error"]
