"""The robust DoG table: each nominal walker run again on model variants (grid_chunk.ROBUST_COLUMNS)."""

from __future__ import annotations

import numpy as np
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.grid_chunk import COLUMNS, ROBUST_COLUMNS, run_grid_chunk
from dogbo_sim.landscape import sobol_points
from dogbo_sim.variants import UNCERTAIN_RANGES, ModelVariant, uncertain_variants, unlike_robot


def test_the_share_of_walking_variants_matches_a_direct_simulation_of_each():
    points = sobol_points("raibert5d", 12, 3)
    table = run_grid_chunk("raibert5d", points, "0.5", 2.0, variants=3, variants_seed=5)
    assert set(table) == set(COLUMNS) | set(ROBUST_COLUMNS)
    variants = uncertain_variants(3, 5)
    walkers = np.flatnonzero(table["fell"] == 0)
    assert len(walkers) >= 2  # the check below has something to compare
    for i in walkers:
        runs = [evaluate(JobSpec(space="raibert5d", params=list(points[i]), profile="0.5", seconds=2.0, variant=v))
                for v in variants]
        assert table["variants_walked"][i] == sum(not r.record.fell for r in runs)
        assert table["phi_low"][i] == min(r.dog.phi for r in runs)
        assert table["phi_spread"][i] == np.std([r.dog.phi for r in runs])
    fallers = table["fell"] == 1
    assert np.all(table["variants_walked"][fallers] == 0)  # not run: counted as falling on every variant
    assert np.all(table["variants"] == 3)
    plain = run_grid_chunk("raibert5d", points, "0.5", 2.0)
    assert set(plain) == set(COLUMNS) and np.array_equal(plain["phi"], table["phi"])


def test_the_variants_span_every_uncertain_range_and_are_the_same_for_a_seed():
    variants = uncertain_variants(8, 0)
    assert variants == uncertain_variants(8, 0) and variants != uncertain_variants(8, 1)
    nominal = ModelVariant()
    friction = sorted(v.ground_friction for v in variants)
    lo, hi = UNCERTAIN_RANGES["ground_friction"]
    # a Latin hypercube: one variant in each eighth of the range
    assert all(lo + k * (hi - lo) / 8 <= f <= lo + (k + 1) * (hi - lo) / 8 for k, f in enumerate(friction))
    torque = [v.torque_limit / nominal.torque_limit for v in variants]
    assert min(torque) >= 0.6 and max(torque) <= 1.0 and max(torque) - min(torque) > 0.3
    assert len({v.noise_seed for v in variants}) == 8
    held_out = unlike_robot(1)
    assert held_out.torque_limit < nominal.torque_limit and held_out.control_delay_ms >= 2
