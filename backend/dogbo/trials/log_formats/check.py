"""A log mapping tried on a sample log: what it found, what is missing, and whether the scorer takes the log."""

from __future__ import annotations

from typing import BinaryIO

import numpy as np
from pydantic import BaseModel, Field

from dogbo.core.errors import ServiceError
from dogbo.trials.log_formats import extract, sniff
from dogbo.trials.log_formats.mapping import LogMapping
from dogbo.trials.log_formats.series import in_si, to_gait_log
from dogbo.trials.robot_logs import check_size, parse_robot_log


class ColumnFound(BaseModel):
    column: str
    source: str = Field(description="the topic and field, or the variable, it was read from")
    samples: int
    min: float = Field(description="its least value in the scorer's unit (s, m, rad; a contact 0 or 1)")
    max: float


class ColumnMissing(BaseModel):
    column: str
    problem: str = Field(description="why it was not found, and what to fix")


class LogCheck(BaseModel):
    """What a log mapping finds in a sample log."""

    format: str = Field(description="csv | mcap | sqlite3 | mat5 | mat73, from the file's first bytes")
    ok: bool = Field(description="every column found and the log passes the scorer's rules")
    found: list[ColumnFound] = []
    missing: list[ColumnMissing] = []
    available: list[str] = Field([], description="the file's topics (with their types) or variables")
    samples: int | None = Field(None, description="the scorer's samples (a bag: on its 1 kHz base)")
    seconds: float | None = None
    error: str | None = Field(None, description="what the scorer refuses in it (the message an upload would get)")


def check_log(data: BinaryIO, mapping: LogMapping) -> LogCheck:
    fmt = sniff(data)
    report = LogCheck(format=fmt, ok=False)
    try:
        check_size(data)
        if fmt != "csv":  # a CSV has the project's own columns: the mapping does not apply
            found = extract(data, fmt, mapping)
            channels = mapping.channels()
            report.available = found.available
            for column, s in found.series.items():
                v = in_si(channels[column], s.values)
                report.found.append(ColumnFound(column=column, source=s.source, samples=len(v),
                                                min=float(np.min(v)) if len(v) else 0.0,
                                                max=float(np.max(v)) if len(v) else 0.0))
            report.missing = [ColumnMissing(column=c, problem=p) for c, p in found.missing.items()]
            log = to_gait_log(found, mapping, None)
        else:
            log = parse_robot_log(data)
    except ServiceError as exc:
        report.error = exc.message
        return report
    report.ok = True
    report.samples = len(log.t)
    report.seconds = log.t[-1] - log.t[0]
    return report
