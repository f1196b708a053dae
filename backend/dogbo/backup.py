"""``dogbo backup`` and ``dogbo restore``: a data directory as one archive, and back.

A backup is consistent while the server runs: the database first, through SQLite's online backup API (one
step, so one snapshot, while writers go on), then the files. A file is always written before the row that
names it, so every file the copied database names is in the archive; a file written after the snapshot is
one the restored server makes again or keeps (a chunk's file is a pure function of its points), and one
deleted meanwhile (a cancelled grid's) is left out. Rows name files relative to the data directory
(``dogbo.core.files``), so the restored directory serves from anywhere.

The archive is a tar (gzip for a name ending in .gz or .tgz): ``dogbo.sqlite``, ``dogbo-backup.json`` (what
it holds) and the data folders (grids/, previews/, robot_logs/, neighbourhoods/), without temporaries.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import sqlite3
import tarfile
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from dogbo.core import files
from dogbo.core.config import DATABASE_FILE as DATABASE

MANIFEST = "dogbo-backup.json"
FORMAT = 1


class BackupError(Exception):
    """A backup or restore that cannot be made, with what to do."""


@dataclass(frozen=True)
class Summary:
    files: int  # data files, besides the database
    bytes: int  # the database and the files, as on disk
    archive_bytes: int
    seconds: float


def data_files(data_dir: Path) -> Iterator[Path]:
    """The data directory's files besides the database, in a stable order, without temporaries."""
    for folder in files.DATA_FOLDERS:
        root = data_dir / folder
        if root.is_dir():
            yield from (p for p in sorted(root.rglob("*")) if p.is_file() and not files.is_temporary(p))


class _Counting(io.RawIOBase):
    """A file read through, counting its bytes on a progress bar."""

    def __init__(self, raw: io.BufferedIOBase, bar: tqdm) -> None:
        self.raw, self.bar = raw, bar

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: bytearray | memoryview) -> int:  # type: ignore[override]
        n = self.raw.readinto(buffer)
        self.bar.update(n)
        return n


def _copy_database(source: Path, target: Path) -> None:
    """SQLite's online backup: one step (one read transaction), so a copy of one moment however the server
    writes meanwhile; then checked."""
    src = sqlite3.connect(f"file:{source}?mode=ro", uri=True)
    dst = sqlite3.connect(target)
    try:
        src.backup(dst)
        if (check := dst.execute("PRAGMA quick_check").fetchone()[0]) != "ok":
            raise BackupError(f"the copy of the database {source} does not check out ({check})")
        dst.execute("PRAGMA journal_mode=DELETE")  # one self-contained file in the archive
        schema = dst.execute("SELECT version_num FROM alembic_version").fetchone()
    finally:
        src.close()
        dst.close()
    if schema is None:
        raise BackupError(f"{source} has no schema version: it is not a DoG-BO database")


def backup(data_dir: Path, archive: Path, progress: bool = True) -> Summary:
    """Write the data directory's database and files into ``archive`` (whole, or not at all)."""
    started = time.perf_counter()
    database = data_dir / DATABASE
    if not database.is_file():
        raise BackupError(f"there is no DoG-BO database in {data_dir.resolve()} (a data directory holds "
                          f"{DATABASE}); choose it with --data-dir or DOGBO_DATA_DIR")
    archive.parent.mkdir(parents=True, exist_ok=True)
    gzip = archive.name.endswith((".gz", ".tgz"))
    # The database's copy is made beside the archive: the data directory's disk may be the full one.
    with tempfile.TemporaryDirectory(dir=archive.parent, prefix=".dogbo-backup-") as scratch:
        copy = Path(scratch) / DATABASE
        _copy_database(database, copy)
        sizes = {}
        for path in data_files(data_dir):
            with contextlib.suppress(FileNotFoundError):  # gone since: a cancelled grid's files are deleted
                sizes[path] = path.stat().st_size
        total = copy.stat().st_size + sum(sizes.values())
        with (tqdm(total=total, unit="B", unit_scale=True, desc="backup", disable=not progress) as bar,
              files.written_whole(archive) as tmp,
              tarfile.open(tmp, "w:gz", compresslevel=6) if gzip else tarfile.open(tmp, "w") as tar):
            stored, count = _add_file(tar, copy, DATABASE, bar) or 0, 0
            for path, size in sizes.items():
                added = _add_file(tar, path, path.relative_to(data_dir).as_posix(), bar)
                if added is None:
                    bar.update(size)
                    continue
                stored, count = stored + added, count + 1
            manifest = {"format": FORMAT, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                        "source": str(data_dir.resolve()), "files": count, "bytes": stored}
            _add_bytes(tar, MANIFEST, json.dumps(manifest, indent=1).encode())
    return Summary(files=count, bytes=stored, archive_bytes=archive.stat().st_size,
                   seconds=time.perf_counter() - started)


