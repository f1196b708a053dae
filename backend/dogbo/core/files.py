"""The files of the data directory: how rows name them, how one is written, and what a full disk is.

A row names a file by its path relative to the data directory (``stored``), and code reads it through
``resolve``, so a data directory is self-contained: moved, copied, restored from a backup or served from
another working folder, it works as it did. The data directory is the folder of the SQLite file
(``Settings.database_path``), so a session knows it (``data_dir_of``).

A file is written whole or not at all (``written_whole``): to a unique hidden temporary beside it, then moved
into place; on any failure (a full disk) the temporary is removed, so nothing half-written stays behind to
keep the disk full.
"""

from __future__ import annotations

import errno
import logging
import os
import shutil
import sqlite3
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy.orm import Session

log = logging.getLogger(__name__)

# The data directory's folders of files (beside the SQLite file); every stored path is inside one of them.
DATA_FOLDERS = ("grids", "previews", "robot_logs", "neighbourhoods")
TEMP_MARK = ".part"
# Temporaries of earlier versions: grids' "points.<pid>.<thread>.tmp.npy", previews' "trial_3.tmp".
_OLD_TEMPORARIES = ("*.tmp.npy", "*.tmp.npz", "*.tmp")
FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT})


# -- paths in rows ---------------------------------------------------------------------------------------
def stored(data_dir: Path, path: Path) -> str:
    """How a row names ``path``, a file inside the data directory: relative to it, with ``/``."""
    try:
        return Path(path).relative_to(data_dir).as_posix()
    except ValueError:
        return Path(path).resolve().relative_to(Path(data_dir).resolve()).as_posix()


def resolve(data_dir: Path, name: str) -> Path:
    """The file a row names (``stored``); an absolute name, which no row has once migrated, as it is."""
    path = Path(name)
    return path if path.is_absolute() else Path(data_dir) / path


def data_dir_of(session: Session) -> Path:
    """The data directory of a session's database: the folder its SQLite file lies in."""
    database = session.get_bind().url.database
    if not database:
        raise ValueError("the session's database is not a file, so it has no data directory")
    return Path(database).parent


def resolve_in(session: Session, name: str) -> Path:
    """``resolve`` in the data directory of the session's database."""
    return resolve(data_dir_of(session), name)


# -- writing -----------------------------------------------------------------------------------------------
def temporary_for(path: Path) -> Path:
    """A unique hidden temporary beside ``path`` (two writers never share one), with its suffix (numpy adds one
    otherwise); its folder is made."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return path.with_name(f".{path.stem}.{uuid.uuid4().hex}{TEMP_MARK}{path.suffix}")


@contextmanager
def written_whole(path: Path) -> Iterator[Path]:
    """Write the file to the path this yields: on success it replaces ``path`` at once (a reader sees the old
    file or the whole new one), on any failure it is removed and the error goes on."""
    tmp = temporary_for(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def is_temporary(path: Path) -> bool:
    """A temporary of ``written_whole`` (or of an earlier version), not a file of the service."""
    return (path.name.startswith(".") and TEMP_MARK in path.name) or any(path.match(p) for p in _OLD_TEMPORARIES)


def remove_temporaries(data_dir: Path) -> int:
    """Remove the temporaries a crash (or an older version on a full disk) left in the data directory's folders;
    returns how many. Only while nothing writes there (the server's start)."""
    removed = 0
    for folder in DATA_FOLDERS:
        for path in (Path(data_dir) / folder).rglob("*"):
            if path.is_file() and is_temporary(path):
                path.unlink(missing_ok=True)
                removed += 1
    if removed:
        log.warning("removed %d unfinished temporary files from %s", removed, data_dir)
    return removed


# -- a full disk -------------------------------------------------------------------------------------------
def is_disk_full(exc: BaseException | None) -> bool:
    """Whether ``exc`` comes of a full disk (or quota): an OSError ENOSPC or EDQUOT, or SQLite's "database or
    disk is full" (SQLITE_FULL), also wrapped by SQLAlchemy or raised while handling one."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, OSError) and exc.errno in FULL_ERRNOS:
            return True
        if isinstance(exc, sqlite3.Error) and (getattr(exc, "sqlite_errorcode", None) == sqlite3.SQLITE_FULL
                                               or "database or disk is full" in str(exc)):
            return True
        orig = getattr(exc, "orig", None)  # SQLAlchemy's DBAPIError wraps the driver's error
        context = None if exc.__suppress_context__ else exc.__context__
        exc = orig if isinstance(orig, BaseException) else (exc.__cause__ or context)
    return False


def disk_full_message(data_dir: Path) -> str:
    """What a request that met a full disk is told: what happened, and what to do."""
    where = Path(data_dir).resolve()
    try:
        free = f"{shutil.disk_usage(where).free / 1e6:.1f} MB free"
    except OSError:
        free = "its free space unknown"
    return (f"the disk of the data directory is full ({where}: {free}); nothing of this request was stored. "
            "Free space on that disk (delete files that are not the service's, or move the data directory to a "
            "bigger disk with 'dogbo backup' and 'dogbo restore'), then send it again")


def failure_reason(exc: BaseException, what: str) -> str:
    """A build's reason for failing on a file it could not write (what the grid or job shows)."""
    if is_disk_full(exc):
        return (f"{what} could not be written: the disk of the data directory is full ({exc}); free space on it, "
                "then retry")
    return f"{what} could not be written: {type(exc).__name__}: {exc}"
