"""Bearer tokens with roles. Tokens are random, shown once, and stored as their SHA-256.

Roles: ``operator`` (everything), ``runner`` (the robot side: read, start, post results, fail),
``viewer`` (read only). A browser signs in with a one-time login link and then holds a session cookie.
"""

from __future__ import annotations

import hashlib
import secrets
from typing import Literal

from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.auth.models import ApiToken
from dogbo.core.errors import ServiceError

Role = Literal["operator", "runner", "viewer"]
SESSION_COOKIE = "dogbo_session"
PERMISSIONS: dict[str, frozenset[str]] = {
    "read": frozenset({"operator", "runner", "viewer"}),
    "run": frozenset({"operator", "runner"}),
    "operate": frozenset({"operator"}),
}


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def issue_token(session: Session, name: str, role: Role, kind: str = "api") -> str:
    """Create a token and return its plain text (the only time it exists unhashed)."""
    if role not in PERMISSIONS["read"]:
        raise ServiceError(422, f"role must be one of operator, runner, viewer; got {role!r}")
    token = secrets.token_urlsafe(32)
    session.add(ApiToken(name=name, role=role, kind=kind, token_hash=hash_token(token)))
    return token


def lookup(session: Session, token: str | None) -> ApiToken | None:
    if not token:
        return None
    row = session.scalar(select(ApiToken).where(ApiToken.token_hash == hash_token(token)))
    if row is None or row.revoked:
        return None
    return row


def exchange_login(session: Session, token: str) -> str:
    """Spend a one-time login token; return a new session token with the same role."""
    row = lookup(session, token)
    if row is None or row.kind != "login":
        raise ServiceError(401, "this sign-in link is invalid or was already used; ask for a new one (dogbo login-url)")
    row.revoked = True
    return issue_token(session, row.name, row.role, kind="session")  # type: ignore[arg-type]
