from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, Float, ForeignKey, Integer, String
from sqlalchemy.orm import Mapped, mapped_column

from dogbo.core.db import Base, utcnow
from dogbo.statuses import StudyStatus


class Study(Base):
    __tablename__ = "studies"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    space: Mapped[str] = mapped_column(String(32))
    safe_lower: Mapped[list[float]] = mapped_column(JSON)
    safe_upper: Mapped[list[float]] = mapped_column(JSON)
    profile: Mapped[str] = mapped_column(String(200))
    seconds: Mapped[float] = mapped_column(Float)
    cost_kind: Mapped[str] = mapped_column(String(16))  # hardware | simulation
    kernel: Mapped[str] = mapped_column(String(16))  # dog_cost | dog | dog_adjusted | dog_ard | se | random
    acquisition: Mapped[str] = mapped_column(String(16), default="log_ei", server_default="log_ei")  # log_ei | ucb
    hyper_policy: Mapped[str] = mapped_column(String(16))  # fixed | learned | gated
    hyper_threshold: Mapped[float] = mapped_column(Float, default=50.0)
    initial_random: Mapped[int] = mapped_column(Integer, default=0)
    neighbourhood: Mapped[int] = mapped_column(Integer, default=0, server_default="0")  # simulations per baseline
    seed: Mapped[int] = mapped_column(Integer, default=0)
    # The predicted fall probability a proposal may carry (proposers.walk_model); 1: no limit.
    fall_risk: Mapped[float] = mapped_column(Float, default=0.1, server_default="0.1")
    # Where each scored column is in the robot's own logs (trials.log_formats.mapping); null: the default.
    log_mapping: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    grid_id: Mapped[int | None] = mapped_column(ForeignKey("grids.id"), nullable=True)
    robot: Mapped[dict] = mapped_column(JSON)  # {"kind": "hardware"} | {"kind": "stand-in", "variant": {...}}
    trial_budget: Mapped[int] = mapped_column(Integer)
    status: Mapped[str] = mapped_column(String(16), default=StudyStatus.ACTIVE.value)  # a StudyStatus
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    version: Mapped[int] = mapped_column(Integer, default=1)
