"""Schemathesis over the whole OpenAPI document against a real server (a real SQLite file and worker
process): no input may get a 5xx, and every answer must match what the document declares (status code,
content type, body schema). The server holds a study, a grid and trials first, so that ids in paths hit
real rows as well as missing ones."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
import schemathesis
from dogbo.testing import start_server
from hypothesis import HealthCheck, Phase, given, settings
from schemathesis.checks import (
    content_type_conformance,
    not_a_server_error,
    response_schema_conformance,
    status_code_conformance,
)
from schemathesis.core.failures import FailureGroup

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]
EXAMPLES_PER_OPERATION = 40
# Grids the fuzzer asks for are capped at this size: 40 grids of up to a million points would write gigabytes
# of tables. The size bound itself is tested in test_bad_inputs.
FUZZ_GRID_SIZE = 512
# Operations that can revoke the fuzzer's own token run last.
LAST = ("DELETE /api/v1/tokens/{token_id}", "POST /api/v1/logout")

pytestmark = pytest.mark.slow


def seed(srv) -> None:
    with srv.client() as api:
        study = api.create_study({"name": "fuzz", "space": "raibert5d", "profile": "0.4x10", "seconds": 2,
                                  "grid": {"space": "raibert5d", "size": 32, "seconds": 1.0},
                                  "robot": {"kind": "stand-in", "perturbed_seed": 3}})
        for i in range(3):
            t = api.add_manual_trial(study.id, [0.5, 0.3, 0.0, -1000, -150 + i])
            if i:
                t = api.approve(t.id, t.version)
            if i == 2:
                api.start(t.id, t.version)


def cap_grid_sizes(body: object) -> None:
    if isinstance(body, dict):
        for key, value in body.items():
            if key == "size" and isinstance(value, int) and value > FUZZ_GRID_SIZE:
                body[key] = FUZZ_GRID_SIZE
            cap_grid_sizes(value)


def fuzz_operation(op: object, name: str, url: str, auth: dict, cases: Counter[str], statuses: Counter[int],
                   failures: list[str]) -> None:
    @settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(case=op.as_strategy())  # type: ignore[attr-defined]
    def fuzz(case: schemathesis.Case) -> None:
        cap_grid_sizes(case.body)
        response = case.call(base_url=url, headers=auth, timeout=60)
        cases[name] += 1
        statuses[response.status_code] += 1
        try:
            case.validate_response(response, checks=CHECKS)
        except FailureGroup as exc:
            failures.append(f"{name} -> {response.status_code}: {exc}"[:600])

    fuzz()


def test_no_input_gets_a_server_error_or_an_undeclared_answer(tmp_path: Path):
    srv = start_server(tmp_path / "data", workers=1)
    try:
        seed(srv)
        schema = schemathesis.openapi.from_url(f"{srv.url}/openapi.json")
        operations = sorted((r.ok() for r in schema.get_all_operations()),
                            key=lambda op: f"{op.method.upper()} {op.path}" in LAST)
        names = {f"{op.method.upper()} {op.path}" for op in operations}
        assert {"POST /api/v1/grids", "GET /api/v1/grids/{grid_id}/points", "POST /api/v1/studies",
                "POST /api/v1/trials/{trial_id}/result/log"} <= names
        cases: Counter[str] = Counter()
        statuses: Counter[int] = Counter()
        failures: list[str] = []
        auth = {"Authorization": f"Bearer {srv.token}"}
        for op in operations:
            fuzz_operation(op, f"{op.method.upper()} {op.path}", srv.url, auth, cases, statuses, failures)
        assert not failures, "\n".join(failures[:10])
        assert sum(cases.values()) >= 1000, cases
        assert statuses[200] + statuses[201] > 50, statuses  # not only errors: real rows were read and written
    finally:
        srv.stop()
