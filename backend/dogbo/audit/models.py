from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, Index, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from dogbo.core.db import Base, utcnow


class AuditEntry(Base):
    """Who changed what: one row per state change, with the values before and after."""

    __tablename__ = "audit_log"
    # The study page's revision poll is the newest entry of one study: an index seek, whatever the history.
    __table_args__ = (Index("ix_audit_log_study_id_id", "study_id", "id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    at: Mapped[datetime] = mapped_column(default=utcnow)
    actor: Mapped[str] = mapped_column(String(200))
    entity: Mapped[str] = mapped_column(String(32))
    entity_id: Mapped[int] = mapped_column(Integer, index=True)
    # The study the entity belongs to (the study itself, or a trial's study); None for other entities.
    study_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    action: Mapped[str] = mapped_column(String(64))
    before: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    after: Mapped[dict | None] = mapped_column(JSON, nullable=True)
