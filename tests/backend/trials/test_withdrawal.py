"""A proposal whose preview fell under the study's fall risk is withdrawn by the server (trials.withdrawal),
from a real preview simulation stored into a real SQLite file."""

from __future__ import annotations

from pathlib import Path

import pytest
from dogbo.jobs.models import SimJob
from dogbo.proposers.walk_model import PRIOR_STRENGTH
from dogbo.studies.models import Study
from dogbo.trials import previews, queries, withdrawal
from dogbo.trials.models import Trial
from dogbo_sim.preview import PreviewOutcome
from dogbo_sim.spaces import get_space

from tests.backend.trials.conftest import FALLS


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
