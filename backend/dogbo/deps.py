"""Request-scoped dependencies: the database session (the request commits) and the app's settings. Who is
asking: ``dogbo.auth.deps``."""

from __future__ import annotations

from collections.abc import AsyncIterator, Iterator
from typing import Annotated

from fastapi import Depends, Request
from sqlalchemy.orm import Session

from dogbo.core.config import Settings

READ_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


async def get_read_session(request: Request) -> AsyncIterator[Session]:
    # Async, so that opening and closing it costs no trip to the thread pool (a read session takes no lock and
    # connects lazily; its connection goes back to the pool without waiting).
    with request.app.state.db.session(write=False) as session:
        yield session


# scope="function": the session commits when the endpoint returns, before the response is sent, so a
# client that got an answer can read what it wrote.
# Who is asking is a read: it must not hold the write lock while a slow request (an upload) is parsed.
ReadSessionDep = Annotated[Session, Depends(get_read_session, scope="function")]


def get_session(request: Request, read: ReadSessionDep) -> Iterator[Session]:
    """Reads share the request's one read session (the caller's token was looked up in it: one pooled
    connection a request); anything that may write gets a writer session (BEGIN IMMEDIATE)."""
    if request.method in READ_METHODS:
        yield read
        return
    with request.app.state.db.session(write=True) as session:
        yield session


def get_write_session(request: Request) -> Iterator[Session]:
    with request.app.state.db.session(write=True) as session:
        yield session


SessionDep = Annotated[Session, Depends(get_session, scope="function")]
WriteSessionDep = Annotated[Session, Depends(get_write_session, scope="function")]


def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
