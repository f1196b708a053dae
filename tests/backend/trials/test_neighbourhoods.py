"""A baseline that fell on the robot lends no neighbours and is not waited for; the study searches around its first
walker instead (trials.neighbourhoods), on a real SQLite file with a real search's rows."""

from __future__ import annotations

import json

import pytest
from dogbo.jobs.models import SimJob
from dogbo.trials import neighbourhoods
from dogbo.trials.models import Trial
from dogbo_sim.spaces import get_space

from tests.backend.trials.test_withdrawal import _study_with_trials

WALKER = [0.16, 0.3, 0.1, -1000.0, -150.0]


class Enqueued:
    """The jobs service's ``enqueue`` as the search needs it: a SimJob row (nothing is submitted)."""

    def __init__(self) -> None:
        self.kinds: list[tuple[str, int]] = []

    def enqueue(self, session, kind: str, trial_id: int, spec_json: str) -> SimJob:
        job = SimJob(kind=kind, trial_id=trial_id)
        session.add(job)
        session.flush()
        self.kinds.append((kind, trial_id))
        return job


def _baseline_with_search(s, tmp_path, status: str, fell: bool | None, excluded: bool = False):
    study, _ = _study_with_trials(s, [])
    study.neighbourhood = 2
    cost = None if fell is None else 95.0 if fell else 6.0
    base = Trial(study_id=study.id, number=1, params=get_space("raibert5d").defaults, origin="baseline",
                 status="proposed" if fell is None else "completed", cost=cost, fell=fell, excluded=excluded,
                 proposal={})
    s.add(base)
    s.flush()
    s.add(SimJob(kind=neighbourhoods.KIND, trial_id=base.id, status=status))
    path = neighbourhoods.path(tmp_path, base.id)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps([{"params": p, "sim_cost": 5.0, "fell": False} for p in (base.params, WALKER)]))
    s.flush()
    return study, base


@pytest.mark.parametrize("fell, excluded, lends", [(None, False, True), (False, False, True), (True, False, False),
                                                   (True, True, True)])
def test_a_baseline_lends_its_neighbours_unless_it_fell_on_the_robot(db, tmp_path, fell, excluded, lends):
    """Unscored, walked, or its fall excluded from the model (not the controller's doing): its neighbours count."""
    with db.session() as s:
        study, _ = _baseline_with_search(s, tmp_path, "done", fell, excluded)
        nearby = neighbourhoods.load(s, tmp_path, study, [])
        assert (nearby is not None) is lends
        if lends:
            assert nearby.points.tolist()[1] == WALKER
        assert neighbourhoods.has_search(s, study) is lends


def test_a_study_does_not_wait_for_the_search_around_a_baseline_that_fell(db, tmp_path):
    with db.session() as s:
        study, base = _baseline_with_search(s, tmp_path, "pending", None)
        assert neighbourhoods.waiting_for(s, study) is base
        base.status, base.cost, base.fell = "completed", 95.0, True
        s.flush()
        assert neighbourhoods.waiting_for(s, study) is None


def test_after_a_fallen_baseline_the_study_searches_around_its_first_walker(db, tmp_path):
    with db.session() as s:
        study, _ = _baseline_with_search(s, tmp_path, "done", True)
        jobs = Enqueued()
        assert neighbourhoods.search_around_walker(s, jobs, study) is None  # no walker yet
        walker = Trial(study_id=study.id, number=2, params=WALKER, grid_index=3, origin="grid", status="completed",
                       cost=6.0, fell=False, proposal={})
        s.add(walker)
        s.flush()
        assert neighbourhoods.search_around_walker(s, jobs, study) is walker
        assert jobs.kinds == [(neighbourhoods.KIND, walker.id)]
        assert walker.proposal["neighbourhood"] == {"status": "pending", "simulations": 2}
        assert neighbourhoods.search_around_walker(s, jobs, study) is None  # one search around a walker


def test_after_a_rejected_baseline_the_study_searches_around_its_first_walker(db, tmp_path):
    """A baseline the operator will not run lends no neighbours (``load``) and is no search either."""
    with db.session() as s:
        study, base = _baseline_with_search(s, tmp_path, "done", None)
        base.status = "rejected"
        s.flush()
        assert neighbourhoods.load(s, tmp_path, study, []) is None and not neighbourhoods.has_search(s, study)
