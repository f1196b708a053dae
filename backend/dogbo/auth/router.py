from __future__ import annotations

from fastapi import APIRouter, Query
from fastapi.responses import RedirectResponse
from pydantic import BaseModel, ConfigDict, Field

from dogbo.auth.security import SESSION_COOKIE, Role, exchange_login, issue_token
from dogbo.deps import Operator, SessionDep, Viewer, WriteSessionDep

router = APIRouter(tags=["auth"])


class TokenCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(min_length=1, max_length=200, description="who or what holds it, e.g. robot-runner")
    role: Role


class TokenIssued(BaseModel):
    name: str
    role: str
    token: str = Field(description="shown once; only its hash is stored")


class WhoAmI(BaseModel):
    name: str
    role: str


@router.get("/login", include_in_schema=False)
def login(session: WriteSessionDep, token: str = Query(...)) -> RedirectResponse:
    """Exchange a one-time sign-in link for a session cookie."""
    session_token = exchange_login(session, token)
    response = RedirectResponse("/", status_code=303)
    response.set_cookie(SESSION_COOKIE, session_token, httponly=True, samesite="strict", max_age=30 * 24 * 3600)
    return response


@router.post("/api/v1/tokens", status_code=201)
def create_token(body: TokenCreate, session: SessionDep, who: Operator) -> TokenIssued:
    return TokenIssued(name=body.name, role=body.role, token=issue_token(session, body.name, body.role))


class LoginLink(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(min_length=1, max_length=200, description="who signs in with it, e.g. tablet at the robot")
    role: Role = "operator"


class LoginLinkIssued(BaseModel):
    path: str = Field(description="open it once in the browser to sign in: /login?token=...")


@router.post("/api/v1/login-links", status_code=201)
def create_login_link(body: LoginLink, session: SessionDep, who: Operator) -> LoginLinkIssued:
    """A one-time sign-in link for another browser (a tablet at the robot, a colleague)."""
    return LoginLinkIssued(path=f"/login?token={issue_token(session, body.name, body.role, kind='login')}")


@router.get("/api/v1/me")
def me(who: Viewer) -> WhoAmI:
    return WhoAmI(name=who.name, role=who.role)
