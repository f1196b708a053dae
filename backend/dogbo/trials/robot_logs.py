"""Robot logs: the CSV a robot-side runner uploads, read into the simulator's ``GaitLog``.

Columns (a header row naming them, any order; units SI):

| column | meaning |
|---|---|
| ``t`` | time, s, strictly increasing (any start) |
| ``com_x`` | CoM position along the boom circle, m |
| ``com_z`` | CoM height above the ground, m |
| ``pitch`` | trunk pitch, rad, forward lean positive |
| ``foot_z_left``, ``foot_z_right`` | foot heights above the ground, m |
| ``contact_left``, ``contact_right`` | optional: 1 while that foot is the stance foot, else 0 |

Without the contact columns, touch-downs come from the foot heights. 1 kHz is what the simulator writes;
the start and end windows of a step are 20 ms, so at least 200 Hz is needed, and at most 2 kHz is taken
(resample faster logs). Each column must lie in a physical range (``RANGES``); other columns are ignored.
The server also holds a log to its trial's length (``trials.scoring``): it may not run much longer than
the trial, and one that ends early must end in a fall.

A robot's own log (a ROS 2 bag, a MATLAB ``.mat`` file) is read through the study's log mapping into the
same columns and meets the same rules (``checked_log``); see ``dogbo.trials.log_formats``.
"""

from __future__ import annotations

import csv
import io
import math
from array import array
from collections.abc import Callable, Iterator
from typing import BinaryIO

import numpy as np
from dogbo_sim.gait import GaitLog

from dogbo.core.errors import invalid
from dogbo.core.limits import MAX_LOG_BYTES as MAX_BYTES  # the cap lives with the upload caps it sets

REQUIRED = ("t", "com_x", "com_z", "pitch", "foot_z_left", "foot_z_right")
CONTACTS = ("contact_left", "contact_right")
MIN_RATE_HZ = 200.0
MAX_RATE_HZ = 2000.0
# Physical ranges of each column (SI): a robot on a boom, on the ground, logged for minutes at most.
RANGES: dict[str, tuple[float, float]] = {
    "t": (-1e7, 1e7), "com_x": (-1e4, 1e4), "com_z": (-1.0, 5.0), "pitch": (-2 * math.pi, 2 * math.pi),
    "foot_z_left": (-1.0, 5.0), "foot_z_right": (-1.0, 5.0), "contact_left": (0.0, 1.0), "contact_right": (0.0, 1.0),
}


def _lines(data: bytes | BinaryIO) -> io.TextIOBase:
    """The log as text lines, read as it goes (an upload stays in its spool file)."""
    raw = io.BytesIO(data) if isinstance(data, bytes) else data
    check_size(raw)
    # utf-8-sig: a byte order mark at the start (Excel's "CSV UTF-8") is dropped, not read into the first name.
    return io.TextIOWrapper(raw, encoding="utf-8-sig", newline="")  # type: ignore[arg-type]


def parse_robot_log(data: bytes | BinaryIO, max_seconds: float | None = None) -> GaitLog:
    """The log's columns. ``max_seconds``: the longest span of time it may cover."""
    text = _lines(data)
    try:
        return _parse(csv.reader(text), max_seconds)
    except UnicodeDecodeError:
        raise invalid("robot log is not UTF-8 text; upload the CSV described in the API docs") from None
    finally:
        text.detach()  # leave the caller's file open


