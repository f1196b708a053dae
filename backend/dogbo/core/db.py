"""SQLite through SQLAlchemy 2: WAL mode, a busy timeout, foreign keys on; schema only through Alembic."""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from enum import StrEnum
from pathlib import Path

from sqlalchemy import Engine, Enum, create_engine, event
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker

log = logging.getLogger(__name__)
MIGRATIONS_DIR = Path(__file__).resolve().parents[3] / "migrations"
BUSY_TIMEOUT_MS = 10_000


class Base(DeclarativeBase):
    pass


def status_type(enum: type[StrEnum]) -> Enum:
    """A status column's type: the enum's values as VARCHAR(16) (no CHECK constraint: the schema is the migrations'),
    read back as members of ``enum``."""
    return Enum(enum, native_enum=False, create_constraint=False, length=16,
                values_callable=lambda e: [m.value for m in e])


def utcnow() -> datetime:
    return datetime.now(UTC).replace(tzinfo=None)


READER_CACHE_KIB = 256
HELD_SAMPLES = 10_000
# A write that must not wait (one run on the event loop) gives another process's lock this long.
QUICK_BUSY_TIMEOUT_MS = 20


class WriteBusyError(Exception):
    """A write that was not to wait found the write lock taken (by this process or another): nothing was done."""

    def __init__(self, message: str, this_process: bool = False) -> None:
        super().__init__(message)
        self.this_process = this_process  # held by another thread of this server, not by another process


def make_engine(url: str, writer: bool = False, busy_timeout_ms: int = BUSY_TIMEOUT_MS,
                autocheckpoint: bool = True) -> Engine:
    """An engine on the SQLite file. A ``writer`` engine opens every transaction with BEGIN IMMEDIATE: it
    takes the write lock up front (waiting up to the busy timeout), so a transaction that read first can
    never fail on upgrading to a write ("database is locked"), which is what deferred transactions do
    under concurrent writers; a BEGIN that times out raises ``WriteBusyError``. Without ``autocheckpoint`` no
    commit copies the WAL back into the database file (``Database.checkpoint`` does, off the write path)."""
    # Readers: a request's read session is opened on the event loop (deps.get_read_session) and held until
    # the request ends, so a bounded pool could block the loop while the sessions it would wait for can only
    # close on that loop. No bound, then; up to 64 stay open (a connection opened past those is closed on its
    # return, and opening one costs more than a request: its pragmas, its page cache).
    # Writers take turns behind the process's write lock.
    pool = {"pool_size": 2, "max_overflow": 4} if writer else {"pool_size": 64, "max_overflow": -1}
    engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": busy_timeout_ms / 1000},
                           **pool)

    @event.listens_for(engine, "connect")
    def _pragmas(dbapi_conn, _record) -> None:  # type: ignore[no-untyped-def]
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA busy_timeout={busy_timeout_ms}")
        if not autocheckpoint:
            cur.execute("PRAGMA wal_autocheckpoint=0")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA synchronous=NORMAL")
        # Each pooled connection keeps its own page cache (2 MB by default): with a reader per request thread
        # that was 80-100 MB more RSS once the caches filled. The OS page cache holds the file anyway.
        cur.execute(f"PRAGMA cache_size=-{READER_CACHE_KIB if not writer else 2048}")
        cur.close()
        if writer:
            dbapi_conn.isolation_level = None  # let the begin hook below issue BEGIN itself

    if writer:
        @event.listens_for(engine, "begin")
        def _begin_immediate(conn) -> None:  # type: ignore[no-untyped-def]
            try:
                conn.exec_driver_sql("BEGIN IMMEDIATE")
            except OperationalError as exc:
                if "locked" in str(exc.orig) or "busy" in str(exc.orig):
                    raise WriteBusyError(str(exc.orig)) from None
                raise

    return engine


def upgrade(url: str, revision: str = "head") -> None:
    """Run the Alembic migrations (the only way the schema changes)."""
    from alembic import command

    command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str) -> None:
    from alembic import command

    command.downgrade(alembic_config(url), revision)


def alembic_config(url: str):  # type: ignore[no-untyped-def]
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.set_main_option("sqlalchemy.url", url)
    return cfg


def after_commit(session: Session, fn: Callable[[], None]) -> None:
    """Run ``fn`` once the unit of work has committed and released the write lock (e.g. dispatch jobs
    for new rows); dropped if it rolls back."""
    session.info.setdefault("after_commit", []).append(fn)


