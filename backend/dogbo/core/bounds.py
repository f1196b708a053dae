"""Bounds every integer and float that reaches the database must respect.

SQLite stores integers as signed 64-bit values: a bigger one in a path, a query or a body raised
``OverflowError`` deep in the driver (a 500). Each is bounded where it enters, so it gets a 422 that says
the range. The bound is ``MAX_INT``, the largest integer every JSON reader holds exactly (2**53 - 1, the web
UI's ``Number.MAX_SAFE_INTEGER``): far inside 64 bits, so what the server adds to one (a version's + 1) fits
too, and exact as a double, so the OpenAPI document can state it (``integer_bounds_as_ints``). Floats that
are not finite (NaN, Infinity) are refused by every input model (``INPUT``), since JSON has no way to store
them back. Timestamps are stored as naive UTC and leave as UTC with an offset (``UtcDateTime``), as the
OpenAPI document's date-time format requires.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any

from dogbo_sim.fields import MAX_JSON_INT
from fastapi import FastAPI, Path, Query
from pydantic import AfterValidator, ConfigDict, Field

MAX_INT = MAX_JSON_INT
# The model config of every request body: unknown fields and non-finite floats are refused.
INPUT = ConfigDict(extra="forbid", allow_inf_nan=False)
IdPath = Annotated[int, Path(ge=1, le=MAX_INT, description="a positive id")]
OffsetQuery = Annotated[int, Query(ge=0, le=MAX_INT, description="rows to skip")]
Seed = Annotated[int, Field(ge=0, le=MAX_INT)]
Version = Annotated[int, Field(ge=1, le=MAX_INT)]


def _as_utc(value: datetime) -> datetime:
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


UtcDateTime = Annotated[datetime, AfterValidator(_as_utc)]

BOUND_KEYWORDS = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum", "multipleOf")


def integer_bounds_as_ints(node: Any) -> Any:
    """The OpenAPI document with every bound of an integer schema an integer, in place (and returned).

    FastAPI validates its document through a model whose ``minimum``/``maximum`` are floats, so ``size:
    Field(le=1_000_000)`` came out as ``1000000.0`` and 2**63 - 1 as ``9.223372036854776e+18`` (a bound no
    integer has). Every bound here is at most ``MAX_INT`` in size, which a double holds exactly, so turning it
    back is exact; one that is not a whole number, or is too big to have come through exactly, is an error.
    """
    if isinstance(node, dict):
        kind = node.get("type")
        if kind == "integer" or (isinstance(kind, list) and "integer" in kind and "number" not in kind):
            for key in BOUND_KEYWORDS:
                value = node.get(key)
                if isinstance(value, float):
                    if not value.is_integer() or abs(value) > MAX_INT + 1:
                        raise ValueError(f"integer schema bound {key}={value!r} is not an exact integer")
                    node[key] = int(value)
        for child in node.values():
            integer_bounds_as_ints(child)
    elif isinstance(node, list):
        for child in node:
            integer_bounds_as_ints(child)
    return node


def document_integer_bounds_as_ints(app: FastAPI) -> None:
    """Make the app's OpenAPI document state its integer bounds as integers (``integer_bounds_as_ints``)."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = integer_bounds_as_ints(FastAPI.openapi(app))
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]

