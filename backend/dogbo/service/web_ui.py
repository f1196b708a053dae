"""The operator web UI: the frontend's build (frontend/dist) served at /, assets under /assets; and the API
docs at /docs, whose Swagger UI comes from the same build (dist/api-docs, from the swagger-ui-dist package),
so that they work on a lab network without internet."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

FRONTEND_DIST = Path(__file__).resolve().parents[3] / "frontend" / "dist"
NOT_BUILT = """<!doctype html><title>DoG-BO</title><body style="font-family:sans-serif;margin:3em">
<h1>DoG-BO</h1><p>The web UI is not built. Run <code>make setup</code> (it runs <code>npm ci</code> and
<code>npm run build</code> in <code>frontend/</code>), then reload. The API works meanwhile:
<a href="/openapi.json">/openapi.json</a> (the docs page, /docs, comes with the build).</p></body>"""
API_DOCS = "/api-docs"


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

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        # No validator badge: Swagger UI would fetch it from validator.swagger.io.
        return get_swagger_ui_html(openapi_url=app.openapi_url or "/openapi.json", title=f"{app.title}: API",
                                   swagger_js_url=f"{API_DOCS}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{API_DOCS}/swagger-ui.css",
                                   swagger_favicon_url=f"{API_DOCS}/favicon-32x32.png",
                                   oauth2_redirect_url=f"{API_DOCS}/oauth2-redirect.html",
                                   swagger_ui_parameters={"validatorUrl": None})

    if (dist / "api-docs").is_dir():
        app.mount(API_DOCS, StaticFiles(directory=dist / "api-docs"), name="api-docs")
