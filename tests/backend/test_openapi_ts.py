"""The UI's TypeScript types are those the OpenAPI document gives (regenerate: python -m dogbo.openapi_ts)."""

from __future__ import annotations

from dogbo.openapi_ts import TS_FILE, render, service_document, ts_type


def test_the_committed_types_are_current() -> None:
    assert TS_FILE.read_text() == render(service_document()), "run: python -m dogbo.openapi_ts"


def test_statuses_reach_the_ui_as_value_lists() -> None:
    text = TS_FILE.read_text()
    assert ('export const TrialStatus = ["proposed", "approved", "rejected", "running", "completed", "aborted", '
            '"failed"] as const;') in text
    assert "export type TrialStatus = (typeof TrialStatus)[number];" in text
    assert "  status: TrialStatus;" in text and "  actions: TrialAction[];" in text


def test_schema_shapes() -> None:
    assert ts_type({"anyOf": [{"type": "number"}, {"type": "null"}]}) == "number | null"
    assert ts_type({"type": "array", "items": {"anyOf": [{"type": "string"}, {"type": "integer"}]}}) == (
        "(string | number)[]")
    assert ts_type({"type": "object", "additionalProperties": {"type": "integer"}}) == "Record<string, number>"
    assert ts_type({"type": "array", "prefixItems": [{"type": "number"}, {"type": "string"}]}) == "[number, string]"
    assert ts_type({"enum": ["a", "b"]}) == '"a" | "b"' and ts_type({"const": "x"}) == '"x"'
    assert ts_type({"$ref": "#/components/schemas/TrialOut"}) == "TrialOut" and ts_type({}) == "unknown"
