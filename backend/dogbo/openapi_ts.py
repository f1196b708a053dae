"""The UI's TypeScript types, generated from the service's OpenAPI document: every schema of
``components.schemas`` as an interface or a type, and each enum (the statuses, ``dogbo.statuses``) also as a
constant array of its values, so the UI never copies a status list; and ``Operations``, each operation of the API
by ``"METHOD /path"`` (under /api/v1, path parameters in braces) with its request body and its answer, which the
UI's client (``api.ts``) is typed by.

``python -m dogbo.openapi_ts`` rewrites ``frontend/src/api-types.ts``; ``tests/backend/test_openapi_ts.py``
fails while the committed file is not what the document gives. (openapi-typescript needs TypeScript 5's
compiler API, which the TypeScript 7 the UI builds with does not have.)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

TS_FILE = Path(__file__).resolve().parents[2] / "frontend" / "src" / "api-types.ts"
HEADER = ("// Generated from the OpenAPI document by `python -m dogbo.openapi_ts`: do not edit.\n"
          "// tests/backend/test_openapi_ts.py checks that it is current.\n")
Schema = dict[str, Any]


def _literal(value: object) -> str:
    return json.dumps(value)


def _union(parts: list[str]) -> str:
    unique = list(dict.fromkeys(parts))
    return " | ".join(unique) if unique else "never"


def _name(ref: str) -> str:
    return ref.rsplit("/", 1)[-1]


def ts_type(schema: Schema | bool) -> str:
    """The TypeScript type of a JSON schema (the subset pydantic and FastAPI emit)."""
    if schema is True or schema == {}:
        return "unknown"
    assert isinstance(schema, dict)
    if "$ref" in schema:
        return _name(schema["$ref"])
    for key in ("anyOf", "oneOf"):
        if key in schema:
            return _union([ts_type(s) for s in schema[key]])
    if "allOf" in schema:
        return " & ".join(ts_type(s) for s in schema["allOf"])
    if "const" in schema:
        return _literal(schema["const"])
    if "enum" in schema:
        return _union([_literal(v) for v in schema["enum"]])
    kind = schema.get("type")
    if isinstance(kind, list):
        return _union([ts_type({**schema, "type": k}) for k in kind])
    if kind in ("integer", "number"):
        return "number"
    if kind in ("string", "boolean", "null"):
        return kind
    if kind == "array":
        if "prefixItems" in schema:
            return "[" + ", ".join(ts_type(s) for s in schema["prefixItems"]) + "]"
        item = ts_type(schema.get("items", {}))
        return f"({item})[]" if " " in item else f"{item}[]"
    if kind == "object" or "properties" in schema:
        return _object(schema, indent="")
    return "unknown"


def _object(schema: Schema, indent: str) -> str:
    properties: dict[str, Schema] = schema.get("properties", {})
    extra = schema.get("additionalProperties")
    if not properties:
        return f"Record<string, {ts_type(extra) if isinstance(extra, dict) else 'unknown'}>"
    required = set(schema.get("required", []))
    lines = ["{"]
    for name, prop in properties.items():
        if "description" in prop:
            lines.append(f"{indent}  /** {_comment(prop['description'])} */")
        optional = "" if name in required else "?"
        lines.append(f"{indent}  {name}{optional}: {ts_type(prop)};")
    if isinstance(extra, dict):
        lines.append(f"{indent}  [key: string]: unknown;")
    lines.append(f"{indent}}}")
    return "\n".join(lines)


def _comment(text: str) -> str:
    return " ".join(text.replace("*/", "* /").split())


def _declaration(name: str, schema: Schema) -> str:
    doc = f"/** {_comment(schema['description'])} */\n" if "description" in schema else ""
    if "enum" in schema:
        values = ", ".join(_literal(v) for v in schema["enum"])
        return (f"{doc}export const {name} = [{values}] as const;\n"
                f"export type {name} = (typeof {name})[number];\n")
    if schema.get("type") == "object" and schema.get("properties"):
        return f"{doc}export interface {name} {_object(schema, indent='')}\n"
    return f"{doc}export type {name} = {ts_type(schema)};\n"


API_PREFIX = "/api/v1"


def _body(op: Schema) -> str:
    """An operation's request body: its JSON schema's type, FormData for a form (a file upload), never for none."""
    content = op.get("requestBody", {}).get("content", {})
    if "application/json" in content:
        return ts_type(content["application/json"].get("schema", {}))
    return "FormData" if "multipart/form-data" in content else "never"


def _response(op: Schema) -> str:
    """An operation's answer: its JSON schema's type, string for text only (HTML), null for no body."""
    answers = [v for k, v in sorted(op.get("responses", {}).items()) if k.startswith("2")]
    content = answers[0].get("content", {}) if answers else {}
    if "application/json" in content:
        return ts_type(content["application/json"].get("schema", {}))
    return "string" if content else "null"


def _operations(document: Schema) -> str:
    lines = ["/** Each operation of the API under /api/v1: its request body and its answer. */",
             "export interface Operations {"]
    for path, item in document.get("paths", {}).items():
        if not path.startswith(API_PREFIX):
            continue
        for method, op in item.items():
            key = f"{method.upper()} {path.removeprefix(API_PREFIX)}"
            lines.append(f'  "{key}": {{ body: {_body(op)}; response: {_response(op)} }};')
    return "\n".join([*lines, "}"]) + "\n"


def render(document: Schema) -> str:
    """The TypeScript module for an OpenAPI document."""
    schemas: dict[str, Schema] = document.get("components", {}).get("schemas", {})
    return (HEADER + "".join(f"\n{_declaration(name, schemas[name])}" for name in sorted(schemas))
            + "\n" + _operations(document))


def service_document() -> Schema:
    from dogbo.core.config import Settings
    from dogbo.service.app import create_app

    return create_app(Settings(data_dir=Path("/nonexistent"))).openapi()


def main() -> None:
    TS_FILE.write_text(render(service_document()))
    print(f"wrote {TS_FILE}", file=sys.stderr)


if __name__ == "__main__":
    main()
