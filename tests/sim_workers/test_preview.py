"""A trial's preview job (dogbo_sim.preview): the trial's own run, and on a robust table its table's variants."""

from __future__ import annotations

from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.preview import PreviewJob, PreviewOutcome, run_preview_json
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import uncertain_variants


def test_a_robust_preview_runs_the_trials_own_spec_on_the_tables_variants():
    space = get_space("raibert5d")
    # The defaults walk the nominal model; the variants (weaker motors, slipperier floors) do not all hold them.
    spec = JobSpec(space="raibert5d", params=space.defaults, profile="0.4x4", seconds=4.0, trajectory_hz=30.0)
    out = PreviewOutcome.model_validate_json(run_preview_json(
        PreviewJob(preview=spec, variants=4, variants_seed=7).model_dump_json()))
    direct = [evaluate(spec.model_copy(update={"variant": v, "trajectory_hz": None}))
              for v in uncertain_variants(4, 7)]
    assert out.variants_walked == [not r.record.fell for r in direct]
    assert out.preview.record.fell == evaluate(spec).record.fell and out.preview.trajectory  # kept for the replay
    plain = PreviewOutcome.model_validate_json(run_preview_json(PreviewJob(preview=spec).model_dump_json()))
    assert plain.variants_walked == []
