"""The simulator's search around a known controller, in the real simulator (short runs)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from dogbo_sim.contract import JobSpec, evaluate
from dogbo_sim.grid_chunk import grid_row
from dogbo_sim.neighbourhood import NeighbourhoodJob, run_neighbourhood_json, search
from dogbo_sim.spaces import get_space
from pydantic import ValidationError

SPACE = get_space("raibert5d")
# A safe box narrower than the space's: every neighbour must stay inside it.
LOWER = [0.1, 0.25, 0.0, -1000.0, -200.0]
UPPER = [0.3, 0.4, 0.1, -600.0, -100.0]


def job(evaluations: int = 7, seed: int = 0) -> NeighbourhoodJob:
    return NeighbourhoodJob(centre=SPACE.defaults, trial=JobSpec(space="raibert5d", profile="0.5", seconds=2.0),
                            grid_window=JobSpec(space="raibert5d", profile="0.5", seconds=1.0),
                            lower=LOWER, upper=UPPER, evaluations=evaluations, sigma=0.1, seed=seed)


@pytest.fixture(scope="module")
def rows():
    return search(job())


def test_the_centre_comes_first_with_its_own_costs(rows):
    assert len(rows) == 7
    assert rows[0].params == SPACE.defaults
    centre = evaluate(JobSpec(space="raibert5d", params=SPACE.defaults, profile="0.5", seconds=2.0))
    assert rows[0].sim_cost == pytest.approx(centre.costs.simulation, rel=1e-12)
    assert rows[0].fell is centre.record.fell
    window = grid_row(evaluate(JobSpec(space="raibert5d", params=SPACE.defaults, profile="0.5", seconds=1.0)))
    assert rows[0].grid_row["phi"] == pytest.approx(window["phi"], rel=1e-12)


def test_neighbours_are_distinct_near_the_centre_and_inside_the_safe_box(rows):
    points = np.array([r.params for r in rows])
    assert np.all(points >= np.array(LOWER)) and np.all(points <= np.array(UPPER))
    assert len({tuple(p) for p in points}) == len(points)
    unit = (points - np.array(LOWER)) / (np.array(UPPER) - np.array(LOWER))
    assert np.abs(unit[1:] - unit[0]).max() < 0.6  # a local search, not the whole box
    assert len({r.sim_cost for r in rows}) > 1


def test_same_job_same_rows_and_the_json_worker_entry(rows):
    again = json.loads(run_neighbourhood_json(job().model_dump_json()))
    assert [r["params"] for r in again] == [r.params for r in rows]
    assert [r["sim_cost"] for r in again] == [r.sim_cost for r in rows]
    other = search(job(evaluations=3, seed=5))
    assert other[1].params != rows[1].params  # the seed moves the search


@pytest.mark.parametrize("fields, message", [
    ({"centre": [0.1, 0.3]}, "one value per parameter"),
    ({"upper": [0.3, 0.25, 0.1, -600.0, -100.0]}, "must exceed"),
    ({"evaluations": 0}, "greater than or equal to 1"),
    ({"sigma": 0.0}, "greater than 0"),
])
def test_bad_jobs_are_refused(fields, message):
    base = job().model_dump()
    with pytest.raises(ValidationError, match=message):
        NeighbourhoodJob.model_validate({**base, **fields})


def test_on_a_robust_table_the_cheapest_walkers_also_run_on_its_variants(rows):
    from dogbo_sim.neighbourhood import ROBUST_NEIGHBOURS
    from dogbo_sim.variants import uncertain_variants

    robust = search(job().model_copy(update={"variants": 2, "variants_seed": 4}))
    assert [r.params for r in robust] == [r.params for r in rows]  # the same search
    ran = [i for i, r in enumerate(robust) if r.variants_walked is not None]
    walkers = [i for i, r in enumerate(robust) if i > 0 and not r.fell]
    assert set(ran) == set(sorted(walkers, key=lambda i: robust[i].sim_cost)[:ROBUST_NEIGHBOURS])
    assert ran and 0 not in ran
    for i in ran:
        direct = [evaluate(JobSpec(space="raibert5d", params=robust[i].params, profile="0.5", seconds=2.0, variant=v))
                  for v in uncertain_variants(2, 4)]
        assert robust[i].variants_walked == sum(not r.record.fell for r in direct) and robust[i].variants == 2
    assert all(r.variants_walked is None for r in rows)
