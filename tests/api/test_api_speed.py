"""The read API's fast paths: the revision poll is index seeks (never a scan of the audit log), and the
trial list and the revision give byte for byte what the ORM and pydantic implementation gave."""

from __future__ import annotations

import sqlite3

import httpx
import pytest
from dogbo.audit.models import AuditEntry
from dogbo.core.db import Database, upgrade
from dogbo.grids.models import Grid, GridChunk
from dogbo.studies.models import Study
from dogbo.studies.service import _REVISION
from dogbo.testing import RunningServer
from dogbo.trials import lifecycle
from dogbo.trials.models import Trial
from dogbo.trials.queries import trial_out
from dogbo.trials.schemas import TrialPage
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy import func, or_, select
from sqlalchemy.orm import Session

# --- the implementations before the fast paths, verbatim: the reference ---------------------------------


def reference_revision(session: Session, study: Study) -> str:
    trial_ids = select(Trial.id).where(Trial.study_id == study.id)
    last_change = session.scalar(select(func.max(AuditEntry.id)).where(or_(
        (AuditEntry.entity == "study") & (AuditEntry.entity_id == study.id),
        (AuditEntry.entity == "trial") & AuditEntry.entity_id.in_(trial_ids)))) or 0
    previews = session.scalar(select(func.count()).where(Trial.study_id == study.id,
                                                         Trial.preview_status.in_(("done", "failed")))) or 0
    chunks, grid_status = 0, ""
    if study.grid_id is not None:
        chunks = session.scalar(select(func.count()).where(
            GridChunk.grid_id == study.grid_id, GridChunk.status.in_(("done", "failed")))) or 0
        grid_status = session.scalar(select(Grid.status).where(Grid.id == study.grid_id))
    return f"{last_change}.{previews}.{chunks}.{grid_status}.{study.version}"


def reference_list(session: Session, study_id: int, status: str | None, limit: int, offset: int,
                   order: str) -> tuple[int, list[Trial]]:
    q = select(Trial).where(Trial.study_id == study_id)
    if status:
        wanted = [s.strip() for s in status.split(",") if s.strip()]
        q = q.where(Trial.status.in_(wanted))
    total = session.scalar(select(func.count()).select_from(q.subquery()))
    column = {"number": Trial.number, "cost": Trial.cost, "created": Trial.created_at}.get(order.lstrip("-"))
    # trials without the value last, either way (an unscored trial is not the cheapest)
    q = q.order_by(column.is_(None), column.desc() if order.startswith("-") else column.asc(), Trial.number)
    return total, list(session.scalars(q.limit(limit).offset(offset)))


def reference_app(db: Database) -> FastAPI:
    """The old endpoints (a ``TrialPage`` return type: FastAPI validates and serializes it) on the same file."""
    app = FastAPI()

    @app.get("/studies/{study_id}/trials")
    def trials(study_id: int, status: str | None = None, order: str = "number", limit: int = 100,
               offset: int = 0) -> TrialPage:
        with db.session(write=False) as s:
            total, rows = reference_list(s, study_id, status, limit, offset, order)
            return TrialPage(total=total, items=[trial_out(s, t) for t in rows])

    @app.get("/studies/{study_id}/revision")
    def revision(study_id: int) -> dict:
        with db.session(write=False) as s:
            return {"revision": reference_revision(s, s.get(Study, study_id))}

    return app


# --- the study: trials in every state ---------------------------------------------------------------------

PARAMS = [0.15, 0.3, 0.0, -1000, -150]  # integers: list[float] fields turn them into floats


