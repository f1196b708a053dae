"""Fuzzing the API from its own OpenAPI document, against a real server (``dogbo.testing.start_server``).

Two tools, shared by ``tests/fuzz/test_fuzz.py`` (deterministic, a few examples) and ``benchmarks/fuzz.py``
(random, many):

- ``fuzz_operation``: schemathesis cases for one operation; no answer may be a 5xx, and every answer must be
  what the document declares (status code, content type, body schema).
- ``integer_spots`` and ``check_boundaries``: every integer the API takes (path, query, JSON body at any
  depth, form field), each sent on purpose at its bounds and just past them (minimum - 1, minimum, -1, 0,
  maximum, maximum + 1, 2**63): past a bound is a 422 naming the field and the bound, within the bounds
  never a 5xx nor a refusal of that field. A random draw may miss the one value that overflows (as
  ``notes_version: 2**63 - 1`` once did, by its + 1); these never do.

Needs the dev extras (schemathesis, hypothesis); the service itself never imports this module.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import httpx
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as seeded
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)
from schemathesis.core.failures import FailureGroup

from dogbo.testing import RunningServer

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]
# Grids the fuzzer asks for are capped at this size: grids of up to a million points would write gigabytes
# of tables. The size bound itself is tested in test_bad_inputs, and at the bound by ``check_boundaries``.
FUZZ_GRID_SIZE = 512
# Operations that can revoke the fuzzer's own token run last.
LAST = ("DELETE /api/v1/tokens/{token_id}", "POST /api/v1/logout")
SQLITE_OVERFLOW = 2**63  # one above SQLite's largest integer: refused as past every bound
# Integers whose largest allowed value would start hours of work (a grid of a million points): at that value
# the request is sent with an unknown space as well, so that it is refused for the space only.
HEAVY_AT_MAXIMUM = ("size",)
UNKNOWN_SPACE = "no-such-space"


def seed_server(srv: RunningServer, name: str = "fuzz") -> None:
    """A study with a grid and trials in three states, so that ids in paths hit real rows as well as
    missing ones."""
    with srv.client() as api:
        study = api.create_study({"name": name, "space": "raibert5d", "profile": "0.4x10", "seconds": 2,
                                  "grid": {"space": "raibert5d", "size": 32, "seconds": 1.0},
                                  "robot": {"kind": "stand-in", "perturbed_seed": 3}, "neighbourhood": 0})
        for i in range(3):
            t = api.add_manual_trial(study.id, [0.5, 0.3, 0.0, -1000, -150 + i])
            if i:
                t = api.approve(t.id, t.version)
            if i == 2:
                api.start(t.id, t.version)


def new_token(srv: RunningServer, name: str) -> dict[str, str]:
    """The headers of a fresh operator token (a fuzzer's own: the cases may revoke others)."""
    r = httpx.post(f"{srv.url}/api/v1/tokens", json={"name": name, "role": "operator"},
                   headers={"Authorization": f"Bearer {srv.token}"}, timeout=60)
    r.raise_for_status()
    return {"Authorization": f"Bearer {r.json()['token']}"}


def cap_grid_sizes(body: object) -> None:
    if isinstance(body, dict):
        for key, value in body.items():
            if key == "size" and isinstance(value, int) and value > FUZZ_GRID_SIZE:
                body[key] = FUZZ_GRID_SIZE
            cap_grid_sizes(value)


def operation_name(op: Any) -> str:
    return f"{op.method.upper()} {op.path}"


def operations(url: str) -> list[Any]:
    """Every operation of the server's document, those that can revoke the fuzzer's token last."""
    schema = schemathesis.openapi.from_url(f"{url}/openapi.json")
    return sorted((r.ok() for r in schema.get_all_operations()), key=lambda op: operation_name(op) in LAST)


@dataclass
class Tally:
    """What a fuzz run met: cases per operation, answers per status, and each failure's description."""

    cases: Counter[str] = field(default_factory=Counter)
    statuses: Counter[int] = field(default_factory=Counter)
    server_errors: int = 0  # answers with a 5xx
    violations: int = 0  # other answers unlike the document (status, content type, body schema)
    failures: list[str] = field(default_factory=list)


def fuzz_operation(op: Any, url: str, headers: dict[str, str], tally: Tally, examples: int,
                   seed: int | None = None, on_case: Callable[[], None] | None = None) -> None:
    """``examples`` schemathesis cases of one operation. ``seed`` None: the same cases on every run
    (hypothesis ``derandomize``); else the cases that seed draws."""
    name = operation_name(op)

    @settings(max_examples=examples, deadline=None, database=None, phases=[Phase.generate],
              derandomize=seed is None, suppress_health_check=list(HealthCheck))
    @given(case=op.as_strategy())
    def fuzz(case: schemathesis.Case) -> None:
        cap_grid_sizes(case.body)
        response = case.call(base_url=url, headers=headers, timeout=60)
        tally.cases[name] += 1
        tally.statuses[response.status_code] += 1
        if on_case is not None:
            on_case()
        try:
            case.validate_response(response, checks=CHECKS)
        except FailureGroup as exc:
            if response.status_code >= 500:
                tally.server_errors += 1
            else:
                tally.violations += 1
            tally.failures.append(f"{name} -> {response.status_code}: {exc}"[:600])

    (seeded(seed)(fuzz) if seed is not None else fuzz)()


# -- integer boundaries ------------------------------------------------------------------------------------
Schema = dict[str, Any]


@dataclass(frozen=True)
class IntegerSpot:
    """One integer an operation takes: where (``path``, ``query``, ``json`` or ``form``), its name (a body's
    dotted path), its bounds, and for a body the objects on the way to it (each with the key it goes on by)."""

    method: str
    path: str
    where: str
    name: str
    minimum: int | None
    maximum: int | None
    steps: tuple[tuple[Schema, str], ...] = ()

    @property
    def operation(self) -> str:
        return f"{self.method.upper()} {self.path}"

    def values(self) -> list[int]:
        lo, hi = self.minimum, self.maximum
        candidates = [-1, 0, SQLITE_OVERFLOW]
        if lo is not None:
            candidates += [lo - 1, lo]
        if hi is not None:
            candidates += [hi, hi + 1]
        return sorted(set(candidates))

    def allows(self, value: int) -> bool:
        return (self.minimum is None or value >= self.minimum) and (self.maximum is None or value <= self.maximum)

    def refusal(self, value: int) -> str:
        """How a 422 for ``value`` (outside the bounds) says so (pydantic's words)."""
        if self.minimum is not None and value < self.minimum:
            return f"Input should be greater than or equal to {self.minimum}"
        return f"Input should be less than or equal to {self.maximum}"


def _resolve(doc: Schema, schema: Schema) -> Schema:
    while "$ref" in schema:
        node: Any = doc
        for part in schema["$ref"].removeprefix("#/").split("/"):
            node = node[part]
        schema = node
    return schema


def _members(doc: Schema, schema: Schema) -> list[Schema]:
    """A schema's alternatives (anyOf, oneOf), resolved; the schema itself when it has none."""
    s = _resolve(doc, schema)
    alternatives = s.get("anyOf") or s.get("oneOf")
    return [_resolve(doc, m) for m in alternatives] if alternatives else [s]


def _is_integer(schema: Schema) -> bool:
    kind = schema.get("type")
    return kind == "integer" or (isinstance(kind, list) and "integer" in kind)


def _bounds(schema: Schema) -> tuple[int | None, int | None]:
    lo = schema.get("minimum", schema["exclusiveMinimum"] + 1 if "exclusiveMinimum" in schema else None)
    hi = schema.get("maximum", schema["exclusiveMaximum"] - 1 if "exclusiveMaximum" in schema else None)
    return lo, hi


def _body_integers(doc: Schema, schema: Schema, steps: tuple[tuple[Schema, str], ...] = (),
                   depth: int = 0) -> Iterator[tuple[tuple[tuple[Schema, str], ...], Schema]]:
    if depth > 8:
        return
    for member in _members(doc, schema):
        if _is_integer(member) and steps:
            yield steps, member
        for key, prop in member.get("properties", {}).items():
            yield from _body_integers(doc, prop, (*steps, (member, key)), depth + 1)


def integer_spots(doc: Schema) -> list[IntegerSpot]:
    """Every integer every operation of the document takes."""
    spots = []
    for path, item in doc["paths"].items():
        for method, op in item.items():
            for param in op.get("parameters", []):
                for member in _members(doc, param.get("schema", {})):
                    if _is_integer(member):
                        spots.append(IntegerSpot(method, path, param["in"], param["name"], *_bounds(member)))
            for media, content in op.get("requestBody", {}).get("content", {}).items():
                where = "json" if media == "application/json" else "form"
                for steps, member in _body_integers(doc, content["schema"]):
                    spots.append(IntegerSpot(method, path, where, ".".join(key for _, key in steps),
                                             *_bounds(member), steps=steps))
    return spots


def example(doc: Schema, schema: Schema) -> Any:
    """A small valid value of a schema (its default, example, or least value; an object's required fields
    and its tags), or something close when the schema says too little."""
    s = _resolve(doc, schema)
    if "const" in s:
        return s["const"]
    if s.get("type") == "number" and "minimum" in s:  # the least: the shortest run, the smallest offset
        return s["minimum"]
    if "default" in s:
        return s["default"]
    if s.get("examples"):
        return s["examples"][0]
    if s.get("enum"):
        return s["enum"][0]
    alternatives = s.get("anyOf") or s.get("oneOf")
    if alternatives:
        present = [m for m in alternatives if _resolve(doc, m).get("type") != "null"]
        return example(doc, present[0]) if present else None
    kind = s.get("type")
    if kind == "object" or "properties" in s:
        required = set(s.get("required", []))
        return {k: example(doc, v) for k, v in s.get("properties", {}).items()
                if k in required or "const" in _resolve(doc, v)}
    if kind == "array":
        if "prefixItems" in s:
            return [example(doc, item) for item in s["prefixItems"]]
        return [example(doc, s.get("items", {})) for _ in range(s.get("minItems", 0))]
    if kind == "string":
        return "x" * max(1, s.get("minLength", 1))
    if kind in ("integer", "number"):
        return _bounds(s)[0] or 0
    if kind == "boolean":
        return False
    return None


def _nested(doc: Schema, steps: tuple[tuple[Schema, str], ...], value: Any) -> Any:
    if not steps:
        return value
    (obj_schema, key), rest = steps[0], steps[1:]
    obj = example(doc, obj_schema)
    obj[key] = _nested(doc, rest, value)
    return obj


def boundary_request(doc: Schema, spot: IntegerSpot, value: int, default_id: int = 1) -> dict[str, Any]:
    """httpx.request's arguments for the spot's operation with ``value`` there (1 for every other id)."""
    op = doc["paths"][spot.path][spot.method]
    path = spot.path
    for param in op.get("parameters", []):
        if param["in"] == "path":
            path = path.replace("{" + param["name"] + "}", str(value if spot.where == "path" and
                                                              spot.name == param["name"] else default_id))
    request: dict[str, Any] = {"method": spot.method.upper(), "url": path}
    if spot.where == "query":
        request["params"] = {spot.name: str(value)}
    content = op.get("requestBody", {}).get("content", {})
    if "application/json" in content:
        schema = content["application/json"]["schema"]
        body = _nested(doc, spot.steps, value) if spot.where == "json" else example(doc, schema)
        if spot.where == "json" and spot.steps[-1][1] in HEAVY_AT_MAXIMUM and value == spot.maximum:
            body["space"] = UNKNOWN_SPACE
            if len(spot.steps) > 1:
                body[spot.steps[0][1]]["space"] = UNKNOWN_SPACE
        request["json"] = body
    elif "multipart/form-data" in content:
        schema = _resolve(doc, content["multipart/form-data"]["schema"])
        data, files = {}, {}
        for key in schema.get("required", []):
            prop = _resolve(doc, schema["properties"][key])
            if prop.get("format") == "binary":
                files[key] = (f"{key}.csv", b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n", "text/csv")
            else:
                data[key] = str(value if spot.where == "form" and spot.name == key else example(doc, prop))
        request["data"], request["files"] = data, files
    return request


def _names_spot(problem: str, spot: IntegerSpot) -> bool:
    """Whether a 422's problem line is about the spot: its location holds the spot's keys in order (a
    tagged union adds its tag between them)."""
    where = problem.split(": ", 1)[0].split(".")
    want = [spot.where, spot.name] if spot.where in ("path", "query") else spot.name.split(".")
    it = iter(where)
    return all(any(part == key for part in it) for key in want)


def check_boundaries(url: str, headers: dict[str, str], doc: Schema,
                     on_request: Callable[[], None] | None = None) -> tuple[int, list[str]]:
    """Send every spot's boundary values; returns how many requests were sent and what went wrong."""
    failures: list[str] = []
    sent = 0
    with httpx.Client(base_url=url, headers=headers, timeout=60) as client:
        for spot in integer_spots(doc):
            for value in spot.values():
                request = boundary_request(doc, spot, value)
                sent += 1
                try:
                    r = client.request(**request)
                except httpx.TransportError as exc:  # the server dropped the connection: worse than a 500
                    failures.append(f"{spot.operation} {spot.where} {spot.name}={value} -> no answer: {exc!r}")
                    continue
                finally:
                    if on_request is not None:
                        on_request()
                what = f"{spot.operation} {spot.where} {spot.name}={value} -> {r.status_code}"
                if r.status_code >= 500:
                    failures.append(f"{what}: {r.text[:300]}")
                    continue
                body = r.json() if r.headers.get("content-type", "").startswith("application/json") else None
                if r.status_code >= 400 and not (isinstance(body, dict) and isinstance(body.get("error"), str)):
                    failures.append(f"{what}: not the service's error body: {r.text[:300]}")
                    continue
                problems = (body.get("problems") or []) if isinstance(body, dict) and r.status_code == 422 else []
                about = [p for p in problems if _names_spot(p, spot) and "than or equal to" in p]
                if spot.allows(value):
                    if about:
                        failures.append(f"{what}: a value within the document's bounds was refused: {about}")
                elif r.status_code != 422 or not any(spot.refusal(value) in p for p in about):
                    failures.append(f"{what}: expected a 422 saying {spot.refusal(value)!r}: {r.text[:300]}")
    return sent, failures
