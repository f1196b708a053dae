"""The study's best walker run again in place of a new controller under the floor (trials.repeats): after a grid
proposal's real preview is stored, and as a neighbour is recorded, on a real SQLite file."""

from __future__ import annotations

from pathlib import Path

from dogbo.jobs.models import SimJob
from dogbo.proposers.base import Proposal
from dogbo.studies.models import Study
from dogbo.trials import proposing, queries, withdrawal
from dogbo.trials.models import Trial
from dogbo.trials.study import revision as study_revision
from sqlalchemy import func, select

from tests.backend.trials.conftest import FALLS
from tests.backend.trials.test_withdrawal import _store, _study_with_trials, _walk, _with_variants

WALKER, CHEAPER_BUT_FELL = [0.16, 0.3, 0.1, -1000.0, -150.0], [0.2, 0.35, 0.1, -900.0, -150.0]


def _with_walkers(session, study: Study, data: Path, walker_preview: str) -> Trial:
    """Scored trials: a walker (cost 6.0, its preview stored), a cheaper one that fell when run again, a fall."""
    rows = [(WALKER, 6.0, False), (CHEAPER_BUT_FELL, 4.0, False), (CHEAPER_BUT_FELL, 90.0, True), (FALLS, 95.0, True)]
    scored = []
    for params, cost, fell in rows:
        t = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=params, grid_index=None,
                  origin="bo", status="completed", cost=cost, fell=fell, proposal={})
        session.add(t)
        session.flush()
        scored.append(t)
    _store(session, data, scored[0], walker_preview)
    return scored[0]


def _under_floor_after_its_preview(fallen_preview: str) -> str:
    """1 of 9 runs walked: P(walk) about 14% once folded in, up from the card's 10% (so not withdrawn for lowering
    it), yet under the floor (80% at the study's 10% fall risk)."""
    return _with_variants(fallen_preview, [True] + [False] * 7)


def test_a_proposal_left_under_the_floor_by_its_preview_gives_its_place_to_the_best_walker(
        db, tmp_path, fallen_preview):
    with db.session() as s:
        study, (t,) = _study_with_trials(s, [_walk(0.10, 0.9)])
        walker = _with_walkers(s, study, tmp_path, fallen_preview)
        before = queries.count(s, study.id)
        _store(s, tmp_path, t, _under_floor_after_its_preview(fallen_preview))
        walk = t.proposal["walk"]
        assert 0.10 < walk["probability"] < 0.5 and not withdrawal.lowered_under_limit(walk)
        assert t.status == "rejected" and t.withdrawn is True
        assert t.reason.startswith(f"withdrawn before approval: P(walk) {walk['probability']:.0%} is under 80%, the "
                                   "least a new controller is offered at under this study's fall risk")
        assert f"trial #{walker.number}, the best walker so far, is run again" in t.reason
        again = s.scalars(select(Trial).where(Trial.study_id == study.id, Trial.origin == "repeat")).one()
        assert again.number == queries.next_number(s, study.id) - 1
        assert again.origin == "repeat" and again.status == "proposed" and again.params == WALKER
        assert again.proposal["repeat_of"] == walker.number and again.proposal["in_place_of"] == t.number
        assert "cost 6.00" in again.proposal["why"] and "raise the fall risk" in again.proposal["why"]
        # The walker's own preview: the same controller on the same profile, nothing to simulate.
        assert again.preview_status == "done" and again.preview_path == walker.preview_path
        assert again.preview == walker.preview
        assert queries.count(s, study.id) == before  # the withdrawn one does not count, its replacement does
        assert t.proposal["replaced_by_repeat_of"] == walker.number


def test_without_a_walker_the_likeliest_new_controller_is_still_offered(db, tmp_path, fallen_preview):
    with db.session() as s:
        _, (t,) = _study_with_trials(s, [_walk(0.10, 0.9)])
        _store(s, tmp_path, t, _under_floor_after_its_preview(fallen_preview))
        assert t.status == "proposed" and t.withdrawn is False and t.proposal["walk"]["over_limit"] is True


def test_past_eight_in_a_row_a_study_with_a_walker_runs_it_again_rather_than_a_controller_under_the_floor(
        db, tmp_path, fallen_preview):
    with db.session() as s:
        study, trials = _study_with_trials(s, [_walk(0.95, 0.9)] * (withdrawal.MAX_IN_A_ROW + 1))
        walker = _with_walkers(s, study, tmp_path, fallen_preview)
        for t in trials:
            _store(s, tmp_path, t, fallen_preview)
        assert [t.withdrawn for t in trials] == [True] * (withdrawal.MAX_IN_A_ROW + 1)
        assert "another proposal takes its place" in trials[0].reason and "run again" in trials[-1].reason
        latest = s.scalars(select(Trial).where(Trial.study_id == study.id).order_by(Trial.number.desc())).first()
        assert latest.origin == "repeat" and latest.params == walker.params


def test_a_neighbour_under_the_floor_is_replaced_as_it_is_recorded(db, tmp_path, fallen_preview):
    """A neighbour's card holds its trial runs already: judged when the plan is recorded, with no preview job."""
    with db.session() as s:
        study, _ = _study_with_trials(s, [])
        walker = _with_walkers(s, study, tmp_path, fallen_preview)
        card = {**_walk(0.2, 0.9), "preview": "walked", "probability_before_preview": 0.25}
        plan = proposing.Plan(study.id, study_revision(s, study.id),
                              [Proposal(None, [0.3, 0.4, 0.05, -600.0, -100.0], "neighbourhood", {"walk": card})], None)
        (made,) = proposing.record_plan(s, proposing.TrialContext(tmp_path, jobs=None), plan, "test")  # type: ignore[arg-type]
        assert made.origin == "repeat" and made.params == walker.params
        skipped = s.scalars(select(Trial).where(Trial.origin == "neighbourhood")).one()
        assert skipped.withdrawn is True and skipped.status == "rejected" and skipped.preview_status == "none"
        assert s.scalar(select(func.count()).select_from(SimJob)) == 1  # the walker's preview only
