"""Every table of the service, imported in one place for Alembic and the app."""

from dogbo.audit.models import AuditEntry
from dogbo.auth.models import ApiToken
from dogbo.core.db import Base
from dogbo.grids.models import Grid, GridChunk
from dogbo.jobs.models import SimJob
from dogbo.trials.models import Trial
from dogbo.trials.study import Study

__all__ = ["ApiToken", "AuditEntry", "Base", "Grid", "GridChunk", "SimJob", "Study", "Trial"]
