"""A real server and Debian's Chromium driven by Playwright (it cannot download its own browser here)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from dogbo.service.web_ui import FRONTEND_DIST
from dogbo.testing import RunningServer, start_server
from playwright.sync_api import Browser, sync_playwright

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--no-first-run"]


@pytest.fixture(scope="session")
def browser() -> Iterator[Browser]:
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make test` installs it (apt-get install chromium)")
    if not (FRONTEND_DIST / "index.html").exists():
        pytest.fail("the web UI is not built: run `make setup` (npm ci && npm run build in frontend/)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture(scope="session")
def ui_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningServer]:
    srv = start_server(tmp_path_factory.mktemp("ui") / "data", workers=2, chunk_size=16)
    yield srv
    srv.stop()


