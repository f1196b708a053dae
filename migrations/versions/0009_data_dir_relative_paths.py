"""file paths relative to the data directory; grids.error (why a grid whose files could not be written failed)

Rows named their files as the server was given them: absolute, or relative to the folder the server was
started from (``make serve``'s ./data), so a data directory served from another folder, moved or restored
answered 500. From here on a row names a file relative to the data directory (``dogbo.core.files``), and this
migration rewrites the rows there are: an absolute path inside the data directory, or one relative to the
folder the migration runs from (the server's), becomes relative to the data directory; any other (the data
directory was moved before this ran) keeps its part from the data directory's folder on (grids/,
previews/, robot_logs/). The data directory is the folder of the SQLite file being migrated.

Revision ID: 0009
Revises: 0008
"""

from __future__ import annotations

import logging
from pathlib import Path, PurePath

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"
branch_labels = None
depends_on = None

log = logging.getLogger("alembic.runtime.migration")
# Every file column; the folders of the data directory they name files in (as of this revision).
COLUMNS = (("grids", "path"), ("grid_chunks", "path"), ("trials", "preview_path"), ("trials", "log_path"),
           ("trials", "replay_path"))
FOLDERS = ("grids", "previews", "robot_logs", "neighbourhoods")


def _data_dir() -> Path:
    return Path(op.get_bind().engine.url.database).resolve().parent


def relative_name(name: str, data_dir: Path, cwd: Path) -> str | None:
    """``name`` (absolute, or relative to ``cwd``) relative to ``data_dir``; None when it names no file there."""
    path = PurePath(name)
    try:
        return (Path(path) if path.is_absolute() else cwd / path).resolve().relative_to(data_dir).as_posix()
    except ValueError:
        pass
    parts = path.parts
    for i in range(len(parts) - 2, -1, -1):  # from the last data folder on (a data directory moved before this)
        if parts[i] in FOLDERS:
            return PurePath(*parts[i:]).as_posix()
    return None


def _rewrite(convert) -> None:  # type: ignore[no-untyped-def]
    bind = op.get_bind()
    for table, column in COLUMNS:
        rows = bind.execute(sa.text(f"SELECT id, {column} FROM {table} WHERE {column} IS NOT NULL")).all()
        changed = []
        for ident, name in rows:
            new = convert(name)
            if new is None:
                log.warning("%s %s: %s=%r names no file of the data directory; left as it is", table, ident, column,
                            name)
            elif new != name:
                changed.append({"id": ident, "name": new})
        if changed:
            bind.execute(sa.text(f"UPDATE {table} SET {column} = :name WHERE id = :id"), changed)


def upgrade() -> None:
    with op.batch_alter_table("grids") as batch:
        batch.add_column(sa.Column("error", sa.Text(), nullable=True))
    data_dir, cwd = _data_dir(), Path.cwd()
    _rewrite(lambda name: relative_name(name, data_dir, cwd))


def downgrade() -> None:
    # The code before this revision reads a row's path as it is: absolute paths in the data directory.
    data_dir = _data_dir()
    _rewrite(lambda name: name if PurePath(name).is_absolute() else str(data_dir / name))
    with op.batch_alter_table("grids") as batch:
        batch.drop_column("error")
