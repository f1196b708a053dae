from __future__ import annotations

from datetime import datetime

from sqlalchemy import Boolean, String
from sqlalchemy.orm import Mapped, mapped_column

from dogbo.core.db import Base, utcnow


class ApiToken(Base):
    """A bearer token (stored as its SHA-256 only). Kinds: api (long-lived until revoked, for scripts and
    workers), login (one-time and short-lived, exchanged for a session), session (a browser's cookie, which
    lapses when idle)."""

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    role: Mapped[str] = mapped_column(String(16))  # operator | runner | viewer
    kind: Mapped[str] = mapped_column(String(16), default="api")
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    revoked: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime | None] = mapped_column(nullable=True)  # login links
    last_used_at: Mapped[datetime | None] = mapped_column(nullable=True)  # sessions, refreshed coarsely
