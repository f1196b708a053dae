from __future__ import annotations

from fastapi import APIRouter, Query, Request
from pydantic import BaseModel
from sqlalchemy import select

from dogbo.audit.models import AuditEntry
from dogbo.core.bounds import MAX_INT
from dogbo.deps import SessionDep, Viewer

router = APIRouter(tags=["jobs"])


class AuditOut(BaseModel):
    id: int
    at: str
    actor: str
    entity: str
    entity_id: int
    action: str
    before: dict | None
    after: dict | None


@router.get("/jobs")
def jobs(request: Request, session: SessionDep, _: Viewer) -> dict:
    """Workers and simulation jobs: what the jobs panel shows."""
    return request.app.state.jobs.summary(session)


@router.get("/audit")
def audit(session: SessionDep, _: Viewer, entity: str | None = None,
          entity_id: int | None = Query(None, ge=1, le=MAX_INT), limit: int = Query(200, ge=1, le=5000)
          ) -> list[AuditOut]:
    q = select(AuditEntry).order_by(AuditEntry.id.desc()).limit(limit)
    if entity:
        q = q.where(AuditEntry.entity == entity)
    if entity_id is not None:
        q = q.where(AuditEntry.entity_id == entity_id)
    return [AuditOut(id=a.id, at=a.at.isoformat(), actor=a.actor, entity=a.entity, entity_id=a.entity_id,
                     action=a.action, before=a.before, after=a.after) for a in session.scalars(q)]
