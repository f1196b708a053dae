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

STATUSES = ("proposed", "approved", "rejected", "running", "completed", "aborted", "failed")
ACTIONS: dict[str, tuple[frozenset[str], str]] = {
    "approve": (frozenset({"proposed"}), "approved"),
    "reject": (frozenset({"proposed"}), "rejected"),
    "start": (frozenset({"approved"}), "running"),
    "abort": (frozenset({"approved", "running"}), "aborted"),
    "fail": (frozenset({"running"}), "failed"),
    "retry": (frozenset({"failed"}), "approved"),
    "complete": (frozenset({"running", "completed"}), "completed"),
}
# Trials that hold a grid point: it is never proposed again while they stand.
OCCUPYING = frozenset({"proposed", "approved", "running", "completed", "rejected", "aborted", "failed"})
PENDING = frozenset({"proposed", "approved", "running"})
# Trials with a cost the optimizer learns from: results, and aborts scored as falls.
SCORED = frozenset({"completed", "aborted"})


def check_move(action: str, current: str) -> str:
    """The status after ``action`` from ``current``; a 409 naming the current state if illegal."""
    allowed, target = ACTIONS[action]
    if current not in allowed:
        raise conflict(
            f"cannot {action} a trial that is {current}; {action} is allowed from {', '.join(sorted(allowed))}",
            status=current,
        )
    return target
