"""Validated field types for pydantic models: the worker contract's, and the backend's schemas, use these so a
space name or a speed profile is checked by one rule everywhere."""

from __future__ import annotations

from typing import Annotated

from pydantic import AfterValidator

from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.spaces import get_space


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
