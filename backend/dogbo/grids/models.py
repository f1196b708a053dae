from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, Float, ForeignKey, Index, Integer, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from dogbo.core.db import Base, status_type, utcnow
from dogbo.statuses import ChunkStatus, GridStatus


class Grid(Base):
    """A DoG look-up table: Sobol points of a space, each simulated once. Arrays live in files."""

    __tablename__ = "grids"

    id: Mapped[int] = mapped_column(primary_key=True)
    space: Mapped[str] = mapped_column(String(32))
    size: Mapped[int] = mapped_column(Integer)
    seed: Mapped[int] = mapped_column(Integer)
    seconds: Mapped[float] = mapped_column(Float)
    profile: Mapped[str] = mapped_column(String(200))
    variant: Mapped[dict] = mapped_column(JSON, default=dict)
    # A robust table: each nominal walker also run on this many model variants (0: the nominal model only).
    variants: Mapped[int] = mapped_column(Integer, default=0, server_default="0")
    chunk_size: Mapped[int] = mapped_column(Integer)
    status: Mapped[GridStatus] = mapped_column(status_type(GridStatus), default=GridStatus.BUILDING)
    path: Mapped[str | None] = mapped_column(String(500), nullable=True)  # assembled .npz when complete
    # Why it failed when its own files (points, table) could not be written; its chunks' reasons are theirs.
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    completed_at: Mapped[datetime | None] = mapped_column(nullable=True)

    chunks: Mapped[list[GridChunk]] = relationship(back_populates="grid", order_by="GridChunk.index")


class GridChunk(Base):
    """One simulation job of a grid build: points [start, stop). The database, not Dask, is the record
    of what is done."""

    __tablename__ = "grid_chunks"
    # (grid_id, status): the study revision poll counts finished chunks from the index alone.
    __table_args__ = (UniqueConstraint("grid_id", "index", name="uq_chunk_index"),
                      Index("ix_grid_chunks_grid_id_status", "grid_id", "status"))

    id: Mapped[int] = mapped_column(primary_key=True)
    grid_id: Mapped[int] = mapped_column(ForeignKey("grids.id", ondelete="CASCADE"), index=True)
    index: Mapped[int] = mapped_column(Integer)
    start: Mapped[int] = mapped_column(Integer)
    stop: Mapped[int] = mapped_column(Integer)
    status: Mapped[ChunkStatus] = mapped_column(status_type(ChunkStatus), default=ChunkStatus.PENDING)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    path: Mapped[str | None] = mapped_column(String(500), nullable=True)
    updated_at: Mapped[datetime] = mapped_column(default=utcnow, onupdate=utcnow)

    grid: Mapped[Grid] = relationship(back_populates="chunks")
