from __future__ import annotations

from typing import Any

from sqlalchemy import insert, select
from sqlalchemy.orm import Session

from dogbo.audit.models import AuditEntry
from dogbo.core.db import utcnow

# Built once (its cache key memoized): an audit row is inserted by every write.
_INSERT = insert(AuditEntry.__table__)


def record(session: Session, actor: str, entity: str, entity_id: int, action: str,
           before: dict[str, Any] | None = None, after: dict[str, Any] | None = None,
           study_id: int | None = None) -> None:
    """One audit row, inserted now (one Core statement: every write records one, inside its transaction).
    ``study_id``: the entity's study when the caller knows it, else looked up."""
    session.connection().execute(_INSERT, {
        "at": utcnow(), "actor": actor, "entity": entity, "entity_id": entity_id, "action": action, "before": before,
        "after": after, "study_id": study_id if study_id is not None else _study_of(session, entity, entity_id)})


def _study_of(session: Session, entity: str, entity_id: int) -> int | None:
    """The study an entry belongs to (what the study's revision poll looks up by index)."""
    if entity == "study":
        return entity_id
    if entity == "trial":
        from dogbo.trials.models import Trial  # the trials domain imports this module

        trial = session.get(Trial, entity_id)  # the changed trial: already in the session
        return trial.study_id if trial is not None else None
    return None


def entries(session: Session, entity: str | None, entity_id: int | None, limit: int) -> list[AuditEntry]:
    """The newest ``limit`` entries, of one kind of entity (and one of them) if asked."""
    q = select(AuditEntry).order_by(AuditEntry.id.desc()).limit(limit)
    if entity:
        q = q.where(AuditEntry.entity == entity)
    if entity_id is not None:
        q = q.where(AuditEntry.entity_id == entity_id)
    return list(session.scalars(q))
