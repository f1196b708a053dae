"""A proposal withdrawn by the server when its preview fell and took it under the study's fall risk.

The preview is the nominal model on the trial's own profile and length, simulated once the proposal exists.
The grid's table says how a controller walks 5 s at the grid's speed; the preview says whether it holds the
trial's whole profile (a controller that walks at 0.5 m/s may fall at 1 m/s). A preview fall is strong
evidence (benchmarks/fewer_falls.py: most robot falls of grid proposals had a falling preview), so a
proposal whose folded P(walk) (``walk_model.fold_preview``) drops under the study's limit is not offered: the
server rejects it, naming why, before an operator can approve it, and proposes another in its place. The
point is used up like any rejected one; a withdrawn trial does not count against the trial budget.

At most ``MAX_IN_A_ROW`` proposals are withdrawn in a row (since the last trial that was not): past that the
preview's proposal is offered with its risk on the card, so that a study whose candidates all fall in
simulation still gets a proposal the operator can judge.
"""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.studies.models import Study
from dogbo.trials import transitions
from dogbo.trials.models import Trial

MAX_IN_A_ROW = 8
ACTOR = "server (the preview fell)"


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


def withdraw_if_unsafe(session: Session, study: Study, trial: Trial) -> bool:
    """After ``trial``'s preview was stored (and folded into its ``proposal.walk``): withdraw it if it is still
    a proposal, the preview fell and its P(walk) is now under the study's limit."""
    walk = (trial.proposal or {}).get("walk")
    limit = walk.get("limit") if walk else None
    if (trial.status != "proposed" or walk is None or limit is None or walk.get("preview") != "fell"
            or walk["probability"] >= limit):
        return False
    if in_a_row(session, study.id, before=trial.number) >= MAX_IN_A_ROW:
        return False
    reason = (f"withdrawn before approval: its simulated preview fell, so P(walk) fell from "
              f"{100 * walk['probability_before_preview']:.0f}% to {100 * walk['probability']:.0f}%, under the "
              f"study's {100 * limit:.0f}%; another proposal takes its place")
    transitions.reject(session, trial, trial.version, reason, ACTOR)
    trial.withdrawn = True
    return True
