"""The audit log over REST: who changed what, newest first."""

from __future__ import annotations

from fastapi import APIRouter, Query
from pydantic import BaseModel

from dogbo.audit.service import entries
from dogbo.auth.deps import Viewer
from dogbo.core.bounds import MAX_INT
from dogbo.deps import ReadSessionDep

router = APIRouter(tags=["audit"])


class AuditOut(BaseModel):
    id: int
    at: str
    actor: str
    entity: str
    entity_id: int
    action: str
    before: dict | None
    after: dict | None


@router.get("/audit")
def audit(session: ReadSessionDep, _: Viewer, entity: str | None = None,
          entity_id: int | None = Query(None, ge=1, le=MAX_INT), limit: int = Query(200, ge=1, le=5000)
          ) -> list[AuditOut]:
    return [AuditOut(id=a.id, at=a.at.isoformat(), actor=a.actor, entity=a.entity, entity_id=a.entity_id,
                     action=a.action, before=a.before, after=a.after)
            for a in entries(session, entity, entity_id, limit)]
