"""The operator web UI: the frontend's build (frontend/dist) served at /, assets under /assets."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

FRONTEND_DIST = Path(__file__).resolve().parents[2] / "frontend" / "dist"
NOT_BUILT = """<!doctype html><title>DoG-BO</title><body style="font-family:sans-serif;margin:3em">
<h1>DoG-BO</h1><p>The web UI is not built. Run <code>make setup</code> (it runs <code>npm ci</code> and
<code>npm run build</code> in <code>frontend/</code>), then reload. The API works meanwhile:
<a href="/docs">/docs</a>.</p></body>"""


def mount_frontend(app: FastAPI, dist: Path = FRONTEND_DIST) -> None:
    index = dist / "index.html"

    @app.get("/", include_in_schema=False, response_model=None)
    def home() -> FileResponse | HTMLResponse:
        # Checked per request so that a build made while the server runs is picked up.
        if index.exists():
            return FileResponse(index, headers={"Cache-Control": "no-cache"})
        return HTMLResponse(NOT_BUILT, status_code=503)

    if (dist / "assets").is_dir():
        app.mount("/assets", StaticFiles(directory=dist / "assets"), name="assets")
