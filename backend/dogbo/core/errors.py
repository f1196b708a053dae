"""One exception type for the service, rendered by one handler into a clear JSON error."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field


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
        (503, "too many writes waiting: retry after the Retry-After header's seconds"))
}


def not_found(what: str, ident: object) -> ServiceError:
    return ServiceError(404, f"{what} {ident} does not exist")


def conflict(message: str, **detail: object) -> ServiceError:
    return ServiceError(409, message, **detail)


def invalid(message: str, **detail: object) -> ServiceError:
    return ServiceError(422, message, **detail)


def install_handlers(app: FastAPI) -> None:
    @app.exception_handler(ServiceError)
    async def _service_error(_: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse({"error": exc.message, **jsonable_encoder(exc.detail)}, status_code=exc.http_status,
                            headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_: Request, exc: RequestValidationError) -> JSONResponse:
        problems = []
        for err in exc.errors():
            where = ".".join(str(p) for p in err["loc"] if p != "body")
            msg = str(err["msg"]).removeprefix("Value error, ")
            problems.append(f"{where}: {msg}" if where else msg)
        return JSONResponse({"error": "; ".join(problems), "problems": problems}, status_code=422)
