"""Robot logs in the formats robots write, read into the scorer's ``GaitLog`` by one path.

The format comes from the file's first bytes, not its name: MCAP (``\\x89MCAP``), a SQLite3 bag
(``SQLite format 3``), MATLAB v5 (a ``MATLAB 5.0`` header) or v7.3 (a MATLAB header over an HDF5 file),
otherwise today's CSV (``robot_logs``). A bag or ``.mat`` file is read through the study's log mapping
(``mapping``; ``DEFAULT_MAPPING`` without one), resampled where its topics differ in time (``series``), and
meets the CSV's rules and messages (``robot_logs.checked_log``).
"""

from __future__ import annotations

import io
from typing import BinaryIO, Literal

from dogbo_sim.gait import GaitLog

from dogbo.trials.log_formats import bags, matfiles
from dogbo.trials.log_formats.mapping import DEFAULT_MAPPING, LogMapping
from dogbo.trials.log_formats.series import Extracted, to_gait_log
from dogbo.trials.robot_logs import check_size, parse_robot_log, write_robot_log

LogFormat = Literal["csv", "mcap", "sqlite3", "mat5", "mat73"]
FORMATS: tuple[str, ...] = ("csv", "mcap", "sqlite3", "mat5", "mat73")
# The suffix a stored log gets (the data directory keeps the upload as it came).
SUFFIXES: dict[str, str] = {"csv": ".csv", "mcap": ".mcap", "sqlite3": ".db3", "mat5": ".mat", "mat73": ".mat"}


def detect_format(head: bytes) -> LogFormat:
    """The format of a log from its first 520 bytes (or fewer, for a short file)."""
    if head.startswith(b"\x89MCAP"):
        return "mcap"
    if head.startswith(b"SQLite format 3\x00"):
        return "sqlite3"
    if head.startswith(matfiles.HDF5_SIGNATURE) or (head.startswith(b"MATLAB")
                                                    and head[512:520] == matfiles.HDF5_SIGNATURE):
        return "mat73"
    if head.startswith(b"MATLAB 5.0"):
        return "mat5"
    return "csv"


def _file(data: bytes | BinaryIO) -> BinaryIO:
    return io.BytesIO(data) if isinstance(data, bytes) else data


def sniff(data: bytes | BinaryIO) -> LogFormat:
    raw = _file(data)
    raw.seek(0)
    head = raw.read(520)
    raw.seek(0)
    return detect_format(head)


def extract(raw: BinaryIO, fmt: LogFormat, mapping: LogMapping) -> Extracted:
    """What the mapping finds in a bag or a ``.mat`` file."""
    if fmt in ("mcap", "sqlite3"):
        return bags.extract(raw, fmt, mapping)
    return matfiles.extract(raw, fmt, mapping)


def parse_log(data: bytes | BinaryIO, mapping: LogMapping | None = None,
              max_seconds: float | None = None) -> tuple[LogFormat, GaitLog]:
    """The log's format and columns; a 422 that says what to fix for anything the scorer cannot use."""
    raw = _file(data)
    fmt = sniff(raw)
    if fmt == "csv":
        return fmt, parse_robot_log(raw, max_seconds=max_seconds)
    check_size(raw)
    mapping = mapping or DEFAULT_MAPPING
    return fmt, to_gait_log(extract(raw, fmt, mapping), mapping, max_seconds)


def write_log(log: GaitLog, fmt: LogFormat) -> bytes:
    """A run log in ``fmt`` under ``DEFAULT_MAPPING`` (``dogbo sim --log``; the sample logs)."""
    if fmt == "csv":
        return write_robot_log(log)
    if fmt in ("mcap", "sqlite3"):
        return bags.write_bag(log, fmt)
    return matfiles.write_mat(log, fmt)