@pytest.fixture(scope="module")
def varied(server: RunningServer, ready_study: dict) -> dict:
    """A study on the shared grid with trials proposed, approved, running, completed (a walk and a fall),
    rejected, aborted, failed; notes, previews finished; and one grid proposal."""
    h = {"Authorization": f"Bearer {server.token}"}
    with httpx.Client(base_url=f"{server.url}/api/v1", headers=h, timeout=120) as c:
        spec = {"name": "api speed: varied", "space": "raibert5d", "profile": "0.4x10", "seconds": 2,
                "grid_id": ready_study["grid_id"], "trial_budget": 50, "neighbourhood": 0}
        sid = c.post("/studies", json=spec).json()["id"]

        def act(t: dict, action: str, **body: object) -> dict:
            r = c.post(f"/trials/{t['id']}/{action}", json={"version": t["version"], **body})
            assert r.status_code == 200, r.text
            return r.json()

        trials = [c.post(f"/studies/{sid}/trials", json={"params": PARAMS, "notes": "é ünïcode ✓" * (i % 2)}).json()
                  for i in range(9)]
        act(trials[1], "approve")
        act(act(trials[2], "approve"), "start")
        act(act(act(trials[3], "approve"), "start"), "result", fell=False, step_speeds=[0.4, 0.35, 0.41, 1e-7])
        act(act(act(trials[4], "approve"), "start"), "result", fell=True, x_fall=1.25)
        act(trials[5], "reject", reason="too stiff")
        act(act(trials[6], "approve"), "abort", reason="wobbly", outcome="fall", x_fall=0.5)
        act(act(act(trials[7], "approve"), "start"), "fail", reason="no log")
        r = c.patch(f"/trials/{trials[8]['id']}/notes", json={"notes": "edited\nline two", "notes_version": 1})
        assert r.status_code == 200, r.text
        c.post(f"/studies/{sid}/proposals", json={"count": 1}).raise_for_status()
        for t in c.get(f"/studies/{sid}/trials").json()["items"]:
            server.client().wait_for_preview(t["id"])
        items = c.get(f"/studies/{sid}/trials").json()["items"]
    assert {t["status"] for t in items} == set(lifecycle.STATUSES)
    assert all(t["preview_status"] == "done" for t in items)
    return {"study_id": sid, "headers": h}


def test_trial_list_is_byte_identical_to_the_orm_implementation(server: RunningServer, varied: dict) -> None:
    sid = varied["study_id"]
    db = Database(f"sqlite:///{server.data_dir / 'dogbo.sqlite'}")
    try:
        old = TestClient(reference_app(db))
        queries = [{}, {"limit": 3, "offset": 2}, {"order": "-number"}, {"order": "cost"}, {"order": "-created"},
                   {"status": "completed,aborted"}, {"status": "proposed", "limit": 1}, {"offset": 100}]
        for q in queries:
            new = httpx.get(f"{server.url}/api/v1/studies/{sid}/trials", params=q, headers=varied["headers"])
            ref = old.get(f"/studies/{sid}/trials", params=q)
            assert new.status_code == ref.status_code == 200
            assert new.content == ref.content, q
            assert new.headers["content-type"] == ref.headers["content-type"] == "application/json"
        page = httpx.get(f"{server.url}/api/v1/studies/{sid}/trials", headers=varied["headers"])
        assert page.json()["total"] == 10
        assert '"params":[0.15,0.3,0.0,-1000.0,-150.0]' in page.text  # integers in list[float] became floats
        new_rev = httpx.get(f"{server.url}/api/v1/studies/{sid}/revision", headers=varied["headers"])
        assert new_rev.content == old.get(f"/studies/{sid}/revision").content
        # the study that owns the grid: its chunks and status are in the revision
        with db.session(write=False) as s:
            for study in s.scalars(select(Study)):
                r = httpx.get(f"{server.url}/api/v1/studies/{study.id}/revision", headers=varied["headers"])
                assert r.json()["revision"] == reference_revision(s, study)
            assert reference_revision(s, s.get(Study, sid)).split(".")[2] != "0"  # finished chunks counted
    finally:
        db.dispose()


