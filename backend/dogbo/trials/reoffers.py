"""The likeliest of a streak of withdrawn proposals offered again at the streak's end, while the study has no walker.

The server withdraws a proposal whose preview took it under the study's fall risk and proposes another in its
place (``trials.withdrawal``), up to ``withdrawal.MAX_IN_A_ROW`` in a row; the one that ends the streak is offered
whatever its preview said. A study with a walker then runs that walker again if the new one is under the floor
(``trials.repeats``). A study still looking for its first walker has nothing safe to run instead, and there the end
of the streak was often its worst: on the held-out robots of benchmarks/fewer_falls.py, a cold study's second trial
was a controller whose preview fell on all 9 of its runs, after 8 withdrawn ones, one of which walked on 5 of 9. So the
streak's end offers whichever of the streak's proposals, itself included, the previews left likeliest to walk: a
withdrawn one is proposed again with its own card and preview (the same controller, profile and length: nothing to
simulate), and the one that ended the streak is withdrawn in its place, naming why.
"""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.statuses import PreviewStatus, TrialStatus
from dogbo.trials import lifecycle, repeats, replacements
from dogbo.trials.models import Trial
from dogbo.trials.study import Study


def _p_walk(trial: Trial) -> float | None:
    p = ((trial.proposal or {}).get("walk") or {}).get("probability")
    return None if p is None else float(p)


def streak(session: Session, study_id: int, before: int, longest: int) -> list[Trial]:
    """The proposals the previews withdrew just before trial number ``before`` (at most ``longest``), latest first,
    back to a trial that was not withdrawn or one that ended an earlier streak (replaced by a re-run or a re-offer);
    not those whose controller a pending trial holds already (a batch's other proposal offered it again)."""
    latest = session.scalars(select(Trial).where(Trial.study_id == study_id, Trial.number < before)
                             .order_by(Trial.number.desc()).limit(longest))
    held = {tuple(t.params) for t in session.scalars(select(Trial).where(
        Trial.study_id == study_id, Trial.status.in_(lifecycle.PENDING)))}
    out = []
    for t in latest:
        if not t.withdrawn or replacements.replaced(t):
            break
        if t.preview_status == PreviewStatus.DONE and _p_walk(t) is not None and tuple(t.params) not in held:
            out.append(t)
    return out


def reoffer_likeliest(session: Session, study: Study, trial: Trial, longest: int, actor: str) -> Trial | None:
    """At a streak's end (``trial``, its preview in, offered): if the study has no walker and a proposal of the streak
    is likelier to walk than ``trial``, withdraw ``trial`` and propose that one again in its place; the new trial, or
    None (nothing changed)."""
    p = _p_walk(trial)
    if trial.status != TrialStatus.PROPOSED or p is None or repeats.best_walker(session, study) is not None:
        return None
    rivals = streak(session, study.id, trial.number, longest)
    best = max(rivals, key=lambda t: _p_walk(t) or 0.0, default=None)
    q = _p_walk(best) if best is not None else None
    if best is None or q is None or q <= p:
        return None
    reason = (f"withdrawn before approval: trial #{best.number}, withdrawn earlier in this run of previews, is "
              f"likelier to walk ({q:.0%} against {p:.0%} with the previews) and is offered again in its place, as "
              f"the study has no walker to run again")
    why = (f"offered again: the likeliest to walk ({q:.0%}) of the {len(rivals) + 1} proposals previewed in a row "
           f"(the others' previews took them lower); the study has no walker to run again")
    proposal = {**best.proposal, "why": f"{best.proposal.get('why', '')}; {why}".lstrip("; ")}
    return replacements.in_place_of(session, study, trial, best, "reoffer", reason, best.origin, proposal, actor)
