"""The study a trial belongs to, as the trials domain reads it: its row (``Study``: the settings its trials run
and are proposed with), looked up (``get_study``), and its revision (``revision``: what the study page polls, and
what a proposal checks did not change while it was planned).

They live here, below both domains, so that imports run one way: ``dogbo.studies`` (the study's own API, its
service, diagnostics and report) imports ``dogbo.trials``, never the other way round (``studies.models`` and
``studies.service`` name these too)."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, Float, ForeignKey, Integer, String, text
from sqlalchemy.orm import Mapped, Session, mapped_column

from dogbo.core.db import Base, status_type, utcnow
from dogbo.core.errors import not_found
from dogbo.statuses import ChunkStatus, PreviewStatus, StudyStatus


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
    status: Mapped[StudyStatus] = mapped_column(status_type(StudyStatus), default=StudyStatus.ACTIVE)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    version: Mapped[int] = mapped_column(Integer, default=1)


def get_study(session: Session, study_id: int) -> Study:
    study = session.get(Study, study_id)
    if study is None:
        raise not_found("study", study_id)
    return study


def revision(session: Session, study_id: int) -> str:
    """The last audited change to this study or one of its trials (other studies' changes do not count),
    the finished previews and grid chunks, the grid's status and the study's version. One statement of
    index seeks (``audit_log.study_id``, trials and grid chunks by status): its cost does not grow with the
    study's history. A 404 for an unknown study."""
    row = session.execute(_REVISION, {"study": study_id}).first()
    if row is None:
        raise not_found("study", study_id)
    last_change, previews, chunks, grid_status, version = row
    return f"{last_change or 0}.{previews or 0}.{chunks or 0}.{grid_status or ''}.{version}"


def _sql_in(*statuses: str) -> str:
    """Statuses as the list of an SQL ``IN (...)``: ``'done', 'failed'``."""
    return ", ".join(f"'{status}'" for status in statuses)


_REVISION = text(f"""
SELECT (SELECT max(a.id) FROM audit_log AS a WHERE a.study_id = s.id),
       (SELECT count(*) FROM trials AS t WHERE t.study_id = s.id
                                         AND t.preview_status IN ({_sql_in(PreviewStatus.DONE, PreviewStatus.FAILED)})),
       (SELECT count(*) FROM grid_chunks AS c WHERE c.grid_id = s.grid_id
                                              AND c.status IN ({_sql_in(ChunkStatus.DONE, ChunkStatus.FAILED)})),
       (SELECT g.status FROM grids AS g WHERE g.id = s.grid_id),
       s.version
FROM studies AS s WHERE s.id = :study
""")
