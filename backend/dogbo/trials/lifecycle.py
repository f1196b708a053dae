"""The trial state machine: every status change of a trial goes through ``check_move``.

    proposed -> approved -> running -> completed
    proposed -> rejected                  (with a reason; never proposed again)
    approved | running -> aborted         (with a reason; scored as a fall, or abandoned)
    running -> failed                     (could not be scored)
    failed -> approved                    (retry: it runs again)
    completed -> completed                (a corrected result; the old one stays in the audit log)

A hardware trial never runs unapproved: ``running`` is reachable only from ``approved``.
"""

from __future__ import annotations

from dogbo.core.errors import conflict
from dogbo.statuses import TrialAction as A
from dogbo.statuses import TrialStatus as S

STATUSES: tuple[S, ...] = tuple(S)
# action: (the states it is allowed from, the state it leads to)
ACTIONS: dict[A, tuple[frozenset[S], S]] = {
    A.APPROVE: (frozenset({S.PROPOSED}), S.APPROVED),
    A.REJECT: (frozenset({S.PROPOSED}), S.REJECTED),
    A.START: (frozenset({S.APPROVED}), S.RUNNING),
    A.ABORT: (frozenset({S.APPROVED, S.RUNNING}), S.ABORTED),
    A.FAIL: (frozenset({S.RUNNING}), S.FAILED),
    A.RETRY: (frozenset({S.FAILED}), S.APPROVED),
    A.COMPLETE: (frozenset({S.RUNNING, S.COMPLETED}), S.COMPLETED),
}
# Trials that hold a grid point: it is never proposed again while they stand.
OCCUPYING = frozenset({S.PROPOSED, S.APPROVED, S.RUNNING, S.COMPLETED, S.REJECTED, S.ABORTED, S.FAILED})
PENDING = frozenset({S.PROPOSED, S.APPROVED, S.RUNNING})
# Trials with a cost the optimizer learns from: results, and aborts scored as falls.
SCORED = frozenset({S.COMPLETED, S.ABORTED})


def allowed_actions(current: str) -> list[A]:
    """The actions the state machine allows from ``current``, in ``TrialAction``'s order (the UI's buttons)."""
    return [action for action, (allowed, _) in ACTIONS.items() if current in allowed]


def check_move(action: str, current: str) -> str:
    """The status after ``action`` from ``current``; a 409 naming the current state if illegal."""
    allowed, target = ACTIONS[action]
    if current not in allowed:
        raise conflict(
            f"cannot {action} a trial that is {current}; {action} is allowed from {', '.join(sorted(allowed))}",
            status=current,
        )
    return target
