from __future__ import annotations

import html

from fastapi import APIRouter, Query, Request, Response
from fastapi.responses import HTMLResponse, RedirectResponse
from pydantic import BaseModel, Field
from sqlalchemy.orm import Session

from dogbo.auth import security
from dogbo.auth.deps import Operator, Viewer
from dogbo.auth.models import ApiToken
from dogbo.auth.security import SESSION_COOKIE, SESSION_IDLE, Role, exchange_login, issue_token
from dogbo.core.bounds import INPUT, IdPath, UtcDateTime
from dogbo.core.errors import ServiceError
from dogbo.core.writes import transaction
from dogbo.deps import ReadSessionDep

router = APIRouter(tags=["auth"])


class TokenCreate(BaseModel):
    model_config = INPUT
    name: str = Field(min_length=1, max_length=200, description="who or what holds it, e.g. robot-runner")
    role: Role


class TokenIssued(BaseModel):
    name: str
    role: str
    token: str = Field(description="shown once; only its hash is stored")


class WhoAmI(BaseModel):
    name: str
    role: str
    permissions: list[str] = Field(description=(
        "what this caller may do: read (everything a viewer sees), run (the robot side: start, abort, fail, "
        "post and correct results) and operate (everything else: approve, reject, propose, notes, studies, "
        "tokens); the UI shows only the actions these allow"))


@router.get("/login", include_in_schema=False)
@transaction
def login(request: Request, session: Session, token: str = Query(...)) -> Response:
    """Exchange a one-time sign-in link for a session cookie. A browser whose link is spent or expired gets a
    page that says how to get a new one (a script gets the JSON error)."""
    try:
        session_token = exchange_login(session, token)
    except ServiceError as exc:
        if "text/html" not in request.headers.get("accept", ""):
            raise
        return HTMLResponse(_SIGN_IN_FAILED.format(message=html.escape(exc.message)), status_code=exc.http_status)
    response = RedirectResponse("/", status_code=303)
    # The server lapses an idle session; the cookie lives a little longer than that so the 401 says why.
    response.set_cookie(SESSION_COOKIE, session_token, httponly=True, samesite="strict",
                        secure=request.url.scheme == "https",  # over https, never sent in clear
                        max_age=int(SESSION_IDLE.total_seconds()) * 2)
    return response


_SIGN_IN_FAILED = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>DoG-BO: sign-in link not valid</title>
<style>body{{font:16px/1.5 system-ui,sans-serif;max-width:36rem;margin:3rem auto;padding:0 1rem;color:#222}}
code{{background:#f2f2f2;padding:.1rem .3rem;border-radius:3px}}</style></head>
<body><h1>This sign-in link is not valid</h1><p>{message}.</p>
<p>On the machine that runs the server, <code>dogbo login-url</code> prints a new link (valid for one
sign-in). Open it in this browser.</p></body></html>
"""


class TokenInfo(BaseModel):
    id: int
    name: str
    role: str
    kind: str = Field(description="api (until revoked), login (one-time sign-in link), session (a browser)")
    created_at: UtcDateTime
    expires_at: UtcDateTime | None
    last_used_at: UtcDateTime | None = Field(description="sessions only, to within a few minutes")
    revoked: bool
    live: bool = Field(description="usable now: not revoked, not expired, not idle too long")


def _info(row: ApiToken) -> TokenInfo:
    return TokenInfo(id=row.id, name=row.name, role=row.role, kind=row.kind, created_at=row.created_at,
                     expires_at=row.expires_at, last_used_at=row.last_used_at, revoked=row.revoked,
                     live=security.is_live(row))


@router.get("/api/v1/tokens")
def list_tokens(session: ReadSessionDep, _: Operator) -> list[TokenInfo]:
    """Every token, sign-in link and browser session ever issued (never their secrets)."""
    return [_info(row) for row in security.list_tokens(session)]


@router.delete("/api/v1/tokens/{token_id}")
@transaction
def revoke_token(token_id: IdPath, session: Session, _: Operator) -> TokenInfo:
    """Revoke a token or a browser session at once (idempotent)."""
    return _info(security.revoke(session, token_id))


@router.post("/api/v1/logout", status_code=204)
@transaction
def logout(session: Session, who: Viewer) -> Response:
    """End the caller's own session or token (sign out of a shared tablet)."""
    security.revoke(session, who.token_id)
    response = Response(status_code=204)
    response.delete_cookie(SESSION_COOKIE)
    return response


@router.post("/api/v1/tokens", status_code=201)
@transaction
def create_token(body: TokenCreate, session: Session, who: Operator) -> TokenIssued:
    return TokenIssued(name=body.name, role=body.role, token=issue_token(session, body.name, body.role))


class LoginLink(BaseModel):
    model_config = INPUT
    name: str = Field(min_length=1, max_length=200, description="who signs in with it, e.g. tablet at the robot")
    role: Role = "operator"


class LoginLinkIssued(BaseModel):
    path: str = Field(description="open it once in the browser to sign in: /login?token=...")


@router.post("/api/v1/login-links", status_code=201)
@transaction
def create_login_link(body: LoginLink, session: Session, who: Operator) -> LoginLinkIssued:
    """A one-time sign-in link for another browser (a tablet at the robot, a colleague)."""
    return LoginLinkIssued(path=f"/login?token={issue_token(session, body.name, body.role, kind='login')}")


@router.get("/api/v1/me")
def me(who: Viewer) -> WhoAmI:
    return WhoAmI(name=who.name, role=who.role, permissions=security.permissions_of(who.role))
