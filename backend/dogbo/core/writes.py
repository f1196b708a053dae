"""The server's request writes: each request's one short write transaction, in turn, never parking a thread.

Why: a write session held by a request (a sync dependency on anyio's 40-thread pool) took the process's write lock
in one hop and released it in another, so 40 waiting writers could hold every thread while the holder waited for
one to finish: the server hung for good. Here FastAPI resolves a write endpoint's other parameters first (who is
asking, the body), then its body runs as one unit of work (BEGIN IMMEDIATE ... COMMIT, ``@transaction``) on the
event loop itself, one after another in the order they came (an ``asyncio.Lock``): a unit is a few statements,
about a millisecond, and running it there costs no thread hop and no fight for the GIL. On the writer thread
(as it was first built) a unit held the write lock for as long as the interpreter's 5 ms switch interval gave
the loop the GIL: the lock's p99 was 11 ms and the edits' throughput fell with the clients.

- While a background thread of this server (the dispatcher, ``run_sync``) holds the lock, the next unit waits
  for it on the loop, polling every ``POLL_S``: those writes are few and short.
- A unit that meets another process's lock (``dogbo token`` beside the live server) runs on the writer thread,
  where it may wait on SQLite's busy timeout: the loop never does.

Waiting writes are bounded twice: at most ``MAX_IN_FLIGHT`` write requests are inside the app at once
(``WriteAdmission``; the next is answered 503 with ``Retry-After`` before any work is spent on it), and at most
``MAX_PENDING`` units wait for their turn. Work that must not hold the write lock (parsing an upload, fitting
the model, writing files) is done before, on a read session or in the thread pool.
"""

from __future__ import annotations

import asyncio
import inspect
import logging
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Annotated, Any, TypeVar, get_type_hints

from fastapi import Depends, Request
from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session
from starlette.types import ASGIApp, Receive, Scope, Send

from dogbo.core.db import Database, WriteBusyError
from dogbo.core.errors import ServiceError
from dogbo.deps import READ_METHODS

log = logging.getLogger(__name__)
T = TypeVar("T")

# Write requests inside the app at once (parsing, who is asking, waiting for the writer); past it a write is
# answered 503 before any work, so a burst of a thousand costs the event loop little and /health stays quick.
MAX_IN_FLIGHT = 64
# Units waiting for their turn (requests and the server's own background writes): at a millisecond or two each,
# the last waits under a second.
MAX_PENDING = 256
RETRY_AFTER_S = 1
# How often a unit waiting for a background thread's write looks at the lock again.
POLL_S = 0.0005


@dataclass(frozen=True)
class ReadAfter:
    """What a unit returns to have its answer read after it commits, on a read session, outside the write lock
    (building a trial's JSON was a third of a notes edit's hold on the lock)."""

    read: Callable[[Session], Any]


class WriteQueue:
    """Units of work on the database, one at a time, in the order they came (see the module's docstring)."""

    def __init__(self, db: Database, max_pending: int = MAX_PENDING) -> None:
        self.db = db
        self.max_pending = max_pending
        self.pending = 0  # touched on the event loop only
        self._turn = asyncio.Lock()  # the loop's units, first come first served
        self._writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="dogbo-writer")

    async def run(self, unit: Callable[[Session], T]) -> T:
        """``unit(session)`` as one write transaction, on the loop in its turn (see the module's docstring); 503
        (Retry-After) when too many writes wait already. A unit that has started runs to its end even if its
        client goes away."""
        if self.pending >= self.max_pending:
            raise busy(f"the server has {self.pending} writes waiting")
        self.pending += 1
        try:
            async with self._turn:
                while True:
                    try:
                        return self._unit(unit, wait=False)
                    except WriteBusyError as exc:
                        if not exc.this_process:
                            break
                    await asyncio.sleep(POLL_S)
                return await asyncio.wrap_future(self._writer.submit(self._unit, unit))
        finally:
            self.pending -= 1

    def run_sync(self, unit: Callable[[Session], T]) -> T:
        """The same from a thread that is not the event loop's (a background thread of the server)."""
        return self._writer.submit(self._unit, unit).result()

    def _unit(self, unit: Callable[[Session], T], wait: bool = True) -> T:
        with self.db.session(wait=wait) as session:
            result = unit(session)
        if isinstance(result, ReadAfter):  # the answer, read once the write lock is free again
            with self.db.session(write=False) as read:
                return result.read(read)
        return result

    def close(self) -> None:
        self._writer.shutdown(wait=True)


