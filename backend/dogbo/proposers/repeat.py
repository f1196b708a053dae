"""Re-running the best walker when no new controller is within twice the study's fall risk.

With no candidate within the study's fall risk, the likeliest new controller is offered over the limit, saying so
(``bo_proposer``, ``neighbourhood``). Once the study has a walker, that is done only while the new controller's
fall risk is at most ``RISK_MULTIPLE`` times the study's (an operator who asks for 10% is not offered 40%) and it is
more likely to walk than to fall (``NEW_CONTROLLER_FLOOR``). Below that floor the study runs its best walker so far
again instead: a trial that does not risk the robot, that tells the lab how repeatable that walker is, and after
which the proposer goes on from the next candidate (the one skipped is withdrawn, as one whose preview fell).

Why twice: on robots unlike the model, the studies offered new controllers at 50-90% P(walk) again and again once
the walk model had learnt that no candidate met a 10% limit, and they fell 14-38% of the time (benchmarks/
fewer_falls.py, held-out family). The floor is never above the study's own limit (an operator who accepts a 70%
fall risk gets proposals down to 30%).

The walk model counts each distinct controller once (``walk_model.distinct``): a re-run says how this controller
walks, nothing new about how the simulation holds elsewhere.
"""

from __future__ import annotations

from collections.abc import Sequence

from dogbo.proposers.walk_model import WALKING_COST, controller_key

NEW_CONTROLLER_FLOOR = 0.5  # at least as likely to walk as to fall
RISK_MULTIPLE = 2.0  # at most twice the study's fall risk


def floor(limit: float) -> float:
    """The least P(walk) a new controller is offered at, under a study's limit ``limit`` (its least P(walk)): 0.8 at
    the default 10% fall risk, 0.5 from a 25% risk on, the limit itself from a 50% risk on."""
    return min(limit, max(NEW_CONTROLLER_FLOOR, 1.0 - RISK_MULTIPLE * (1.0 - limit)))


def under_floor(walk: dict | None) -> bool:
    """Whether a walk card (its preview folded in, if known) puts a new controller under the floor."""
    if not walk or walk.get("limit") is None or walk.get("probability") is None:
        return False
    return float(walk["probability"]) < floor(float(walk["limit"]))


def best_walker(params: Sequence[Sequence[float]], costs: Sequence[float]) -> int | None:
    """Of a study's scored trials (their parameters and costs, in order), the index of the cheapest walker among the
    controllers that never fell on the robot; None if none walked."""
    fell = {controller_key(p) for p, c in zip(params, costs, strict=True) if c >= WALKING_COST}
    walkers = [i for i, (p, c) in enumerate(zip(params, costs, strict=True))
               if c < WALKING_COST and controller_key(p) not in fell]
    return min(walkers, key=lambda i: costs[i]) if walkers else None


def why(best_number: int, best_cost: float, skipped: float, limit: float) -> str:
    """The repeat's reason, for its card: trial ``best_number`` run again instead of a new one at ``skipped``."""
    least = floor(limit)
    bar = "more likely to walk than to fall" if least <= NEW_CONTROLLER_FLOOR else (
        f"within twice the study's {1 - limit:.0%} fall risk")
    return (f"no new controller is {bar} on this robot (the likeliest left: {skipped:.0%} P(walk), under "
            f"{least:.0%}): trial #{best_number}, the best walker so far (cost {best_cost:.2f}), is run again in its "
            f"place; raise the fall risk to explore further")
