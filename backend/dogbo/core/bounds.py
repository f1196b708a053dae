"""Bounds every integer and float that reaches the database must respect.

SQLite stores integers as signed 64-bit values: a bigger one in a path, a query or a body raised
``OverflowError`` deep in the driver (a 500). Each is bounded where it enters, so it gets a 422 that says
the range. Floats that are not finite (NaN, Infinity) are refused by every input model
(``INPUT``), since JSON has no way to store them back. Timestamps are stored as naive UTC and leave as
UTC with an offset (``UtcDateTime``), as the OpenAPI document's date-time format requires.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated

from fastapi import Path, Query
from pydantic import AfterValidator, ConfigDict, Field

MAX_INT = 2**63 - 1
# The model config of every request body: unknown fields and non-finite floats are refused.
INPUT = ConfigDict(extra="forbid", allow_inf_nan=False)
IdPath = Annotated[int, Path(ge=1, le=MAX_INT, description="a positive 64-bit id")]
OffsetQuery = Annotated[int, Query(ge=0, le=MAX_INT, description="rows to skip")]
Seed = Annotated[int, Field(ge=0, le=MAX_INT)]
Version = Annotated[int, Field(ge=1, le=MAX_INT)]


def _as_utc(value: datetime) -> datetime:
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


UtcDateTime = Annotated[datetime, AfterValidator(_as_utc)]
