"""A proposal whose preview fell under the study's fall risk is withdrawn by the server (trials.withdrawal),
from a real preview simulation stored into a real SQLite file."""

from __future__ import annotations

from pathlib import Path

import pytest
from dogbo.jobs.models import SimJob
from dogbo.proposers.base import Proposal
from dogbo.proposers.walk_model import PRIOR_STRENGTH
from dogbo.studies.models import Study
from dogbo.trials import previews, proposing, queries, withdrawal
from dogbo.trials.models import Trial
from dogbo.trials.study import revision as study_revision
from dogbo_sim.contract import JobSpec
from dogbo_sim.preview import PreviewJob, PreviewOutcome, run_preview_json
from dogbo_sim.spaces import get_space
from sqlalchemy import func, select

FALLS = [1.0, 0.7, 0.1, -200.0, -50.0]  # a box corner: falls within a second


@pytest.fixture(scope="module")
def fallen_preview() -> str:
    spec = JobSpec(space="raibert5d", params=FALLS, profile="0.4x10", seconds=6.0)
    out = run_preview_json(PreviewJob(preview=spec).model_dump_json())
    assert '"fell":true' in out.replace(" ", "")
    return out


def _walk(probability: float, limit: float | None) -> dict:
    return {"probability": probability, "limit": limit, "over_limit": limit is not None and probability < limit,
            "reason": "test", "table": {"walked": 9, "runs": 9}, "calibrated": probability,
            "nearby": {"walked": 0.0, "fell": 0.0}, "prior_strength": PRIOR_STRENGTH, "preview": None,
            "probability_before_preview": None}


def _study_with_trials(session, walks: list[dict | None], fall_risk: float = 0.1) -> tuple[Study, list[Trial]]:
    space = get_space("raibert5d")
    study = Study(name=f"withdrawal {fall_risk} {len(walks)}", space="raibert5d", safe_lower=list(space.lower),
                  safe_upper=list(space.upper), profile="0.4x10", seconds=6.0, cost_kind="hardware", kernel="dog_cost",
                  hyper_policy="gated", robot={"kind": "hardware"}, trial_budget=10, fall_risk=fall_risk)
    session.add(study)
    session.flush()
    trials = []
    for n, walk in enumerate(walks, start=1):
        t = Trial(study_id=study.id, number=n, params=FALLS, grid_index=n, origin="bo", status="proposed",
                  proposal={"walk": walk} if walk else {})
        session.add(t)
        trials.append(t)
    session.flush()
    return study, trials


def _store(session, data: Path, trial: Trial, result_json: str) -> None:
    job = SimJob(kind=previews.KIND, trial_id=trial.id)
    session.add(job)
    session.flush()
    previews.store(session, data, job, result_json)


def test_a_fallen_preview_under_the_limit_withdraws_the_proposal_naming_why(db, tmp_path, fallen_preview):
    with db.session() as s:
        study, (t,) = _study_with_trials(s, [_walk(0.95, 0.9)])
        _store(s, tmp_path, t, fallen_preview)
        assert t.status == "rejected" and t.withdrawn is True
        assert t.proposal["walk"]["preview"] == "fell"
        assert t.proposal["walk"]["probability"] == pytest.approx(0.95 * PRIOR_STRENGTH / (PRIOR_STRENGTH + 1))
        assert "preview fell" in t.reason and "95%" in t.reason and "90%" in t.reason
        assert queries.count(s, study.id) == 0  # not counted against the budget


def _with_variants(preview_json: str, walked: list[bool]) -> str:
    """The preview's outcome as a robust preview's, its variants' runs as given."""
    return PreviewOutcome.model_validate_json(preview_json).model_copy(update={"variants_walked": walked}) \
        .model_dump_json()


