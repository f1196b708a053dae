"""One exception type for the service, rendered by one handler into a clear JSON error."""

from __future__ import annotations

import sqlite3

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.exc import DBAPIError
from starlette.exceptions import HTTPException

from dogbo.core.files import disk_full_message, is_disk_full


class ServiceError(Exception):
    """An error with an HTTP status and a message that says what to fix."""

    def __init__(self, http_status: int, message: str, headers: dict[str, str] | None = None,
                 **detail: object) -> None:
        super().__init__(message)
        self.http_status = http_status
        self.message = message
        self.headers = headers
        self.detail = detail


class ErrorOut(BaseModel):
    """Every error answer: what to fix, and for some the state it met (a 409 says the version it found)."""

    model_config = ConfigDict(extra="allow")
    error: str = Field(description="what went wrong and what to do about it")
    problems: list[str] | None = Field(None, description="422: each field that was refused, and why")


# The errors any API route may answer, declared in the OpenAPI document.
ERROR_RESPONSES: dict[int | str, dict] = {
    status: {"model": ErrorOut, "description": text} for status, text in (
        (400, "a malformed request"), (401, "no valid token"), (403, "the token's role may not do this, or a "
         "browser write from another page"), (404, "no such study, trial, grid or token"),
        (409, "a stale version, or a state that does not allow it"), (413, "a body over its size limit"),
        (422, "a value that cannot be used; the message names it"),
        (503, "too many writes waiting: retry after the Retry-After header's seconds"),
        (507, "the disk of the data directory is full: nothing was stored; free space on it, then send it again"))
}


def not_found(what: str, ident: object) -> ServiceError:
    return ServiceError(404, f"{what} {ident} does not exist")


def conflict(message: str, **detail: object) -> ServiceError:
    return ServiceError(409, message, **detail)


def invalid(message: str, **detail: object) -> ServiceError:
    return ServiceError(422, message, **detail)


async def _disk_full(request: Request, exc: Exception) -> JSONResponse:
    """A write that met a full disk (an OSError ENOSPC or EDQUOT, SQLite's "database or disk is full"): 507 with
    what to do, not a 500; its transaction rolled back and its temporaries are gone. Any other such error is
    not this handler's: it goes on as it came."""
    if request.scope.get("type") != "http" or not is_disk_full(exc):
        raise exc
    return JSONResponse({"error": disk_full_message(request.app.state.settings.data_dir)}, status_code=507)


def _unreadable_body(request: Request, exc: RequestValidationError) -> str | None:
    """Why the body could not be read at all, when that is the trouble (a 400, not a 422): JSON that does not
    parse, or a body sent as something other than JSON to an endpoint that takes JSON."""
    for err in exc.errors():
        if err["type"] == "json_invalid":
            return (f"the body is not valid JSON: {err.get('ctx', {}).get('error', 'it does not parse')} at "
                    f"character {err['loc'][-1]}")
        if tuple(err["loc"]) == ("body",) and isinstance(err.get("input"), bytes):
            sent = request.headers.get("content-type") or "none"
            return f"the body must be JSON sent with 'Content-Type: application/json' (its Content-Type: {sent})"
    return None


async def _http_error(request: Request, exc: Exception) -> Response:
    """What Starlette and FastAPI raise themselves (no such route, a method the route has not, a body that
    cannot be parsed) as the service's error body, ``{"error": ...}``, like every other error."""
    assert isinstance(exc, HTTPException)
    if request.scope.get("type") != "http" or exc.status_code in (204, 304):
        return await http_exception_handler(request, exc)  # type: ignore[arg-type]
    if exc.status_code == 404 and exc.detail == "Not Found":
        message = f"there is nothing at {request.url.path}; the API's routes are listed at /docs"
    elif exc.status_code == 405:  # (the Allow header names the methods of one of the path's routes only)
        message = f"{request.method} is not allowed on {request.url.path}; its methods are listed at /docs"
    elif exc.status_code == 400:
        message = f"the request's body could not be read: {exc.detail}"
    else:
        message = str(exc.detail)
    return JSONResponse({"error": message}, status_code=exc.status_code, headers=exc.headers)


def install_handlers(app: FastAPI) -> None:
    app.add_exception_handler(HTTPException, _http_error)
    for kind in (OSError, sqlite3.Error, DBAPIError):
        app.add_exception_handler(kind, _disk_full)

    @app.exception_handler(ServiceError)
    async def _service_error(_: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse({"error": exc.message, **jsonable_encoder(exc.detail)}, status_code=exc.http_status,
                            headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        if (unreadable := _unreadable_body(request, exc)) is not None:
            return JSONResponse({"error": unreadable}, status_code=400)
        problems = []
        for err in exc.errors():
            where = ".".join(str(p) for p in err["loc"] if p != "body")
            msg = str(err["msg"]).removeprefix("Value error, ")
            problems.append(f"{where}: {msg}" if where else msg)
        return JSONResponse({"error": "; ".join(problems), "problems": problems}, status_code=422)
