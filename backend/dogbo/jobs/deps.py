"""The app's simulation jobs as a request dependency: how a request submits work that starts after it commits."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from dogbo.jobs.service import Jobs


async def get_jobs(request: Request) -> Jobs:
    return request.app.state.jobs


JobsDep = Annotated[Jobs, Depends(get_jobs)]