def test_a_robust_preview_withdraws_by_its_share_of_walking_runs_not_by_the_nominal_run(db, tmp_path,
                                                                                           fallen_preview):
    with db.session() as s:
        study, (few, most) = _study_with_trials(s, [_walk(0.95, 0.9), _walk(0.95, 0.9)])
        _store(s, tmp_path, few, _with_variants(fallen_preview, [True, True] + [False] * 6))  # 2 of 9 walked
        assert few.status == "rejected" and few.withdrawn is True
        assert few.proposal["walk"]["trial_runs"] == {"walked": 2, "of": 9}
        assert "walked on 2 of 9 runs" in few.reason
        assert few.preview["runs"] == {"walked": 2, "of": 9}
        # The nominal run fell, but 7 of the 8 variants held the whole profile: the share says it walks.
        _store(s, tmp_path, most, _with_variants(fallen_preview, [True] * 7 + [False]))
        assert most.status == "proposed" and most.withdrawn is False
        assert most.proposal["walk"]["preview"] == "fell" and most.proposal["walk"]["probability"] > 0.9
        # Its runs reach the walk model with the trial (the robot's own calibration of them).
        most.status, most.cost = "completed", 95.0
        s.flush()
        (obs,) = queries.observations(s, study, None)
        assert obs.trial_runs == (7, 9)


@pytest.mark.parametrize("walk, risk", [(None, 0.1), (_walk(0.95, None), 1.0)])
def test_without_a_walk_prediction_or_a_limit_nothing_is_withdrawn(db, tmp_path, fallen_preview, walk, risk):
    with db.session() as s:
        study, (t,) = _study_with_trials(s, [walk], fall_risk=risk)
        _store(s, tmp_path, t, fallen_preview)
        assert t.status == "proposed" and t.withdrawn is False
        assert queries.count(s, study.id) == 1


def test_an_approved_trial_is_never_withdrawn(db, tmp_path, fallen_preview):
    with db.session() as s:
        _, (t,) = _study_with_trials(s, [_walk(0.95, 0.9)])
        t.status = "approved"
        _store(s, tmp_path, t, fallen_preview)
        assert t.status == "approved" and t.withdrawn is False
        assert t.proposal["walk"]["over_limit"] is True  # the card still says it


def test_past_eight_in_a_row_the_proposal_is_offered_with_its_risk(db, tmp_path, fallen_preview):
    with db.session() as s:
        study, trials = _study_with_trials(s, [_walk(0.95, 0.9)] * (withdrawal.MAX_IN_A_ROW + 1))
        for t in trials:
            _store(s, tmp_path, t, fallen_preview)
        assert [t.withdrawn for t in trials] == [True] * withdrawal.MAX_IN_A_ROW + [False]
        assert trials[-1].status == "proposed" and trials[-1].proposal["walk"]["over_limit"] is True
        assert withdrawal.in_a_row(s, study.id) == 0
        assert withdrawal.in_a_row(s, study.id, before=trials[-1].number) == withdrawal.MAX_IN_A_ROW


# ------------------------------------------------------------------ under the floor: the best walker again (repeats)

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
    it), yet under 50%."""
    return _with_variants(fallen_preview, [True] + [False] * 7)


def test_a_proposal_left_under_half_by_its_preview_gives_its_place_to_the_best_walker(db, tmp_path, fallen_preview):
    with db.session() as s:
        study, (t,) = _study_with_trials(s, [_walk(0.10, 0.9)])
        walker = _with_walkers(s, study, tmp_path, fallen_preview)
        before = queries.count(s, study.id)
        _store(s, tmp_path, t, _under_floor_after_its_preview(fallen_preview))
        walk = t.proposal["walk"]
        assert 0.10 < walk["probability"] < 0.5 and not withdrawal.lowered_under_limit(walk)
        assert t.status == "rejected" and t.withdrawn is True
        assert t.reason.startswith(f"withdrawn before approval: P(walk) {walk['probability']:.0%} is under 50%")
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


def test_past_eight_in_a_row_a_study_with_a_walker_runs_it_again_rather_than_a_controller_under_half(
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


def test_a_neighbour_under_half_is_replaced_as_it_is_recorded(db, tmp_path, fallen_preview):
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
