from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, Boolean, Float, ForeignKey, Index, Integer, String, Text, UniqueConstraint, false
from sqlalchemy.orm import Mapped, mapped_column

from dogbo.core.db import Base, status_type, utcnow
from dogbo.statuses import PreviewStatus, TrialStatus


class Trial(Base):
    __tablename__ = "trials"
    # (study_id, preview_status): the revision poll counts finished previews from the index alone.
    __table_args__ = (UniqueConstraint("study_id", "number", name="uq_trial_number"),
                      Index("ix_trials_study_id_preview_status", "study_id", "preview_status"))

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    params: Mapped[list[float]] = mapped_column(JSON)
    grid_index: Mapped[int | None] = mapped_column(Integer, nullable=True)
    origin: Mapped[str] = mapped_column(String(16))  # baseline | grid | random | bo | manual
    status: Mapped[TrialStatus] = mapped_column(status_type(TrialStatus), index=True)  # trials.lifecycle
    # What the proposer saw.
    proposal: Mapped[dict] = mapped_column(JSON, default=dict)
    # The preview: a full-length simulation on the nominal model, trajectory kept in a file.
    preview_status: Mapped[PreviewStatus] = mapped_column(status_type(PreviewStatus), default=PreviewStatus.NONE)
    preview: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    preview_path: Mapped[str | None] = mapped_column(String(500), nullable=True)
    # The result.
    fell: Mapped[bool | None] = mapped_column(Boolean, nullable=True)
    x_fall: Mapped[float | None] = mapped_column(Float, nullable=True)
    step_speeds: Mapped[list[float] | None] = mapped_column(JSON, nullable=True)
    cost: Mapped[float | None] = mapped_column(Float, nullable=True)
    phi_hw: Mapped[float | None] = mapped_column(Float, nullable=True)  # the robot's phi over the whole trial
    # ... and over the grid's window (its first grid.seconds, scored as a run of that length): what the
    # adjusted-DoG kernel compares with phi_sim.
    phi_hw_window: Mapped[float | None] = mapped_column(Float, nullable=True)
    # An off-grid trial's (manual, baseline) own grid-window simulation: the grid's columns for its
    # parameters, so the optimizer sees its phi rather than its nearest grid row's.
    grid_row: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    result_source: Mapped[str | None] = mapped_column(String(16), nullable=True)  # summary | log
    log_path: Mapped[str | None] = mapped_column(String(500), nullable=True)
    # Replay frames of the robot run (base pose and joint angles), when the runner uploaded them.
    replay_path: Mapped[str | None] = mapped_column(String(500), nullable=True)
    reason: Mapped[str | None] = mapped_column(Text, nullable=True)  # reject / abort / failure reason
    abort_outcome: Mapped[str | None] = mapped_column(String(16), nullable=True)  # fall | abandoned
    # What a result that passed the physical rules looks like unlike any simulated gait: [{rule, message}]
    # (trials.plausibility). An excluded trial is no observation of the model's and no best cost; a flagged result
    # is excluded (by the server: exclusion_by None) until an operator includes it.
    flags: Mapped[list[dict]] = mapped_column(JSON, default=list, server_default="[]")
    excluded: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    # Rejected by the server before approval because its preview took it under the study's fall risk
    # (trials.withdrawal); such a trial does not count against the budget.
    withdrawn: Mapped[bool] = mapped_column(Boolean, default=False, server_default=false())
    exclusion_reason: Mapped[str | None] = mapped_column(Text, nullable=True)
    exclusion_by: Mapped[str | None] = mapped_column(String(200), nullable=True)
    notes: Mapped[str] = mapped_column(Text, default="")
    notes_version: Mapped[int] = mapped_column(Integer, default=1)
    operator: Mapped[str | None] = mapped_column(String(200), nullable=True)
    approved_by: Mapped[str | None] = mapped_column(String(200), nullable=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    approved_at: Mapped[datetime | None] = mapped_column(nullable=True)
    started_at: Mapped[datetime | None] = mapped_column(nullable=True)
    completed_at: Mapped[datetime | None] = mapped_column(nullable=True)
    version: Mapped[int] = mapped_column(Integer, default=1)
