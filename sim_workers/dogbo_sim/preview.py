"""A trial's preview job: the trial's own run (trajectory kept), for a trial off the grid its grid row, and on a
robust table the same run on the table's model variants. What simulation workers run for previews.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dogbo_sim.contract import JobResult, JobSpec, iter_batch
from dogbo_sim.grid_chunk import grid_row
from dogbo_sim.variants import uncertain_variants


class PreviewJob(BaseModel):
    """A trial's preview (the full-length run, trajectory kept) and, for a trial off the grid, the grid's
    own spec for its parameters, so the optimizer sees that controller's grid row.

    ``variants`` = K > 0 makes it a robust preview: the same run (no trajectory) also on the K model variants of
    a robust table (``uncertain_variants(K, variants_seed)``, the table's own). The table's 5 s window at one
    speed cannot tell a fragile walker from a robust one; the trial's whole profile on the variants can
    (benchmarks/robust_preview_probe.py: AUC 0.81 for the robots' outcomes against 0.67 for the nominal run)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    preview: JobSpec
    grid_window: JobSpec | None = None
    variants: int = Field(0, ge=0, le=64)
    variants_seed: int = Field(0, ge=0, le=2**53 - 1)


class PreviewOutcome(BaseModel):
    preview: JobResult
    grid_row: dict[str, float | None] | None = None
    variants_walked: list[bool] = []  # per variant of a robust preview, in order: did the trial's run walk


def run_preview_json(job_json: str) -> str:
    """``PreviewJob`` JSON in, ``PreviewOutcome`` JSON out (what workers run for previews)."""
    job = PreviewJob.model_validate_json(job_json)
    from dogbo_sim.simulation import Simulator  # loads pybullet: only where a run is made

    with Simulator() as sim:
        results = list(iter_batch([job.preview] + ([job.grid_window] if job.grid_window else []), sim))
        plain = job.preview.model_copy(update={"trajectory_hz": None, "keep_log": False})
        runs = [plain.model_copy(update={"variant": v}) for v in uncertain_variants(job.variants, job.variants_seed)]
        walked = [not r.record.fell for r in iter_batch(runs, sim)]
    row = None
    if job.grid_window is not None:
        row = {k: (None if np.isnan(v) else v) for k, v in grid_row(results[1]).items()}
    return PreviewOutcome(preview=results[0], grid_row=row, variants_walked=walked).model_dump_json()
