from __future__ import annotations

from datetime import datetime

from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant
from pydantic import BaseModel, ConfigDict, Field, field_validator

MAX_GRID_SIZE = 1_000_000


class GridCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    space: str = Field(examples=["raibert9d"])
    size: int = Field(ge=1, le=MAX_GRID_SIZE)
    seed: int = Field(0, ge=0)
    seconds: float = Field(5.0, gt=0, le=60)
    profile: str = Field("0.5", description="target speed of the grid runs (the paper: constant 0.5 m/s)")
    variant: ModelVariant = Field(default_factory=ModelVariant)

    @field_validator("space")
    @classmethod
    def _space(cls, v: str) -> str:
        get_space(v)
        return v

    @field_validator("profile")
    @classmethod
    def _profile(cls, v: str) -> str:
        SpeedProfile.parse(v)
        return v


class GridProgress(BaseModel):
    chunks_total: int
    chunks_done: int
    chunks_failed: int
    points_done: int
    fraction: float


class GridOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    space: str
    size: int
    seed: int
    seconds: float
    profile: str
    variant: dict
    chunk_size: int
    status: str
    created_at: datetime
    completed_at: datetime | None
    progress: GridProgress
    failures: list[str] = []


class GridPoints(BaseModel):
    """Grid values for plots: parameters and phi (and cost) of the requested rows."""

    indices: list[int]
    params: list[list[float]]
    phi: list[float]
    cost: list[float]
    fell: list[bool]