def _parse(reader: Iterator[list[str]], max_seconds: float | None) -> GaitLog:
    header = next(reader, None)
    if not header:
        raise invalid("robot log is empty; it needs a header row and samples")
    names = [h.strip() for h in header]
    missing = [c for c in REQUIRED if c not in names]
    if missing:
        raise invalid(f"robot log lacks the columns {', '.join(missing)} (header: {', '.join(names)})")
    has_contacts = all(c in names for c in CONTACTS)
    wanted = list(REQUIRED) + (list(CONTACTS) if has_contacts else [])
    pos = {c: names.index(c) for c in wanted}
    cols: dict[str, array] = {c: array("d") for c in wanted}
    lines = array("q")
    for line_no, row in enumerate(reader, start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(names):
            raise invalid(f"robot log line {line_no} has {len(row)} fields, the header has {len(names)} "
                          "(is the file truncated?)")
        for c in wanted:
            try:
                cols[c].append(float(row[pos[c]]))
            except ValueError:
                raise invalid(f"robot log line {line_no}, column {c}: {row[pos[c]].strip()!r} is not a "
                              "number") from None
        lines.append(line_no)
    return checked_log({c: np.frombuffer(v, dtype=np.float64) for c, v in cols.items()},
                       lambda i: f"line {lines[i]}", max_seconds)


def checked_log(cols: dict[str, np.ndarray], where: Callable[[int], str], max_seconds: float | None,
                hints: dict[str, str] | None = None, what: str = "robot log") -> GaitLog:
    """The one set of rules every log format meets (columns in SI, as ``REQUIRED`` and optionally ``CONTACTS``
    name them): finite, within ``RANGES``, time increasing, no longer than ``max_seconds``, at least 2
    samples at ``MIN_RATE_HZ`` to ``MAX_RATE_HZ``. ``where(i)`` names sample ``i`` in the file (a CSV line, a
    sample of a bag's time base); ``hints`` add to a column's out-of-range message (e.g. its unit).
    The first offending sample is reported, as reading the file in order would find it."""
    t = cols["t"]
    n = len(t)
    if n < 2:
        raise invalid(f"{what} has {n} samples; it needs at least 2")
    problems: list[tuple[int, int, str]] = []  # (sample, order within the sample, message)
    for order, (c, v) in enumerate(cols.items()):
        lo, hi = RANGES[c]
        bad = np.flatnonzero(~np.isfinite(v) | (v < lo) | (v > hi))
        if bad.size:
            i = int(bad[0])
            if not math.isfinite(v[i]):
                problems.append((i, order, f"{what} {where(i)}, column {c}: '{v[i]:g}' is not finite"))
            else:
                hint = (hints or {}).get(c)
                problems.append((i, order, f"{what} {where(i)}, column {c}: {v[i]:g} is outside its physical range "
                                           f"{lo:g} to {hi:g}" + (f" ({hint})" if hint else "")))
    late = len(cols)
    if (back := time_going_back(t, where, what)) is not None:
        problems.append((back[0], late, back[1]))
    if max_seconds is not None:
        over = np.flatnonzero(t - t[0] > max_seconds)
        if over.size:
            i = int(over[0])
            problems.append((i, late + 1, f"{what} covers more than {max_seconds:g} s ({where(i)} is at "
                                          f"{t[i] - t[0]:.1f} s from its start); a trial's log should hold that "
                                          "run only: cut it to the run"))
    if problems:
        raise invalid(min(problems)[2])
    check_rate(n, float(t[-1] - t[0]), what)
    contact = None
    if all(c in cols for c in CONTACTS):
        contact = tuple((cols[c] >= 0.5).astype(int).tolist() for c in CONTACTS)
    return GaitLog(t=t.tolist(), com_x=cols["com_x"].tolist(), com_z=cols["com_z"].tolist(),
                   pitch=cols["pitch"].tolist(), foot_z=(cols["foot_z_left"].tolist(), cols["foot_z_right"].tolist()),
                   contact=contact)


def time_going_back(t: np.ndarray, where: Callable[[int], str], what: str = "robot log") -> tuple[int, str] | None:
    """The first sample whose time does not increase, and what to say of it."""
    back = np.flatnonzero(np.diff(t) <= 0)
    if not back.size:
        return None
    i = int(back[0]) + 1
    return i, f"{what} time must increase: {where(i)} has t={t[i]:g} after t={t[i - 1]:g}"


def check_size(raw: BinaryIO) -> int:
    """The upload's size, refused past ``MAX_BYTES`` before it is read (every format has the same cap)."""
    raw.seek(0, io.SEEK_END)
    size = raw.tell()
    raw.seek(0)
    if size > MAX_BYTES:
        raise invalid(f"robot log is {size} bytes; the limit is {MAX_BYTES}")
    return size


def check_rate(samples: int, seconds: float, what: str = "robot log") -> None:
    """``samples`` over ``seconds`` within ``MIN_RATE_HZ`` to ``MAX_RATE_HZ``."""
    rate = (samples - 1) / seconds if seconds > 0 else math.inf
    if not MIN_RATE_HZ <= rate <= MAX_RATE_HZ:
        raise invalid(f"{what} is sampled at {rate:.0f} Hz; {MIN_RATE_HZ:.0f} to {MAX_RATE_HZ:.0f} Hz is needed "
                      "(resample it)")


def write_robot_log(log: GaitLog) -> bytes:
    """The CSV form of a run log (the stand-in robot uploads this)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    with_contacts = log.contact is not None
    w.writerow(list(REQUIRED) + (list(CONTACTS) if with_contacts else []))
    for i in range(len(log.t)):
        row = [f"{log.t[i]:.4f}", f"{log.com_x[i]:.5f}", f"{log.com_z[i]:.5f}", f"{log.pitch[i]:.5f}",
               f"{log.foot_z[0][i]:.5f}", f"{log.foot_z[1][i]:.5f}"]
        if with_contacts:
            row += [str(log.contact[0][i]), str(log.contact[1][i])]  # type: ignore[index]
        w.writerow(row)
    return out.getvalue().encode()
