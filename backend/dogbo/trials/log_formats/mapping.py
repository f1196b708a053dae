"""A study's log mapping: where each column of the scorer's ``GaitLog`` is in the robot's own log.

A lab describes its robot once: for each column (``robot_logs.REQUIRED``, and optionally the contacts) the
bag topic and message field, or the MATLAB variable, that holds it, with its unit and sign. The same
mapping serves a bag and a ``.mat`` file, so a channel may name both a ``topic``/``field`` and a ``variable``.

- a bag's field is a dotted path into the message, with ``[i]`` for an array element
  (``data[0]`` of a ``Float64MultiArray``) and ``[name]`` for a ``JointState`` entry by joint name
  (``position[left_knee]``); a quaternion (``pose.pose.orientation``) is read as its pitch, the rotation
  about y, forward lean positive;
- a MATLAB variable is a dotted path through structs (``atrias.pitch``), with ``column`` for one column of
  a matrix (0-based);
- a bag's time comes from each message's ``header.stamp``, or the bag's own timestamp where the message
  has no header, counted from the bag's first message (so the mapped topics must share one clock); a
  ``.mat`` file needs the ``t`` channel;
- a contact is a flag (``unit: "1"``: 1 or true while the foot is on the ground) or a force (``unit: "N"``
  with ``threshold``: on the ground while the force exceeds it).

Without a mapping of its own a study uses ``DEFAULT_MAPPING``: what ``dogbo sim --log`` writes.
"""

from __future__ import annotations

import math
import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from dogbo.core.bounds import INPUT
from dogbo.trials.robot_logs import CONTACTS, REQUIRED

Unit = Literal["s", "ms", "us", "ns", "m", "cm", "mm", "rad", "deg", "1", "N"]
# Each unit's factor to the scorer's SI unit, and which columns may use it.
FACTORS: dict[str, float] = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9, "m": 1.0, "cm": 1e-2, "mm": 1e-3,
                             "rad": 1.0, "deg": math.pi / 180, "1": 1.0, "N": 1.0}
KIND_UNITS: dict[str, tuple[str, ...]] = {"time": ("s", "ms", "us", "ns"), "length": ("m", "cm", "mm"),
                                          "angle": ("rad", "deg"), "contact": ("1", "N")}
COLUMN_KIND = {"t": "time", "com_x": "length", "com_z": "length", "pitch": "angle", "foot_z_left": "length",
               "foot_z_right": "length", "contact_left": "contact", "contact_right": "contact"}
_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[[^\[\]]+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[[^\[\]]+\])?)*$")


class Channel(BaseModel):
    """Where one column is, in a bag (``topic`` and ``field``) and/or a ``.mat`` file (``variable``)."""

    model_config = INPUT
    topic: str | None = Field(None, max_length=200, description="a bag's topic, e.g. /atrias/odom")
    field: str | None = Field(None, max_length=200, description="the message's field, e.g. pose.pose.position.x, "
                              "data[0], position[left_knee]; a quaternion is read as its pitch")
    variable: str | None = Field(None, max_length=200, description="a MATLAB variable, e.g. atrias.com_x")
    column: int | None = Field(None, ge=0, le=10_000, description="the variable's column, if it is a matrix")
    unit: Unit = Field(description="s, ms, us, ns | m, cm, mm | rad, deg | 1 (a contact flag), N (a force)")
    sign: Literal[1, -1] = Field(1, description="-1 flips it (e.g. pitch logged with backward lean positive)")
    threshold: float | None = Field(None, ge=0, le=1e5, description="a force contact: on the ground above this, N")

    @model_validator(mode="after")
    def _paths(self) -> Channel:
        if (self.topic is None) != (self.field is None):
            raise ValueError("a bag channel names both topic and field")
        for name in ("field", "variable"):
            value = getattr(self, name)
            if value is not None and not _PATH.match(value):
                raise ValueError(f"{name} {value!r} is not a dotted path (name.name[index])")
        if self.unit == "N" and self.threshold is None:
            raise ValueError("a force contact (unit N) needs the threshold above which the foot is on the ground")
        return self

    @property
    def factor(self) -> float:
        return FACTORS[self.unit] * self.sign


class LogMapping(BaseModel):
    """Each column's channel: ``t`` for ``.mat`` files (a bag's time is its stamps), the required columns, and
    the contacts (both or neither; without them touch-downs come from the foot heights)."""

    model_config = ConfigDict(extra="forbid")
    t: Channel | None = None
    com_x: Channel
    com_z: Channel
    pitch: Channel
    foot_z_left: Channel
    foot_z_right: Channel
    contact_left: Channel | None = None
    contact_right: Channel | None = None

    @model_validator(mode="after")
    def _units(self) -> LogMapping:
        for name, channel in self.channels().items():
            allowed = KIND_UNITS[COLUMN_KIND[name]]
            if channel.unit not in allowed:
                raise ValueError(f"{name} is a {COLUMN_KIND[name]}: its unit is one of {', '.join(allowed)}, "
                                 f"not {channel.unit}")
        if (self.contact_left is None) != (self.contact_right is None):
            raise ValueError("map both contacts (contact_left and contact_right) or neither")
        if self.t is not None and self.t.topic is not None:
            raise ValueError("t is a MATLAB variable; a bag's time is its messages' stamps")
        return self

    def channels(self) -> dict[str, Channel]:
        """The mapped columns in the scorer's order."""
        return {c: ch for c in ("t", *REQUIRED, *CONTACTS) if (ch := getattr(self, c)) is not None}


def _default() -> LogMapping:
    def ch(topic: str | None, field: str | None, name: str, unit: str) -> dict:
        return {"topic": topic, "field": field, "variable": f"atrias.{name}", "unit": unit}

    odom = "/atrias/odom"
    return LogMapping.model_validate({
        "t": ch(None, None, "t", "s"),
        "com_x": ch(odom, "pose.pose.position.x", "com_x", "m"),
        "com_z": ch(odom, "pose.pose.position.z", "com_z", "m"),
        "pitch": ch(odom, "pose.pose.orientation", "pitch", "rad"),
        "foot_z_left": ch("/atrias/feet", "data[0]", "foot_z_left", "m"),
        "foot_z_right": ch("/atrias/feet", "data[1]", "foot_z_right", "m"),
        "contact_left": ch("/atrias/contact/left", "data", "contact_left", "1"),
        "contact_right": ch("/atrias/contact/right", "data", "contact_right", "1"),
    })


# What `dogbo sim --log` writes (and a study without a mapping of its own reads).
DEFAULT_MAPPING = _default()


def study_mapping(stored: dict | None) -> LogMapping:
    """A study's mapping as its row keeps it (JSON), or the default for a study without one."""
    return DEFAULT_MAPPING if stored is None else LogMapping.model_validate(stored)
