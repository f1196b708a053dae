"""A proposal withdrawn by the server when its preview took it under the study's fall risk.

The preview is the trial's own profile and length, simulated once the proposal exists: on the nominal model and,
on a robust table, on the table's K model variants too. The grid's table says how a controller walks 5 s at the
grid's speed; the preview says whether it holds the trial's whole profile (a controller that walks at 0.5 m/s
may fall at 1 m/s), and on how many of the variants (benchmarks/robust_preview_probe.py: the robots walked 15-35%
of the time where fewer than 3 of the 9 runs walked, 89-99% where 7 or more did). So a proposal whose folded
P(walk) (``walk_model.fold_preview``) drops under the study's limit is not offered: the server rejects it,
naming why, before an operator can approve it, and proposes another in its place. The
point is used up like any rejected one; a withdrawn trial does not count against the trial budget.

At most ``MAX_IN_A_ROW`` proposals are withdrawn in a row (since the last trial that was not): past that the
preview's proposal is offered with its risk on the card, so that a study whose candidates all fall in
simulation still gets a proposal the operator can judge. While the study has no walker, the one offered at a
streak's end is the likeliest of the streak's proposals (``trials.reoffers``).
"""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.statuses import TrialStatus
from dogbo.trials import reoffers, repeats, transitions
from dogbo.trials.models import Trial
from dogbo.trials.study import Study

MAX_IN_A_ROW = 8
ACTOR = "server (the preview)"


def in_a_row(session: Session, study_id: int, before: int | None = None) -> int:
    """How many of the study's latest trials (by number, those before number ``before`` if given) were withdrawn,
    back to one that was not."""
    q = select(Trial.withdrawn).where(Trial.study_id == study_id)
    if before is not None:
        q = q.where(Trial.number < before)
    flags = session.scalars(q.order_by(Trial.number.desc()).limit(MAX_IN_A_ROW + 1))
    n = 0
    for withdrawn in flags:
        if not withdrawn:
            break
        n += 1
    return n


def lowered_under_limit(walk: dict) -> bool:
    """Whether a walk card's preview (folded in) took its P(walk) down, and under the study's limit. A proposal
    offered over the limit (no candidate met it) is withdrawn only if its preview made it less likely still."""
    before, limit = walk.get("probability_before_preview"), walk.get("limit")
    return (walk.get("preview") is not None and before is not None and limit is not None
            and walk["probability"] < limit and walk["probability"] < before)


def preview_said(walk: dict) -> str:
    runs = walk.get("trial_runs") or {}
    if runs.get("of", 1) > 1:
        return (f"its simulated preview walked on {runs['walked']} of {runs['of']} runs (the model and "
                f"{runs['of'] - 1} variants, on the trial's own profile)")
    return "its simulated preview fell"


def withdraw_if_unsafe(session: Session, study: Study, trial: Trial) -> bool:
    """After ``trial``'s preview was stored (and folded into its ``proposal.walk``): withdraw it if it is still
    a proposal and its preview lowered its P(walk) under the study's limit (another proposal follows, up to
    ``MAX_IN_A_ROW`` in a row), or if its P(walk) is under the floor of a new controller while the study has a
    walker (that walker is run again in its place: ``trials.repeats``), or if the study has no walker and a proposal
    withdrawn just before it is likelier to walk (that one is offered again: ``trials.reoffers``)."""
    walk = (trial.proposal or {}).get("walk")
    limit = walk.get("limit") if walk else None
    if trial.status != TrialStatus.PROPOSED or walk is None or limit is None:
        return False
    if not lowered_under_limit(walk) or in_a_row(session, study.id, before=trial.number) >= MAX_IN_A_ROW:
        if reoffers.reoffer_likeliest(session, study, trial, MAX_IN_A_ROW, ACTOR) is not None:
            return True
        return repeats.replace_with_repeat(session, study, trial, ACTOR) is not None
    reason = (f"withdrawn before approval: {preview_said(walk)}, so P(walk) fell from "
              f"{100 * walk['probability_before_preview']:.0f}% to {100 * walk['probability']:.0f}%, under the "
              f"study's {100 * limit:.0f}%; another proposal takes its place")
    transitions.reject(session, trial, trial.version, reason, ACTOR)
    trial.withdrawn = True
    return True
