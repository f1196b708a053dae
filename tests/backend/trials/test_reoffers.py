"""A study with no walker offers, at a streak of withdrawals' end, the streak's likeliest proposal (trials.reoffers);
from real preview simulations stored into a real SQLite file."""

from __future__ import annotations

from dogbo.trials import queries, replacements, withdrawal
from dogbo.trials.models import Trial
from sqlalchemy import select

from tests.backend.trials.test_repeats import _with_walkers
from tests.backend.trials.test_withdrawal import _store, _study_with_trials, _walk, _with_variants

# Of the 8 variants, how many held the trial's profile (the nominal run falls in every one): the third is the
# streak's likeliest.
SHARES = [1, 2, 4, 0, 3, 1, 2, 0]


def _distinct(trials: list[Trial]) -> None:
    """Each trial its own controller (the previews are FALLS' whatever the params: the share decides)."""
    for t in trials:
        t.params = [*t.params[:3], -1000.0 + 10.0 * t.number, -150.0]


def _streak(s, tmp_path, fallen_preview, walks: list[dict]) -> tuple[object, list[Trial]]:
    study, trials = _study_with_trials(s, walks)
    _distinct(trials)
    for t, k in zip(trials, [*SHARES, 0], strict=False):
        _store(s, tmp_path, t, _with_variants(fallen_preview, [True] * k + [False] * (8 - k)))
    return study, trials


def test_without_a_walker_the_streaks_likeliest_is_offered_again_in_place_of_its_last(db, tmp_path, fallen_preview):
    with db.session() as s:
        study, trials = _streak(s, tmp_path, fallen_preview, [_walk(0.95, 0.9)] * (withdrawal.MAX_IN_A_ROW + 1))
        p = [t.proposal["walk"]["probability"] for t in trials]
        assert max(p) == p[2] and p[-1] < p[2] < 0.9  # all withdrawn by their previews, the third the likeliest
        last = trials[-1]
        assert all(t.withdrawn for t in trials) and last.status == "rejected"
        assert last.proposal["replaced_by_reoffer_of"] == trials[2].number
        assert f"trial #{trials[2].number}" in last.reason and f"{p[2]:.0%} against {p[-1]:.0%}" in last.reason
        again = s.scalars(select(Trial).where(Trial.study_id == study.id).order_by(Trial.number.desc())).first()
        assert again.number == last.number + 1 and again.status == "proposed" and not again.withdrawn
        assert again.params == trials[2].params and again.grid_index == trials[2].grid_index
        assert again.params != last.params and again.origin == trials[2].origin == "bo"
        assert again.proposal["reoffer_of"] == trials[2].number and again.proposal["in_place_of"] == last.number
        assert again.proposal["walk"] == trials[2].proposal["walk"]  # its card, with its preview folded in
        assert "the likeliest to walk" in again.proposal["why"]
        assert "9 proposals previewed in a row" in again.proposal["why"]
        # Its own preview: the same controller on the same profile, nothing to simulate.
        assert again.preview_status == "done" and again.preview_path == trials[2].preview_path
        assert again.preview["runs"] == {"walked": 4, "of": 9}
        assert queries.count(s, study.id) == 1 and withdrawal.in_a_row(s, study.id) == 0


def test_a_streak_that_ends_early_still_ends_on_its_likeliest(db, tmp_path, fallen_preview):
    """The third proposal is over the limit already and its preview does not lower it (so it ends the streak), but
    the first, withdrawn, is likelier to walk."""
    with db.session() as s:
        _, trials = _study_with_trials(s, [_walk(0.95, 0.9), _walk(0.95, 0.9), _walk(0.10, 0.9)])
        _distinct(trials)
        for t, k in zip(trials, [4, 1, 1], strict=True):
            _store(s, tmp_path, t, _with_variants(fallen_preview, [True] * k + [False] * (8 - k)))
        assert not withdrawal.lowered_under_limit(trials[2].proposal["walk"])
        assert trials[2].withdrawn and trials[2].proposal["replaced_by_reoffer_of"] == trials[0].number


def test_a_streaks_last_proposal_that_is_its_likeliest_is_offered_itself(db, tmp_path, fallen_preview):
    with db.session() as s:
        _, trials = _study_with_trials(s, [_walk(0.95, 0.9), _walk(0.10, 0.9)])
        _distinct(trials)
        for t, k in zip(trials, [0, 8], strict=True):
            _store(s, tmp_path, t, _with_variants(fallen_preview, [True] * k + [False] * (8 - k)))
        assert trials[0].withdrawn and not trials[1].withdrawn and trials[1].status == "proposed"
        assert "reoffer_of" not in trials[1].proposal


def test_with_a_walker_nothing_withdrawn_is_offered_again(db, tmp_path, fallen_preview):
    """A study with a walker runs it again in place of a controller under the floor (trials.repeats) instead."""
    with db.session() as s:
        study, trials = _study_with_trials(s, [_walk(0.95, 0.9)] * (withdrawal.MAX_IN_A_ROW + 1))
        _distinct(trials)
        walker = _with_walkers(s, study, tmp_path, fallen_preview)
        for t, k in zip(trials, [*SHARES, 0], strict=True):
            _store(s, tmp_path, t, _with_variants(fallen_preview, [True] * k + [False] * (8 - k)))
        assert not any("replaced_by_reoffer_of" in t.proposal for t in trials)
        latest = s.scalars(select(Trial).where(Trial.study_id == study.id).order_by(Trial.number.desc())).first()
        assert latest.origin == "repeat" and latest.params == walker.params


def test_a_proposal_offered_again_is_not_offered_twice(db, tmp_path, fallen_preview):
    """A batch: two proposals were pending at once, so two runs of withdrawals end one after the other over the same
    withdrawn trials. The first offers the likeliest again; the second offers the next likeliest (its own last one,
    here), never the one a pending trial holds already."""
    with db.session() as s:
        study, trials = _study_with_trials(s, [_walk(0.95, 0.9)] * 4)
        _distinct(trials)
        likeliest, other, ends_first, ends_next = trials
        for t, k in ((likeliest, 4), (other, 1)):
            _store(s, tmp_path, t, _with_variants(fallen_preview, [True] * k + [False] * (8 - k)))
        for t in (ends_first, ends_next):  # each ends its run: over the limit, its preview raised it
            t.proposal = {"walk": _walk(0.10, 0.9)}
        _store(s, tmp_path, ends_first, _with_variants(fallen_preview, [True] + [False] * 7))
        again = s.scalars(select(Trial).where(Trial.study_id == study.id).order_by(Trial.number.desc())).first()
        assert again.proposal["reoffer_of"] == likeliest.number and ends_first.withdrawn
        assert replacements.replaced(ends_first) and not replacements.replaced(likeliest)
        _store(s, tmp_path, ends_next, _with_variants(fallen_preview, [True] + [False] * 7))
        assert not ends_next.withdrawn and ends_next.status == "proposed"  # the run stops at ends_first
        offered = s.scalars(select(Trial).where(Trial.study_id == study.id, Trial.status == "proposed")).all()
        assert sorted(t.number for t in offered) == [ends_next.number, again.number]
        assert len({tuple(t.params) for t in offered}) == 2
