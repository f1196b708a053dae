"""A stand-in for the Dask client: it records what is submitted, and the tests finish the futures."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


class FakeFuture:
    def __init__(self, key: str) -> None:
        self.key, self.status, self.cancelled = key, "pending", False
        self._callbacks: list[Callable[[FakeFuture], None]] = []

    def add_done_callback(self, fn: Callable[[FakeFuture], None]) -> None:
        self._callbacks.append(fn)

    def cancel(self) -> None:
        self.cancelled, self.status = True, "cancelled"

    def finish(self, status: str = "finished") -> None:
        self.status = status
        for fn in self._callbacks:
            fn(self)


class FakeClient:
    def __init__(self) -> None:
        self.messages: list[list[tuple[str, tuple[Any, ...]]]] = []  # one per submit/map: (key, args) per task
        self.futures: dict[str, FakeFuture] = {}
        self.cancels: list[list[str]] = []

    def _made(self, keys: list[str], args: list[tuple[Any, ...]]) -> list[FakeFuture]:
        self.messages.append(list(zip(keys, args, strict=True)))
        made = [FakeFuture(k) for k in keys]
        self.futures.update({f.key: f for f in made})
        return made

    def submit(self, fn: Callable[..., Any], *args: Any, key: str, retries: int, pure: bool) -> FakeFuture:
        return self._made([key], [args])[0]

    def map(self, fn: Callable[..., Any], *columns: list[Any], key: list[str], retries: int, pure: bool
            ) -> list[FakeFuture]:
        return self._made(key, list(zip(*columns, strict=True)))

    def nthreads(self) -> dict[str, int]:
        return {"tcp://127.0.0.1:4000": 1}

    def close(self, timeout: float | None = None) -> None:
        pass

    def cancel(self, futures: list[FakeFuture]) -> None:
        self.cancels.append([f.key for f in futures])
        for f in futures:
            f.cancel()
