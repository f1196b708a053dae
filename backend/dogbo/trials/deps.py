"""What a request's trial services need beyond the session (``TrialContext``), as a dependency."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends

from dogbo.deps import SettingsDep
from dogbo.jobs.deps import JobsDep
from dogbo.trials.proposing import TrialContext


async def get_trial_context(settings: SettingsDep, jobs: JobsDep) -> TrialContext:
    return TrialContext(settings.data_dir, jobs, settings.auto_propose)


TrialContextDep = Annotated[TrialContext, Depends(get_trial_context)]
