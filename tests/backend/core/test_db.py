"""The schema comes only from Alembic: upgrade from empty, downgrade, upgrade again."""

from __future__ import annotations

import sqlite3

import dogbo.models  # noqa: F401  (registers every table)
from dogbo.core.db import Base, downgrade, upgrade


def tables(path) -> set[str]:
    with sqlite3.connect(path) as db:
        return {r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type='table'")} - {"alembic_version"}


def test_upgrade_downgrade_upgrade(tmp_path):
    path = tmp_path / "m.sqlite"
    url = f"sqlite:///{path}"
    upgrade(url)
    assert tables(path) == set(Base.metadata.tables)
    downgrade(url, "base")
    assert tables(path) == set()
    upgrade(url)
    assert tables(path) == set(Base.metadata.tables)


def test_migrated_schema_matches_the_models(tmp_path):
    from alembic.autogenerate import compare_metadata
    from alembic.migration import MigrationContext
    from sqlalchemy import create_engine

    url = f"sqlite:///{tmp_path / 'm.sqlite'}"
    upgrade(url)
    with create_engine(url).connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == []
