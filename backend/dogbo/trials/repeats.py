"""The study's best walker run again in place of a new controller under the floor (``proposers.repeat``).

Two moments decide it: a proposal whose card holds its trial runs already (a neighbour of a known controller) is
checked as it is recorded (``proposing.record_plan``); a grid proposal once its preview is folded in
(``withdrawal.withdraw_if_unsafe``). Either way the new controller is withdrawn, naming why, and the repeat takes
its place at once with the walker's own preview (the same controller, profile and length): nothing to simulate.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.proposers import repeat
from dogbo.statuses import PreviewStatus, TrialOrigin, TrialStatus
from dogbo.trials import queries, transitions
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
    transitions.reject(session, trial, trial.version, (
        f"withdrawn before approval: P(walk) {walk['probability']:.0%} is under {repeat.floor(limit):.0%}, the least "
        f"a new controller is offered at under this study's fall risk; trial #{best.number}, the best walker so far, "
        f"is run again in its place"), actor)
    trial.withdrawn = True
    trial.proposal = {**trial.proposal, "replaced_by_repeat_of": best.number}
    shared = best.preview_status == PreviewStatus.DONE  # a walker approved before its preview finished has none
    again = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=list(best.params),
                  grid_index=best.grid_index, grid_row=best.grid_row, origin=TrialOrigin.REPEAT,
                  status=TrialStatus.PROPOSED, preview=dict(best.preview) if shared else None,
                  preview_status=best.preview_status if shared else PreviewStatus.NONE,
                  preview_path=best.preview_path if shared else None,
                  proposal={"kernel": TrialOrigin.REPEAT.value, "repeat_of": best.number, "in_place_of": trial.number,
                            "why": repeat.why(best.number, float(best.cost), float(walk["probability"]), limit)})
    session.add(again)
    session.flush()
    record(session, actor, "trial", again.id, "propose",
           after={"params": again.params, "grid_index": again.grid_index, "repeat_of": best.number})
    return again
