"""The token commands of the CLI (``dogbo token ...``, ``dogbo login-url``): on the database of an existing data
directory, without a running server."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from sqlalchemy.exc import DatabaseError
from sqlalchemy.orm import Session

from dogbo.auth.security import is_live, issue_token, list_tokens, revoke
from dogbo.core.config import Settings
from dogbo.core.db import Database, upgrade
from dogbo.core.errors import ServiceError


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
