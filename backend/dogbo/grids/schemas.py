from __future__ import annotations

from dogbo_sim.fields import ProfileText, Seconds, SpaceName
from dogbo_sim.variants import ModelVariant
from pydantic import BaseModel, ConfigDict, Field

from dogbo.core.bounds import INPUT, Seed, UtcDateTime
from dogbo.jobs.schemas import PoolState
from dogbo.statuses import GridStatus

MAX_GRID_SIZE = 1_000_000
# K = 8: a share resolved to an eighth, and every range of UNCERTAIN_RANGES cut into 8 strata (a Latin hypercube).
DEFAULT_VARIANTS = 8
MAX_VARIANTS = 64


class GridCreate(BaseModel):
    model_config = INPUT

    space: SpaceName = Field(examples=["raibert9d"])
    size: int = Field(ge=1, le=MAX_GRID_SIZE)
    seed: Seed = 0
    seconds: Seconds = Field(5.0, le=60)
    profile: ProfileText = Field("0.5", description="target speed of the grid runs (the paper: constant 0.5 m/s)")
    variant: ModelVariant = Field(default_factory=ModelVariant)
    variants: int = Field(DEFAULT_VARIANTS, ge=0, le=MAX_VARIANTS, description=(
        "a robust table: each point that walks on the model is also run on this many model variants (masses, "
        "inertia, SEA stiffness, torque limit, friction, sensor noise, control delay: "
        "dogbo_sim.variants.UNCERTAIN_RANGES); the share that walk is what the walk model starts from. 0: the "
        "model only (about a third of the build time)"))


class GridProgress(BaseModel):
    chunks_total: int
    chunks_done: int
    chunks_failed: int
    chunks_cancelled: int = 0
    points_done: int
    fraction: float
    points_per_s: float | None = Field(None, description="while building: the rate of the last chunks to finish "
                                       "(null until two have)")
    eta_s: float | None = Field(None, description="while building: seconds left at that rate")


class GridOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    space: str
    size: int
    seed: int
    seconds: float
    profile: str
    variant: dict
    variants: int = 0
    chunk_size: int
    status: GridStatus
    created_at: UtcDateTime
    completed_at: UtcDateTime | None
    progress: GridProgress
    failures: list[str] = []
    pool: PoolState | None = Field(None, description="the simulation workers' state, while the grid builds")


class GridPoints(BaseModel):
    """Grid values for plots: parameters and phi (and cost) of the requested rows."""

    indices: list[int]
    params: list[list[float]]
    phi: list[float]
    cost: list[float]
    fell: list[bool]
