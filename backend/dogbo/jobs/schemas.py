"""What the jobs panel shows (GET /jobs, GET /studies/{id}/jobs)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class PoolState(BaseModel):
    """The simulation workers as the dispatcher's watchdog last saw them."""

    kind: Literal["local", "scheduler"] = Field(description="a LocalCluster in the server, or an external scheduler")
    workers: int = Field(description="workers connected now")
    ok: bool = Field(description="false once there has been no worker for no_worker_timeout seconds")
    no_workers_for_s: float | None = Field(None, description="how long there has been no worker; null while some are")
    restarts: int = Field(0, description="times the watchdog restarted the local pool's workers")
    message: str | None = Field(None, description="what is wrong and what the server does about it")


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