def _add_bytes(tar: tarfile.TarFile, name: str, data: bytes) -> None:
    info = tarfile.TarInfo(name)
    info.size, info.mtime, info.mode = len(data), int(time.time()), 0o644
    tar.addfile(info, io.BytesIO(data))


def _add_file(tar: tarfile.TarFile, path: Path, name: str, bar: tqdm) -> int | None:
    """Add one file as it is now (a file replaced meanwhile is read whole, the old one); its size, or None when
    it is gone."""
    try:
        f = path.open("rb")
    except FileNotFoundError:
        return None
    with f:
        info = tar.gettarinfo(fileobj=f, arcname=name)
        info.uid = info.gid = 0
        info.uname = info.gname = ""
        tar.addfile(info, _Counting(f, bar))  # type: ignore[arg-type]
    return info.size


def _allowed(name: str) -> bool:
    parts = Path(name).parts
    return name in (DATABASE, MANIFEST) or (len(parts) > 1 and parts[0] in files.DATA_FOLDERS)


def restore(archive: Path, data_dir: Path, force: bool = False, progress: bool = True) -> Summary:
    """Unpack a backup into ``data_dir``: an empty or new folder, or (``force``) one whose contents it replaces.
    The archive is unpacked and checked beside it first, so a bad archive leaves ``data_dir`` as it was."""
    started = time.perf_counter()
    if not archive.is_file():
        raise BackupError(f"there is no backup {archive}")
    if data_dir.exists() and not data_dir.is_dir():
        raise BackupError(f"{data_dir} is a file, not a data directory")
    if data_dir.is_dir() and any(data_dir.iterdir()) and not force:
        raise BackupError(f"{data_dir.resolve()} is not empty: restore into a new or empty folder, or pass --force "
                          "to replace what is there (stop the server that uses it first)")
    data_dir.parent.mkdir(parents=True, exist_ok=True)
    try:
        tar = tarfile.open(archive, "r:*")  # noqa: SIM115 - closed by the with below
    except (tarfile.TarError, OSError) as exc:
        raise BackupError(f"{archive} is not a backup of 'dogbo backup' ({exc})") from None
    with tar, tempfile.TemporaryDirectory(dir=data_dir.parent, prefix=f".{data_dir.name}.restore-") as scratch:
        members = tar.getmembers()
        names = {m.name for m in members}
        if MANIFEST not in names or DATABASE not in names:
            raise BackupError(f"{archive} is not a backup of 'dogbo backup' (it lacks {MANIFEST} or {DATABASE})")
        strange = sorted(m.name for m in members if not _allowed(m.name) or not (m.isfile() or m.isdir()))
        if strange:
            raise BackupError(f"{archive} holds what a backup does not: {', '.join(strange[:5])}")
        staging = Path(scratch) / "data"
        staging.mkdir()
        total = sum(m.size for m in members if m.isfile())
        with tqdm(total=total, unit="B", unit_scale=True, desc="restore", disable=not progress) as bar:
            for member in members:
                tar.extract(member, staging, filter="data")
                bar.update(member.size if member.isfile() else 0)
        manifest = json.loads((staging / MANIFEST).read_text())
        if manifest.get("format") != FORMAT:
            raise BackupError(f"{archive} is a backup of format {manifest.get('format')}; this version reads {FORMAT}")
        (staging / MANIFEST).unlink()
        count = sum(1 for m in members if m.isfile() and m.name not in (DATABASE, MANIFEST))
        check = sqlite3.connect(staging / DATABASE)
        try:
            result = check.execute("PRAGMA quick_check").fetchone()[0]
        finally:
            check.close()
        if result != "ok":
            raise BackupError(f"the database in {archive} does not check out ({result})")
        _replace_contents(data_dir, staging)
    return Summary(files=count, bytes=total, archive_bytes=archive.stat().st_size,
                   seconds=time.perf_counter() - started)


def _replace_contents(data_dir: Path, staging: Path) -> None:
    """Everything in ``data_dir`` goes (an old database's -wal file beside the restored one would corrupt it),
    then the restored files move in."""
    data_dir.mkdir(exist_ok=True)
    for old in list(data_dir.iterdir()):
        if old.is_dir() and not old.is_symlink():
            shutil.rmtree(old)
        else:
            old.unlink()
    for new in staging.iterdir():
        os.replace(new, data_dir / new.name)