def test_changed_since_and_ids_return_only_what_changed(server: RunningServer, varied: dict) -> None:
    sid, h = varied["study_id"], varied["headers"]
    base = f"{server.url}/api/v1/studies/{sid}"
    before = httpx.get(f"{base}/revision", headers=h).json()["revision"]
    items = httpx.get(f"{base}/trials", headers=h).json()["items"]
    last = int(before.split(".")[0])
    assert httpx.get(f"{base}/trials", params={"changed_since": last}, headers=h).json() == {"total": 0, "items": []}
    target = items[8]
    r = httpx.patch(f"{server.url}/api/v1/trials/{target['id']}/notes", headers=h,
                    json={"notes": "changed", "notes_version": target["notes_version"]})
    assert r.status_code == 200, r.text
    after = httpx.get(f"{base}/revision", headers=h).json()["revision"]
    assert int(after.split(".")[0]) > last
    delta = httpx.get(f"{base}/trials", params={"changed_since": last, "limit": 10_000}, headers=h).json()
    assert [t["id"] for t in delta["items"]] == [target["id"]] and delta["items"][0]["notes"] == "changed"
    both = httpx.get(f"{base}/trials", params={"changed_since": last, "ids": f"{items[0]['id']},{items[2]['id']}"},
                     headers=h).json()
    assert [t["id"] for t in both["items"]] == [items[0]["id"], items[2]["id"], target["id"]]
    full = {t["id"]: t for t in httpx.get(f"{base}/trials", headers=h).json()["items"]}
    assert both["items"][0] == full[items[0]["id"]]
    bad = httpx.get(f"{base}/trials", params={"ids": "1,x"}, headers=h)
    assert bad.status_code == 422 and "ids" in bad.json()["error"]


def test_revision_poll_seeks_indexes_and_never_scans_the_audit_log(tmp_path) -> None:
    path = tmp_path / "p.sqlite"
    upgrade(f"sqlite:///{path}")
    with sqlite3.connect(path) as conn:
        plan = [row[3] for row in conn.execute("EXPLAIN QUERY PLAN " + str(_REVISION).replace(":study", "1"))]
    text = "\n".join(plan)
    assert "ix_audit_log_study_id_id" in text, text
    assert "ix_trials_study_id_preview_status" in text, text
    assert "ix_grid_chunks_grid_id_status" in text, text
    assert not any(line.startswith("SCAN") for line in plan), text  # every table is reached by a search


def test_migration_gives_old_audit_entries_their_study(tmp_path) -> None:
    path = tmp_path / "m.sqlite"
    url = f"sqlite:///{path}"
    upgrade(url, "0006")
    with sqlite3.connect(path) as conn:
        for sid in (1, 2):
            conn.execute("INSERT INTO studies (id, name, space, safe_lower, safe_upper, profile, seconds, cost_kind, "
                         "kernel, acquisition, hyper_policy, hyper_threshold, initial_random, neighbourhood, seed, "
                         "robot, trial_budget, status, created_at, version) VALUES (?, ?, 'raibert5d', '[]', '[]', "
                         "'p', 1, 'hardware', 'se', 'log_ei', 'fixed', 50, 0, 0, 0, '{}', 5, 'active', "
                         "'2024-01-01 00:00:00', 1)", (sid, f"s{sid}"))
        conn.execute("INSERT INTO trials (id, study_id, number, params, origin, status, proposal, preview_status, "
                     "notes, notes_version, created_at, version) VALUES (7, 2, 1, '[]', 'manual', 'proposed', '{}', "
                     "'none', '', 1, '2024-01-01 00:00:00', 1)")
        for entity, eid in (("study", 1), ("trial", 7), ("grid", 1), ("study", 2)):
            conn.execute("INSERT INTO audit_log (at, actor, entity, entity_id, action) VALUES ('2024-01-01', 'a', "
                         "?, ?, 'x')", (entity, eid))
    upgrade(url)
    with sqlite3.connect(path) as conn:
        rows = conn.execute("SELECT entity, entity_id, study_id FROM audit_log ORDER BY id").fetchall()
    assert rows == [("study", 1, 1), ("trial", 7, 2), ("grid", 1, None), ("study", 2, 2)]
