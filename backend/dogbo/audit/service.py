from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from dogbo.audit.models import AuditEntry


def record(session: Session, actor: str, entity: str, entity_id: int, action: str,
           before: dict[str, Any] | None = None, after: dict[str, Any] | None = None) -> None:
    session.add(AuditEntry(actor=actor, entity=entity, entity_id=entity_id, action=action, before=before, after=after))
