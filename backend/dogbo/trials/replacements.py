"""One proposal withdrawn by the server and another proposed at once in its place, with a controller the study has
previewed already: the best walker run again (``trials.repeats``), or a proposal of the same run of withdrawals
offered again (``trials.reoffers``). The new trial shares the source's preview (the same controller, profile and
length: nothing to simulate) when the source has one.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from dogbo.audit.service import record
from dogbo.statuses import PreviewStatus, TrialStatus
from dogbo.trials import queries, transitions
from dogbo.trials.models import Trial
from dogbo.trials.study import Study

# How a withdrawn trial names the one that took its place, by the kind of replacement.
LINKS = ("repeat", "reoffer")


def replaced(trial: Trial) -> bool:
    """Whether a withdrawn trial's place went at once to another the server proposed: no further proposal follows it,
    and it ends a run of withdrawals."""
    return any(f"replaced_by_{link}_of" in (trial.proposal or {}) for link in LINKS)


def in_place_of(session: Session, study: Study, trial: Trial, source: Trial, link: str, reason: str, origin: str,
                proposal: dict, actor: str) -> Trial:
    """Withdraw the proposal ``trial`` (rejected with ``reason``, ``proposal.replaced_by_<link>_of``) and propose
    ``source``'s controller in its place (``proposal`` with ``<link>_of`` and ``in_place_of`` added); the new trial."""
    transitions.reject(session, trial, trial.version, reason, actor)
    trial.withdrawn = True
    trial.proposal = {**trial.proposal, f"replaced_by_{link}_of": source.number}
    shared = source.preview_status == PreviewStatus.DONE  # a walker approved before its preview finished has none
    again = Trial(study_id=study.id, number=queries.next_number(session, study.id), params=list(source.params),
                  grid_index=source.grid_index, grid_row=source.grid_row, origin=origin, status=TrialStatus.PROPOSED,
                  preview=dict(source.preview) if shared else None,
                  preview_status=PreviewStatus.DONE if shared else PreviewStatus.NONE,
                  preview_path=source.preview_path if shared else None,
                  proposal={**proposal, f"{link}_of": source.number, "in_place_of": trial.number})
    session.add(again)
    session.flush()
    record(session, actor, "trial", again.id, "propose",
           after={"params": again.params, "grid_index": again.grid_index, f"{link}_of": source.number})
    return again
