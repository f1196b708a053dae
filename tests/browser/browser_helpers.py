"""Signing a browser in, and screenshots kept as test artifacts."""

from __future__ import annotations

from pathlib import Path

import httpx
from dogbo.testing import RunningServer
from playwright.sync_api import Browser, BrowserContext, Page

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


def login_path(server: RunningServer, name: str, role: str = "operator") -> str:
    r = httpx.post(f"{server.url}/api/v1/login-links", json={"name": name, "role": role},
                   headers={"Authorization": f"Bearer {server.token}"})
    r.raise_for_status()
    return r.json()["path"]


def signed_in(browser: Browser, server: RunningServer, name: str, width: int = 1280,
              height: int = 800, role: str = "operator") -> tuple[BrowserContext, Page]:
    """A browser context signed in through a one-time link, as an operator at the robot would be (or, with
    ``role``, a runner or a viewer)."""
    context = browser.new_context(viewport={"width": width, "height": height}, base_url=server.url)
    page = context.new_page()
    page.goto(login_path(server, name, role))
    page.wait_for_selector(f"#whoami:has-text('({role})')")
    return context, page


def screenshot(page: Page, name: str) -> None:
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
