"""Re-running the best walker when no new controller is more likely to walk than to fall.

With no candidate within the study's fall risk, the likeliest new controller is offered over the limit, saying so
(``bo_proposer``, ``neighbourhood``). Below ``NEW_CONTROLLER_FLOOR`` that is a controller the walk model expects to
fall more often than not: on robots unlike the model the studies offered such proposals (at 1-50%) again and
again, and they fell 55-85% of the time (benchmarks/fewer_falls.py, held-out family). Then the study runs its best
walker so far again instead: a trial that does not risk the robot, that tells the lab how repeatable that walker
is, and after which the proposer goes on from the next candidate (the one skipped is withdrawn, as one whose
preview fell). The floor is never above the study's own limit (an operator who accepts a 70% fall risk gets
proposals down to 30%).

The walk model counts each distinct controller once (``walk_model.distinct``): a re-run says how this controller
walks, nothing new about how the simulation holds elsewhere.
"""

from __future__ import annotations

from collections.abc import Sequence

from dogbo.proposers.walk_model import WALKING_COST, controller_key

NEW_CONTROLLER_FLOOR = 0.5


def floor(limit: float) -> float:
    """The least P(walk) a new controller is offered at, under a study's limit ``limit`` (its least P(walk))."""
    return min(NEW_CONTROLLER_FLOOR, limit)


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
    return (f"no new controller is more likely to walk than to fall on this robot (the likeliest left: "
            f"{skipped:.0%} P(walk), under the study's {1 - limit:.0%} fall risk and under {floor(limit):.0%}): "
            f"trial #{best_number}, the best walker so far (cost {best_cost:.2f}), is run again in its place; raise "
            f"the fall risk to explore further")
