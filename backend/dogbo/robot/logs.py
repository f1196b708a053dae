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
the start and end windows of a step are 20 ms, so at least 200 Hz is needed.
"""

from __future__ import annotations

import csv
import io
import math

from dogbo_sim.gait import GaitLog

from dogbo.core.errors import invalid

REQUIRED = ("t", "com_x", "com_z", "pitch", "foot_z_left", "foot_z_right")
CONTACTS = ("contact_left", "contact_right")
MAX_BYTES = 64 * 1024 * 1024
MIN_RATE_HZ = 200.0


def parse_robot_log(data: bytes) -> GaitLog:
    if len(data) > MAX_BYTES:
        raise invalid(f"robot log is {len(data)} bytes; the limit is {MAX_BYTES}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise invalid("robot log is not UTF-8 text; upload the CSV described in the API docs") from None
    reader = csv.reader(io.StringIO(text))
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
    cols: dict[str, list[float]] = {c: [] for c in wanted}
    for line_no, row in enumerate(reader, start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(names):
            raise invalid(f"robot log line {line_no} has {len(row)} fields, the header has {len(names)} "
                          "(is the file truncated?)")
        for c in wanted:
            cell = row[pos[c]].strip()
            try:
                value = float(cell)
            except ValueError:
                raise invalid(f"robot log line {line_no}, column {c}: {cell!r} is not a number") from None
            if not math.isfinite(value):
                raise invalid(f"robot log line {line_no}, column {c}: {cell!r} is not finite")
            cols[c].append(value)
    n = len(cols["t"])
    if n < 2:
        raise invalid(f"robot log has {n} samples; it needs at least 2")
    t = cols["t"]
    for i in range(1, n):
        if t[i] <= t[i - 1]:
            raise invalid(f"robot log time must increase: line {i + 2} has t={t[i]} after t={t[i - 1]}")
    rate = (n - 1) / (t[-1] - t[0])
    if rate < MIN_RATE_HZ:
        raise invalid(f"robot log is sampled at {rate:.0f} Hz; at least {MIN_RATE_HZ:.0f} Hz is needed")
    contact = None
    if has_contacts:
        contact = tuple([1 if v >= 0.5 else 0 for v in cols[c]] for c in CONTACTS)
    return GaitLog(t=t, com_x=cols["com_x"], com_z=cols["com_z"], pitch=cols["pitch"],
                   foot_z=(cols["foot_z_left"], cols["foot_z_right"]), contact=contact)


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
