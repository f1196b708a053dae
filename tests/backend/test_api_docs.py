"""The API docs page works on a lab network without internet: everything it loads comes from this server."""

from __future__ import annotations

import re

import httpx


def test_the_docs_page_loads_swagger_ui_from_this_server_only(server):
    page = httpx.get(f"{server.url}/docs")
    assert page.status_code == 200
    html = page.text
    assert "swagger-ui" in html
    # No host but this one anywhere in the page: no CDN, no validator badge, no font service.
    assert not re.search(r"https?://", html), re.findall(r"https?://[^\s'\"]+", html)
    assets = re.findall(r"""(?:src|href)=["']([^"']+)["']""", html) + re.findall(r"url: ?'([^']+)'", html)
    assert {"/api-docs/swagger-ui-bundle.js", "/api-docs/swagger-ui.css", "/openapi.json"} <= set(assets)
    for path in assets:
        got = httpx.get(f"{server.url}{path}")
        assert got.status_code == 200, path
    assert "validatorUrl" in html and "null" in html.split("validatorUrl", 1)[1][:20]
    assert httpx.get(f"{server.url}/redoc").status_code == 404  # ReDoc would load from a CDN: not offered
