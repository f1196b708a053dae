"""Shared by the trials tests: a real preview simulation of a controller that falls."""

from __future__ import annotations

import pytest
from dogbo_sim.contract import JobSpec
from dogbo_sim.preview import PreviewJob, run_preview_json

FALLS = [1.0, 0.7, 0.1, -200.0, -50.0]  # a box corner: falls within a second


@pytest.fixture(scope="module")
def fallen_preview() -> str:
    spec = JobSpec(space="raibert5d", params=FALLS, profile="0.4x10", seconds=6.0)
    out = run_preview_json(PreviewJob(preview=spec).model_dump_json())
    assert '"fell":true' in out.replace(" ", "")
    return out
