"""Validated field types for pydantic models: the worker contract's, and the backend's schemas, use these so a
space name or a speed profile is checked by one rule everywhere."""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator, Field

from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.spaces import get_space

TICK_SECONDS = 0.001
"""The simulator's control tick (``simulation.DT``, 1 kHz): the shortest run that gives a result is one tick
(``round(seconds / DT)`` ticks are run; a run of none has a one-sample log, which nothing can score)."""

MAX_JSON_INT = 2**53 - 1
"""The largest integer every JSON reader holds exactly (RFC 8259 section 6; JavaScript's
``Number.MAX_SAFE_INTEGER``, so the web UI too): the bound of every id, version and seed. It is also exact as
a double, so the OpenAPI document states it exactly, and a version one above it still fits SQLite's 64 bits."""


def _known_space(name: str) -> str:
    get_space(name)  # raises, naming the known spaces
    return name


def _valid_profile(text: str) -> str:
    SpeedProfile.parse(text)  # raises, saying what is malformed
    return text


SpaceName = Annotated[str, AfterValidator(_known_space)]
"""A controller space's name, e.g. raibert5d (``dogbo_sim.spaces.SPACES``)."""

ProfileText = Annotated[str, AfterValidator(_valid_profile)]
"""A speed profile as written: a named one (``paper5d``), ``0.4x15,1.0x15`` or a constant ``0.5``."""

Seconds = Annotated[float, Field(ge=TICK_SECONDS, description=f"simulated seconds, at least {TICK_SECONDS:g} "
                                 "(one control tick)")]
"""A run's length in simulated seconds: at least one control tick. Each model adds its own maximum."""

