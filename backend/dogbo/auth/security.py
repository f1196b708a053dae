"""Bearer tokens with roles. Tokens are random, shown once, and stored as their SHA-256.

Roles: ``operator`` (everything), ``runner`` (the robot side: read, start, post results, fail),
``viewer`` (read only). A browser signs in with a one-time login link (valid ``LOGIN_TTL``) and then
holds a session cookie, which lapses after ``SESSION_IDLE`` without use. API tokens last until revoked.
A login link only signs in: it is never a bearer token.
"""

from __future__ import annotations

import hashlib
import secrets
from datetime import timedelta
from typing import Literal

from sqlalchemy import Row, bindparam, select, update
from sqlalchemy.orm import Session

from dogbo.auth.models import ApiToken
from dogbo.core.db import utcnow
from dogbo.core.errors import ServiceError, not_found

Role = Literal["operator", "runner", "viewer"]
SESSION_COOKIE = "dogbo_session"
PERMISSIONS: dict[str, frozenset[str]] = {
    "read": frozenset({"operator", "runner", "viewer"}),
    "run": frozenset({"operator", "runner"}),
    "operate": frozenset({"operator"}),
}
LOGIN_TTL = timedelta(minutes=30)
SESSION_IDLE = timedelta(hours=12)
# A session's last use is written at most this often (a write per request would queue every reader).
TOUCH_EVERY = timedelta(minutes=5)
BEARER_KINDS = ("api", "session")
STARTUP_TOKEN_NAME = "operator (scripts)"  # the name the audit log has always shown


def permissions_of(role: str) -> list[str]:
    """What a role may do (``PERMISSIONS``' keys that include it), e.g. ['read', 'run'] for a runner."""
    return [name for name, roles in PERMISSIONS.items() if role in roles]


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def issue_token(session: Session, name: str, role: Role, kind: str = "api") -> str:
    """Create a token and return its plain text (the only time it exists unhashed)."""
    if role not in PERMISSIONS["read"]:
        raise ServiceError(422, f"role must be one of operator, runner, viewer; got {role!r}")
    token = secrets.token_urlsafe(32)
    now = utcnow()
    session.add(ApiToken(name=name, role=role, kind=kind, token_hash=hash_token(token), created_at=now,
                         expires_at=now + LOGIN_TTL if kind == "login" else None,
                         last_used_at=now if kind == "session" else None))
    return token


def is_live(row: ApiToken) -> bool:
    """Not revoked, not past its expiry, and (a session) used within ``SESSION_IDLE``."""
    now = utcnow()
    if row.revoked or (row.expires_at is not None and now >= row.expires_at):
        return False
    return not (row.kind == "session" and now - (row.last_used_at or row.created_at) >= SESSION_IDLE)


def lookup(session: Session, token: str | None, kinds: tuple[str, ...] = BEARER_KINDS) -> ApiToken | None:
    """The live token row of ``token`` among ``kinds``, or None: the ORM object, for a write to it."""
    if not token:
        return None
    row = session.scalar(select(ApiToken).where(ApiToken.token_hash == hash_token(token)))
    return row if row is not None and row.kind in kinds and is_live(row) else None


_BY_HASH = select(*ApiToken.__table__.columns).where(ApiToken.__table__.c.token_hash == bindparam("token_hash"))


def lookup_bearer(session: Session, token: str | None) -> Row | None:
    """``lookup`` of a bearer token for a request: the same row's columns read through Core, without building
    an ORM object (every request makes this read; through the ORM it was a third of a small request's CPU)."""
    if not token:
        return None
    row = session.connection().execute(_BY_HASH, {"token_hash": hash_token(token)}).first()
    return row if row is not None and row.kind in BEARER_KINDS and is_live(row) else None  # type: ignore[arg-type]


def needs_touch(row: ApiToken) -> bool:
    return row.kind == "session" and utcnow() - (row.last_used_at or row.created_at) >= TOUCH_EVERY


def touch(session: Session, token_id: int) -> None:
    session.execute(update(ApiToken).where(ApiToken.id == token_id).values(last_used_at=utcnow()))


def exchange_login(session: Session, token: str) -> str:
    """Spend a one-time login token; return a new session token with the same role."""
    row = lookup(session, token, kinds=("login",))
    if row is None:
        raise ServiceError(401, "this sign-in link is invalid, expired (links last "
                                f"{int(LOGIN_TTL.total_seconds() // 60)} minutes) or was already used; print a new "
                                "one with 'dogbo login-url' where the server runs, and open it")
    row.revoked = True
    return issue_token(session, row.name, row.role, kind="session")  # type: ignore[arg-type]


def list_tokens(session: Session) -> list[ApiToken]:
    return list(session.scalars(select(ApiToken).order_by(ApiToken.id)))


def revoke(session: Session, token_id: int) -> ApiToken:
    row = session.get(ApiToken, token_id)
    if row is None:
        raise not_found("token", token_id)
    row.revoked = True
    return row


def replace_startup_token(session: Session) -> str:
    """The operator API token that 'dogbo serve' prints: each start revokes the one it printed before, so
    tokens do not pile up with restarts."""
    session.execute(update(ApiToken).where(ApiToken.name == STARTUP_TOKEN_NAME, ApiToken.kind == "api",
                                           ApiToken.revoked.is_(False)).values(revoked=True))
    return issue_token(session, STARTUP_TOKEN_NAME, "operator")
