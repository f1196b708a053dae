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


def _schemas(node: object, path: str = "") -> list[tuple[str, dict]]:
    """Every (sub)schema of the document that states a type, with where it is."""
    found = []
    if isinstance(node, dict):
        if isinstance(node.get("type"), str):
            found.append((path, node))
        for key, child in node.items():
            found += _schemas(child, f"{path}/{key}")
    elif isinstance(node, list):
        for i, child in enumerate(node):
            found += _schemas(child, f"{path}/{i}")
    return found


def test_the_document_states_integer_bounds_as_integers_and_float_bounds_that_can_be_met(server):
    from dogbo.core.bounds import MAX_INT
    from dogbo_sim.fields import TICK_SECONDS

    doc = httpx.get(f"{server.url}/openapi.json").json()  # the JSON itself: 1000000.0 would read as a float
    bounds = ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum")
    schemas = _schemas(doc)
    integers = [(where, s) for where, s in schemas if s["type"] == "integer" and any(b in s for b in bounds)]
    numbers = [(where, s) for where, s in schemas if s["type"] == "number" and any(b in s for b in bounds)]
    assert len(integers) > 40 and len(numbers) > 12
    for where, s in integers:
        for key in bounds:
            if key in s:
                assert type(s[key]) is int, (where, key, s[key])
                assert -MAX_INT <= s[key] <= MAX_INT, (where, key, s[key])
    for where, s in numbers:
        values = [s[key] for key in bounds if key in s]
        assert all(isinstance(v, int | float) and abs(v) < 1e9 for v in values), (where, s)
        lo, hi = s.get("minimum", s.get("exclusiveMinimum")), s.get("maximum", s.get("exclusiveMaximum"))
        assert lo is None or hi is None or lo < hi, (where, s)  # some value meets both
    # The bounds that were wrong: 2**63 - 1 as 9.223372036854776e+18, and runs shorter than one tick.
    components = doc["components"]["schemas"]
    assert components["NotesUpdate"]["properties"]["notes_version"]["maximum"] == MAX_INT == 2**53 - 1
    assert components["GridCreate"]["properties"]["size"]["maximum"] == 1_000_000
    for model in ("StudyCreate", "GridCreate"):
        seconds = components[model]["properties"]["seconds"]
        assert seconds["minimum"] == TICK_SECONDS and "exclusiveMinimum" not in seconds
