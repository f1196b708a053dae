"""``dogbo serve``: the service with its embedded defaults, and the demo study on the stand-in robot."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from fastapi import FastAPI
from sqlalchemy import select
from sqlalchemy.exc import DatabaseError
from sqlalchemy.orm import Session

from dogbo.auth.security import is_live, issue_token, list_tokens, revoke
from dogbo.core.config import Settings
from dogbo.core.db import Database, upgrade
from dogbo.core.errors import ServiceError
from dogbo.studies.models import Study

log = logging.getLogger(__name__)
DEMO_STUDY = "demo: 5-D on the stand-in robot"


@contextmanager
def _offline_session(settings: Settings, write: bool = True) -> Iterator[Session]:
    """A unit of work on the database of an existing data directory without a running server (the CLI's token
    commands). A missing database is refused, not created: a token in a database no server reads opens nothing."""
    where = settings.data_dir.resolve()
    choose = ("run the command where 'dogbo serve' runs (its ./data), or choose the data directory with --data-dir "
              "or DOGBO_DATA_DIR")
    if not where.is_dir():
        raise ServiceError(404, f"there is no data directory {where} (the database of 'dogbo serve'); {choose}")
    if not settings.database_path.is_file():
        raise ServiceError(404, f"there is no DoG-BO database in {where} ('dogbo serve' creates "
                                f"{settings.database_path.name} there when it first starts); {choose}")
    db = None
    try:
        upgrade(settings.database_url)
        db = Database(settings.database_url)
        with db.session(write=write) as s:
            yield s
    except DatabaseError as exc:  # unreadable, not SQLite, read-only, ...
        raise ServiceError(500, f"cannot use the database {where / settings.database_path.name} "
                                f"({exc.orig}); {choose}") from None
    finally:
        if db is not None:
            db.dispose()


def issue(settings: Settings, name: str, role: str, kind: str = "api") -> str:
    """A new token (login tokens are one-time sign-in links)."""
    with _offline_session(settings) as s:
        return issue_token(s, name, role, kind=kind)  # type: ignore[arg-type]


def token_table(settings: Settings) -> list[str]:
    """One line per token ever issued: id, kind, role, state, name."""
    with _offline_session(settings, write=False) as s:
        rows = []
        for t in list_tokens(s):
            state = "live" if is_live(t) else "revoked" if t.revoked else "expired"
            rows.append(f"{t.id:>5}  {t.kind:<8} {t.role:<9} {state:<8} {t.name}  "
                        f"(created {t.created_at:%Y-%m-%d %H:%M} UTC)")
        return rows


def revoke_token(settings: Settings, token_id: int) -> str:
    with _offline_session(settings) as s:
        row = revoke(s, token_id)
        return f"revoked token {row.id} ({row.kind}, {row.role}, {row.name})"


def demo_study_spec(grid_size: int = 1024) -> dict:
    return {
        "name": DEMO_STUDY, "space": "raibert5d", "profile": "paper5d", "seconds": 30, "kernel": "dog_cost",
        "grid": {"space": "raibert5d", "size": grid_size, "seconds": 3.5, "profile": "0.5"},
        "robot": {"kind": "stand-in", "perturbed_seed": 1}, "trial_budget": 20,
    }


def start_demo(app: FastAPI, settings: Settings, base_url: str, verify: bool = True) -> None:
    """Create the demo study once, and run the stand-in robot for it in a background thread. ``verify=False``
    for an https server reached over loopback (its certificate names the lab's address, from a lab's CA)."""
    from dogbo.client import DogboClient
    from dogbo.robot.stand_in import serve_forever

    with app.state.db.session() as s:
        existing = s.scalar(select(Study.id).where(Study.name == DEMO_STUDY))
        runner = issue_token(s, "stand-in robot", "runner")
        operator = issue_token(s, "demo setup", "operator") if existing is None else None

    def run() -> None:
        import time

        time.sleep(1.0)  # the server starts listening right after the lifespan's start-up
        study_id = existing
        if operator is not None:
            with DogboClient(base_url, operator, verify=verify) as api:
                study = api.create_study(demo_study_spec(settings.demo_grid_size))
                study_id = study.id
                # The first proposal is waiting for the operator once the grid is built.
                try:
                    if api.wait_for_grid(study.grid_id, timeout=3600).status == "complete":
                        api.propose(study_id)
                except Exception:  # the operator can still press Propose
                    log.exception("demo: no first proposal")
        with DogboClient(base_url, runner, verify=verify) as api:
            while True:
                try:
                    serve_forever(api, study_id)
                    return
                except Exception:  # keep the stand-in robot alive across transient errors
                    log.exception("stand-in robot error; retrying")
                    time.sleep(2.0)

    threading.Thread(target=run, name="stand-in-robot", daemon=True).start()
