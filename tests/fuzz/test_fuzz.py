"""Schemathesis over the whole OpenAPI document against a real server (a real SQLite file and worker
process): no input may get a 5xx, and every answer must match what the document declares (status code,
content type, body schema). The server holds a study, a grid and trials first, so that ids in paths hit
real rows as well as missing ones.

Deterministic: hypothesis draws the same cases on every run (``derandomize``, no example database), so a
fresh clone fails or passes as CI did. What a random draw can miss, every integer's bounds, is sent on
purpose to every operation (``dogbo.fuzzing.check_boundaries``). ``benchmarks/fuzz.py`` runs the long random
fuzz, with many more cases and a new seed each time."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from dogbo.fuzzing import (
    Tally,
    check_boundaries,
    fuzz_operation,
    integer_spots,
    new_token,
    operation_name,
    operations,
    seed_server,
)
from dogbo.testing import RunningServer, start_server

EXAMPLES_PER_OPERATION = 40

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def fuzz_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[RunningServer, dict, dict]]:
    """A server and two operator tokens of its own (one per test: the cases revoke tokens)."""
    srv = start_server(tmp_path_factory.mktemp("fuzz") / "data", workers=1)
    try:
        yield srv, new_token(srv, "boundaries"), new_token(srv, "fuzz")
    finally:
        srv.stop()


def test_every_integer_at_its_bounds_and_past_them(fuzz_server):
    """Every integer of every operation at minimum - 1, minimum, -1, 0, maximum, maximum + 1 and 2**63: a 422
    naming the field and the bound past a bound, no 5xx anywhere (an id at the maximum, a version whose + 1
    is stored, a seed, a grid size, a model variant's delay in a study's grid)."""
    srv, headers, _ = fuzz_server
    seed_server(srv, "boundaries")
    doc = httpx.get(f"{srv.url}/openapi.json").json()
    spots = integer_spots(doc)
    by_place = {(s.operation, s.where, s.name) for s in spots}
    assert {("PATCH /api/v1/trials/{trial_id}/notes", "json", "notes_version"),
            ("PATCH /api/v1/trials/{trial_id}/notes", "path", "trial_id"),
            ("POST /api/v1/trials/{trial_id}/result/log", "form", "version"),
            ("GET /api/v1/studies/{study_id}/trials", "query", "offset"),
            ("POST /api/v1/studies", "json", "grid.variant.noise_seed"),
            ("POST /api/v1/studies", "json", "robot.perturbed_seed"),
            ("POST /api/v1/grids", "json", "size")} <= by_place
    assert all(s.minimum is not None and s.maximum is not None for s in spots), \
        [s for s in spots if s.minimum is None or s.maximum is None]  # no integer the API takes is unbounded
    sent, failures = check_boundaries(srv.url, headers, doc)
    assert not failures, "\n".join(failures[:20])
    assert sent == sum(len(s.values()) for s in spots) and sent > 300


def test_no_input_gets_a_server_error_or_an_undeclared_answer(fuzz_server):
    srv, _, headers = fuzz_server
    seed_server(srv, "fuzz cases")  # rows of its own, whatever the boundary test did to the first ones
    ops = operations(srv.url)
    names = {operation_name(op) for op in ops}
    assert {"POST /api/v1/grids", "GET /api/v1/grids/{grid_id}/points", "POST /api/v1/studies",
            "POST /api/v1/trials/{trial_id}/result/log"} <= names
    tally = Tally()
    for op in ops:
        fuzz_operation(op, srv.url, headers, tally, EXAMPLES_PER_OPERATION)
    assert not tally.failures, "\n".join(tally.failures[:10])
    assert set(tally.cases) == names, names - set(tally.cases)  # every operation was fuzzed
    assert sum(tally.cases.values()) >= 1000, tally.cases
    assert tally.statuses[200] + tally.statuses[201] > 50, tally.statuses  # real rows were read and written
