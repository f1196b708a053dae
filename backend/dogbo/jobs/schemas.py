"""What the jobs panel shows (GET /jobs, GET /studies/{id}/jobs)."""

from __future__ import annotations

from pydantic import BaseModel, Field

from dogbo.grids.schemas import PoolState


class WorkerOut(BaseModel):
    address: str
    name: str
    threads: int | None
    memory_limit: int | None
    tasks: int = Field(description="tasks the scheduler has given it now")


class JobsSummary(BaseModel):
    study_id: int | None = Field(None, description="the study the counts are of; null: every study's")
    in_flight: int = Field(description="jobs submitted to the pool and not finished, of every study (the pool is "
                                       "shared)")
    grid_chunks: dict[str, int] = Field(description="grid chunks by status (a study's: its grid's)")
    previews: dict[str, int] = Field(default_factory=dict, description="trial previews by status")
    neighbourhood_searches: dict[str, int] = Field(default_factory=dict,
                                                   description="searches around a known controller by status")
    workers: list[WorkerOut]
    pool: PoolState
