"""Who is asking: the caller's token or browser session, checked against the permission an endpoint needs
(``Viewer``, ``Runner``, ``Operator``)."""

from __future__ import annotations

from collections.abc import Callable
from contextlib import suppress
from dataclasses import dataclass
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import BackgroundTasks, Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import Row
from sqlalchemy.orm import Session

from dogbo.auth.security import PERMISSIONS, SESSION_COOKIE, lookup_bearer, needs_touch, touch
from dogbo.core.errors import ServiceError
from dogbo.core.writes import WriteQueue
from dogbo.deps import READ_METHODS, ReadSessionDep


@dataclass(frozen=True)
class Principal:
    name: str
    role: str
    token_id: int


# Declares the bearer scheme in the OpenAPI document (the docs page's "Authorize" button); the token
# may also come from the browser's session cookie.
bearer = HTTPBearer(auto_error=False, description="a token from 'dogbo serve' or 'dogbo token'")


DEFAULT_PORTS = {"http": 80, "https": 443}


def _origin(url: str) -> tuple[str, str, int | None] | None:
    """A URL's origin as scheme, host and port (the default port of its scheme when none is written)."""
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    try:
        port = parts.port
    except ValueError:  # not a number, or out of range
        return None
    if scheme not in DEFAULT_PORTS or not parts.hostname:
        return None
    return scheme, parts.hostname.lower(), port if port is not None else DEFAULT_PORTS[scheme]


def check_origin(request: Request) -> None:
    """A write made with the browser's cookie must come from this server's own pages: SameSite alone lets
    any page on another port of the same host write (it is the same site). The page's origin (its Origin, or
    its Referer) must be this request's own: the same scheme (https under ``--certfile``, or behind a proxy
    uvicorn trusts, which says so in X-Forwarded-Proto), host and port. Bearer tokens are not sent by
    browsers on their own, so they need no such check."""
    sent = request.headers.get("origin") or request.headers.get("referer")
    own = f"{request.url.scheme}://{request.headers.get('host', '')}"
    if not sent or sent == "null" or _origin(sent) is None or _origin(sent) != _origin(own):
        raise ServiceError(403, f"a browser write must come from this server's own page (Origin {sent!r} is not "
                                f"{own!r}); scripts send 'Authorization: Bearer <token>' instead")


def authorize(session: Session, token: str | None, permission: str) -> Row:
    """The token's row if it is live and its role has ``permission``; else the 401 or 403 that says why."""
    row = lookup_bearer(session, token)
    if row is None:
        raise ServiceError(401, "a valid token is required: send 'Authorization: Bearer <token>' or sign in "
                                "with the link that 'dogbo serve' printed (sign-in links and idle browser "
                                "sessions expire)")
    if row.role not in PERMISSIONS[permission]:
        raise ServiceError(403, f"role {row.role!r} may not do this; it needs one of "
                                f"{', '.join(sorted(PERMISSIONS[permission]))}")
    return row


def require(permission: str) -> Callable[..., Principal]:
    # Async: the token's lookup is one indexed read of a small table, done on the event loop rather than in
    # the thread pool (a thread-pool trip cost more CPU than the lookup itself).
    async def dependency(request: Request, session: ReadSessionDep, background: BackgroundTasks,
                         credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]) -> Principal:
        token = credentials.credentials if credentials else request.cookies.get(SESSION_COOKIE)
        row = authorize(session, token, permission)
        if credentials is None and request.method not in READ_METHODS:
            check_origin(request)
        if needs_touch(row):  # after the response, in its own short write
            background.add_task(_touch, request.app.state.writes, row.id)
        return Principal(name=row.name, role=row.role, token_id=row.id)

    return dependency


async def _touch(writes: WriteQueue, token_id: int) -> None:
    with suppress(ServiceError):  # the writer is busy: the next request touches it
        await writes.run(lambda session: touch(session, token_id))


Viewer = Annotated[Principal, Depends(require("read"))]
Runner = Annotated[Principal, Depends(require("run"))]
Operator = Annotated[Principal, Depends(require("operate"))]
