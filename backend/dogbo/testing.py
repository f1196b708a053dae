"""Run the real server (``dogbo serve``) in a subprocess on a free loopback port, over a real SQLite file
and a real LocalCluster of worker processes: for the project's tests and benchmarks, and for a lab's own
integration tests."""

from __future__ import annotations

import asyncio
import os
import re
import signal
import socket
import ssl
import subprocess
import sys
import time
from collections.abc import Coroutine
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import httpx

from dogbo.client import DogboClient

T = TypeVar("T")


def in_thread(coroutine: Coroutine[Any, Any, T]) -> T:
    """Run a coroutine to its end on a fresh event loop in its own thread (the caller's thread may run one
    already, e.g. Playwright's sync API), re-raising what it raised."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(asyncio.run, coroutine).result()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class RunningServer:
    data_dir: Path
    port: int
    proc: subprocess.Popen
    token: str
    login_token: str
    output: list[str] = field(default_factory=list)
    scheme: str = "http"
    ca: Path | None = None  # https: the CA that signed the server's certificate

    @property
    def url(self) -> str:
        return f"{self.scheme}://127.0.0.1:{self.port}"

    def client(self, token: str | None = None) -> DogboClient:
        return DogboClient(self.url, token or self.token, verify=str(self.ca) if self.ca else True)

    def kill(self) -> None:
        """A crash: SIGKILL the server and its worker processes."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.kill()


def start_server(data_dir: Path, workers: int = 2, chunk_size: int = 50, timeout: float = 90.0,
                 extra_env: dict[str, str] | None = None, demo: bool = False, tries: int = 3,
                 tls: tuple[Path, Path, Path] | None = None) -> RunningServer:
    """A real ``dogbo serve`` on a free port; with ``tls`` (certificate, key, the CA that signed them) it
    serves https. A free port can be taken (e.g. by a Dask worker) between choosing it and binding it: then it
    starts again on another, up to ``tries`` times."""
    for attempt in range(tries):
        try:
            return _start_server(data_dir, workers, chunk_size, timeout, extra_env, demo, tls)
        except PortTakenError:
            if attempt == tries - 1:
                raise
    raise AssertionError("unreachable")


class PortTakenError(RuntimeError):
    pass


def _start_server(data_dir: Path, workers: int, chunk_size: int, timeout: float, extra_env: dict[str, str] | None,
                  demo: bool, tls: tuple[Path, Path, Path] | None) -> RunningServer:
    port = free_port()
    env = {**os.environ, "DOGBO_CHUNK_SIZE": str(chunk_size), "PYTHONUNBUFFERED": "1", **(extra_env or {})}
    tls_args = ["--certfile", str(tls[0]), "--keyfile", str(tls[1])] if tls else []
    scheme = "https" if tls else "http"
    verify: ssl.SSLContext | bool = ssl.create_default_context(cafile=str(tls[2])) if tls else True
    log_path = data_dir.parent / f"server-{port}.log"
    log_file = open(log_path, "w")  # noqa: SIM115 - lives as long as the server
    proc = subprocess.Popen(
        [sys.executable, "-m", "dogbo.cli", "serve", "--port", str(port), "--data-dir", str(data_dir),
         "--workers", str(workers), "--demo" if demo else "--no-demo", *tls_args],
        stdout=log_file, stderr=subprocess.STDOUT, env=env, start_new_session=True,
    )
    deadline = time.monotonic() + timeout
    token = login = None
    while time.monotonic() < deadline:
        text = log_path.read_text()
        m = re.search(r"operator API token for scripts: (\S+)", text)
        n = re.search(r"/login\?token=(\S+)", text)
        if m and n:
            token, login = m.group(1), n.group(1)
            try:
                if httpx.get(f"{scheme}://127.0.0.1:{port}/api/v1/health", timeout=2, verify=verify).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
        if proc.poll() is not None:
            if "address already in use" in text:
                raise PortTakenError(f"port {port} was taken before the server bound it")
            raise RuntimeError(f"server exited early:\n{text}")
        time.sleep(0.2)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        raise RuntimeError(f"server did not start in {timeout} s:\n{log_path.read_text()}")
    return RunningServer(data_dir=data_dir, port=port, proc=proc, token=token, login_token=login, scheme=scheme,
                         ca=tls[2] if tls else None)
