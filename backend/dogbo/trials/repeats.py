"""The study's best walker run again in place of a new controller under the floor (``proposers.repeat``).

Two moments decide it: a proposal whose card holds its trial runs already (a neighbour of a known controller) is
checked as it is recorded (``proposing.record_plan``); a grid proposal once its preview is folded in
(``withdrawal.withdraw_if_unsafe``). Either way the new controller is withdrawn, naming why, and the repeat takes
its place at once with the walker's own preview (the same controller, profile and length): nothing to simulate.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from dogbo.proposers import repeat
from dogbo.statuses import TrialOrigin, TrialStatus
from dogbo.trials import queries, replacements
from dogbo.trials.models import Trial
from dogbo.trials.study import Study


def best_walker(session: Session, study: Study) -> Trial | None:
    """The study's cheapest scored walker among the controllers that never fell on its robot."""
    scored = queries.scored_trials(session, study)
    i = repeat.best_walker([t.params for t in scored], [float(t.cost) for t in scored])
    return None if i is None else scored[i]


def replace_with_repeat(session: Session, study: Study, trial: Trial, actor: str) -> Trial | None:
    """Withdraw the proposal ``trial``, which its walk card puts under the floor, and propose the study's best walker
    again in its place; None (nothing changed) when it is not a proposal or the study has no walker yet (a cold study
    still looking for one is offered the likeliest controller, over its limit)."""
    walk = (trial.proposal or {}).get("walk") or {}
    if trial.status != TrialStatus.PROPOSED or not repeat.under_floor(walk):
        return None
    best = best_walker(session, study)
    if best is None:
        return None
    limit = float(walk["limit"])
    reason = (f"withdrawn before approval: P(walk) {walk['probability']:.0%} is under {repeat.floor(limit):.0%}, the "
              f"least a new controller is offered at under this study's fall risk; trial #{best.number}, the best "
              f"walker so far, is run again in its place")
    proposal = {"kernel": TrialOrigin.REPEAT.value,
                "why": repeat.why(best.number, float(best.cost), float(walk["probability"]), limit)}
    return replacements.in_place_of(session, study, trial, best, "repeat", reason, TrialOrigin.REPEAT, proposal, actor)