def busy(message: str) -> ServiceError:
    return ServiceError(503, f"{message}; retry in {RETRY_AFTER_S} s (a script should honour Retry-After)",
                        headers={"Retry-After": str(RETRY_AFTER_S)})


class WriteAdmission:
    """ASGI middleware: at most ``limit`` write requests (any method but GET, HEAD, OPTIONS) inside the app at
    once; the next is answered 503 with Retry-After before its body is read or its token looked up."""

    def __init__(self, app: ASGIApp, limit: int = MAX_IN_FLIGHT) -> None:
        self.app = app
        self.limit = limit
        self.in_flight = 0  # touched on the event loop only

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] in READ_METHODS:
            await self.app(scope, receive, send)
            return
        if self.in_flight >= self.limit:
            exc = busy(f"the server is handling {self.in_flight} writes")
            await JSONResponse({"error": exc.message}, status_code=503, headers=exc.headers)(scope, receive, send)
            return
        self.in_flight += 1
        try:
            await self.app(scope, receive, send)
        finally:
            self.in_flight -= 1


async def get_writes(request: Request) -> WriteQueue:
    return request.app.state.writes


WritesDep = Annotated[WriteQueue, Depends(get_writes)]


def transaction(endpoint: Callable[..., T]) -> Callable[..., Awaitable[T]]:
    """A write endpoint: a sync function whose ``session`` parameter is its write session. Its body runs as one
    unit of work on the writer (``WriteQueue.run``), once FastAPI has resolved its other parameters::

        @router.post("/trials/{trial_id}/approve")
        @transaction
        def approve(trial_id: IdPath, body: Versioned, session: Session, who: Operator) -> TrialOut: ...
    """
    hints = get_type_hints(endpoint, include_extras=True)
    signature = inspect.signature(endpoint)
    if "session" not in signature.parameters:
        raise TypeError(f"{endpoint.__qualname__}: a transaction endpoint takes its write session as 'session'")
    params = [p.replace(annotation=hints.get(p.name, p.annotation)) for p in signature.parameters.values()
              if p.name != "session"]
    params.append(inspect.Parameter("_writes", inspect.Parameter.KEYWORD_ONLY, annotation=WritesDep))

    async def run_endpoint(*, _writes: WriteQueue, **kwargs: Any) -> T:
        return await _writes.run(lambda session: endpoint(session=session, **kwargs))

    run_endpoint.__signature__ = signature.replace(  # type: ignore[attr-defined]
        parameters=params, return_annotation=hints.get("return", signature.return_annotation))
    for name in ("__module__", "__name__", "__qualname__", "__doc__"):
        setattr(run_endpoint, name, getattr(endpoint, name))
    return run_endpoint


class HookThread:
    """After-commit hooks (dispatching the jobs a write made) on a thread of their own, in commit order, so that
    a slow dispatch never delays the next write (``Database.run_hooks``)."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="dogbo-after-commit")

    def __call__(self, hooks: list[Callable[[], None]]) -> None:
        self._pool.submit(self._run, hooks)

    @staticmethod
    def _run(hooks: list[Callable[[], None]]) -> None:
        for fn in hooks:
            try:
                fn()
            except Exception:  # the database keeps the job open: a restart resumes it
                log.exception("an after-commit hook failed")

    def close(self) -> None:
        self._pool.shutdown(wait=True)
