"""What a format reader hands on: each mapped column as raw samples, then one ``GaitLog`` through the rules.

A bag's topics arrive at their own times, so they are resampled onto one time base: linear interpolation
onto a uniform 1 kHz base (the simulator's rate) spanning the time all mapped topics cover (the latest first
sample to the earliest last one); the contacts, being on/off, by zero-order hold (the last sample at or
before each base time). A ``.mat`` file's columns share its time variable and are taken as they are.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from dogbo_sim.gait import GaitLog

from dogbo.core.errors import invalid
from dogbo.trials.log_formats.mapping import Channel, LogMapping
from dogbo.trials.robot_logs import CONTACTS, REQUIRED, check_rate, checked_log, time_going_back

BASE_HZ = 1000.0
_SAME_TIME = 1e-6
_HINTS = {"rad": "is it logged in degrees? then set its unit to deg", "m": "is it logged in mm? then set its "
          "unit to mm", "deg": "is it logged in radians? then set its unit to rad"}


@dataclass
class Series:
    """One column's samples as read, in the log's own unit, and when they were taken (s)."""

    t: np.ndarray
    values: np.ndarray
    source: str  # where it came from, for messages: "/atrias/odom pose.pose.position.x" or "atrias.com_x"
    rate_group: str  # what was sampled together (a topic, a .mat file's time variable)


@dataclass
class Extracted:
    """What a reader found of the mapping in one file: the columns it read, and why the others are missing."""

    format: str
    series: dict[str, Series] = field(default_factory=dict)
    missing: dict[str, str] = field(default_factory=dict)  # column -> what to fix
    available: list[str] = field(default_factory=list)  # the file's topics or variables, for the report

    def first_problem(self) -> str | None:
        needed = [c for c in REQUIRED if c != "t"]
        for column in (*needed, *CONTACTS):
            if column in self.missing:
                return self.missing[column]
        return None


def in_si(channel: Channel, values: np.ndarray) -> np.ndarray:
    """A column in the scorer's unit and sign; a contact as 0/1 (a force above its threshold, a flag not 0)."""
    if channel.unit == "N":
        return (values * channel.sign > float(channel.threshold or 0.0)).astype(np.float64)
    if channel.unit == "1":
        return (values != 0).astype(np.float64)
    return values * channel.factor


def to_gait_log(found: Extracted, mapping: LogMapping, max_seconds: float | None) -> GaitLog:
    """The columns on one time base, checked by the CSV's rules (``robot_logs.checked_log``)."""
    if (problem := found.first_problem()) is not None:
        raise invalid(problem)
    channels = mapping.channels()
    series = {c: s for c, s in found.series.items() if c != "t"}
    groups: dict[str, Series] = {}
    for s in series.values():
        groups.setdefault(s.rate_group, s)
    for group, s in groups.items():
        what = f"robot log {group}"
        if (back := time_going_back(s.t, lambda i: f"sample {i}", what)) is not None:
            raise invalid(back[1])
        if len(s.t) < 2:
            raise invalid(f"{what} has {len(s.t)} samples; it needs at least 2")
        check_rate(len(s.t), float(s.t[-1] - s.t[0]), what)
    shared = len(groups) == 1
    if shared:  # one time base already (a .mat file, or a bag of one topic): no resampling
        base = next(iter(groups.values())).t
    else:
        start = max(float(s.t[0]) for s in series.values())
        end = min(float(s.t[-1]) for s in series.values())
        if end <= start:
            raise invalid("robot log's mapped topics do not overlap in time: "
                          + ", ".join(f"{s.source} {s.t[0]:.3f}-{s.t[-1]:.3f} s" for s in series.values()))
        base = start + np.arange(int(np.floor((end - start) * BASE_HZ + 1e-9)) + 1) / BASE_HZ
    cols: dict[str, np.ndarray] = {"t": base}
    for column, s in series.items():
        if shared:
            raw = s.values
        elif column in CONTACTS:
            # A sample within a microsecond of a base time counts as at it (stamps in ns, the base in float s).
            at = np.searchsorted(s.t, base + _SAME_TIME, side="right") - 1
            raw = s.values[np.clip(at, 0, len(s.t) - 1)]
        else:
            raw = np.interp(base, s.t, s.values)
        cols[column] = in_si(channels[column], raw)
    hints = {c: f"{s.source} read in {channels[c].unit}" + (f"; {_HINTS[channels[c].unit]}"
                                                             if channels[c].unit in _HINTS else "")
             for c, s in series.items()}
    t0 = float(base[0])
    return checked_log(cols, lambda i: f"at {base[i] - t0:.3f} s", max_seconds, hints)
