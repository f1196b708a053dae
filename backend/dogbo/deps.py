"""Request-scoped dependencies: the read session and the app's settings. Writes: ``dogbo.core.writes`` (an
endpoint's body as one unit of work, in its turn on the event loop). Who is asking: ``dogbo.auth.deps``."""

from __future__ import annotations

from collections.abc import AsyncIterator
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


# scope="function": the session closes when the endpoint returns, before the response is sent.
ReadSessionDep = Annotated[Session, Depends(get_read_session, scope="function")]


async def get_settings_dep(request: Request) -> Settings:
    return request.app.state.settings


SettingsDep = Annotated[Settings, Depends(get_settings_dep)]