class Database:
    """The engine and session factory of one SQLite file. ``checkpoint_every``: no commit copies the WAL back
    into the database file (an fsync, tens of ms: it was the write lock's p99); a thread of its own does, this
    often (the server's choice; without it SQLite's own automatic checkpoints run in the committing thread)."""

    def __init__(self, url: str, checkpoint_every: float | None = None) -> None:
        self.url = url
        auto = checkpoint_every is None
        self.engine = make_engine(url, writer=True, autocheckpoint=auto)
        self.quick_engine = make_engine(url, writer=True, busy_timeout_ms=QUICK_BUSY_TIMEOUT_MS, autocheckpoint=auto)
        self.read_engine = make_engine(url, autocheckpoint=auto)
        self.sessions = sessionmaker(self.engine, expire_on_commit=False)
        self.quick_sessions = sessionmaker(self.quick_engine, expire_on_commit=False)
        self.read_sessions = sessionmaker(self.read_engine, expire_on_commit=False)
        # One server process owns the writes: its writers queue here, in order, rather than in SQLite's
        # busy handler (which polls and can time out under load); BEGIN IMMEDIATE still guards against
        # other processes (e.g. 'dogbo token' run beside a live server).
        # Requests write through dogbo.core.writes; the dispatcher's threads take the lock too.
        self._write_lock = threading.Lock()
        # How long each of the last write transactions held the lock, in ms (GET /health reports them).
        self.write_held_ms: deque[tuple[int, float]] = deque(maxlen=HELD_SAMPLES)  # (its number, ms)
        self.writes = 0
        # Where after-commit hooks run (the server sets one thread for them, so that dispatching a job never
        # delays the next write); by default in the thread that committed.
        self.run_hooks: Callable[[list[Callable[[], None]]], None] = _run_now
        self._stop = threading.Event()
        self._checkpointer = None
        if checkpoint_every is not None:
            self._checkpointer = threading.Thread(target=self._checkpoint_loop, args=(checkpoint_every,),
                                                  name="dogbo-checkpoint", daemon=True)
            self._checkpointer.start()

    def _checkpoint_loop(self, every: float) -> None:
        while not self._stop.wait(every):
            try:
                self.checkpoint()
            except Exception:  # e.g. a full disk: the WAL keeps the writes, the next round tries again
                log.exception("WAL checkpoint failed")

    def checkpoint(self) -> None:
        """Copy the WAL's committed pages into the database file without blocking writers or readers (PASSIVE;
        the WAL restarts from its beginning once a checkpoint has caught up)."""
        with self.read_engine.connect() as conn:
            conn.exec_driver_sql("PRAGMA wal_checkpoint(PASSIVE)")

    def dispose(self) -> None:
        self._stop.set()
        if self._checkpointer is not None:
            self._checkpointer.join()
            self.checkpoint()
        self.engine.dispose()
        self.quick_engine.dispose()
        self.read_engine.dispose()

    @contextmanager
    def session(self, write: bool = True, wait: bool = True) -> Iterator[Session]:
        """A unit of work: commits at the end, rolls back on error (services never commit). Read-only work
        passes ``write=False`` and does not queue behind writers. A write with ``wait=False`` raises
        ``WriteBusyError`` (having done nothing) instead of waiting for another writer of this process or another."""
        hooks: list[Callable[[], None]] = []
        if write:
            if not self._write_lock.acquire(blocking=wait):
                raise WriteBusyError("another write of this server holds the write lock", this_process=True)
            held_from = time.perf_counter()
        try:
            factory = self.read_sessions if not write else self.sessions if wait else self.quick_sessions
            with factory() as s:
                try:
                    yield s
                    s.commit()
                    hooks = s.info.pop("after_commit", [])
                except BaseException:
                    s.rollback()
                    raise
        finally:
            if write:
                self.writes += 1
                self.write_held_ms.append((self.writes, 1000 * (time.perf_counter() - held_from)))
                self._write_lock.release()
        if hooks:
            self.run_hooks(hooks)

    def held_ms(self, since: int = 0) -> dict[str, float | int]:
        """The write lock's hold times over the last ``HELD_SAMPLES`` write transactions (those after the
        ``since``-th write of this process only): how many, p50, p99, max; ``last``, the number of the last."""
        held = sorted(ms for n, ms in list(self.write_held_ms) if n > since)
        if not held:
            return {"count": 0, "last": self.writes}
        at = lambda q: round(held[min(len(held) - 1, int(q * len(held)))], 3)  # noqa: E731
        return {"count": len(held), "p50": at(0.5), "p99": at(0.99), "max": round(held[-1], 3), "last": self.writes}


def _run_now(hooks: list[Callable[[], None]]) -> None:
    for fn in hooks:
        fn()
