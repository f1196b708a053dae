"""How long a new grid would take to build on this server, for the study form: from the pace of the latest grid
this server built (the same space if it has one), scaled by the work, or, before any, from BENCHMARKS.md's
measured CPU per simulated second and the workers connected now.

The work of a grid is its points times their simulated seconds, times 1 + c K for a robust table of K variants:
only the nominal walkers run again, but they run their whole window where most fallers stop early, so each
variant costs c = 0.27 of a nominal pass (benchmarks/robust_table_cost.py, the 9-D box: 47.0 ms a point on the
model only, 147.8 ms with 8 variants).
"""

from __future__ import annotations

from pydantic import BaseModel, Field
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.grids.models import Grid
from dogbo.statuses import GridStatus

VARIANT_COST = (147.8 - 47.0) / 8 / 47.0
CPU_PER_SIMULATED_SECOND = 0.047 / 5.0  # of one worker, a 9-D point of 5 s on the model only


class GridEstimate(BaseModel):
    seconds: float = Field(description="the build's expected wall time on this server's workers")
    basis: str = Field(description="what the estimate comes from")


def work(size: int, seconds: float, variants: int) -> float:
    return size * seconds * (1.0 + VARIANT_COST * variants)


def estimate(session: Session, space: str, size: int, seconds: float, variants: int, workers: int) -> GridEstimate:
    done = select(Grid).where(Grid.status == GridStatus.COMPLETE, Grid.completed_at.is_not(None))
    latest = (session.scalars(done.where(Grid.space == space).order_by(Grid.completed_at.desc()).limit(1)).first()
              or session.scalars(done.order_by(Grid.completed_at.desc()).limit(1)).first())
    wanted = work(size, seconds, variants)
    if latest is not None:
        took = max((latest.completed_at - latest.created_at).total_seconds(), 0.0)  # type: ignore[operator]
        if took > 0:
            basis = (f"at the pace of grid {latest.id} ({latest.size:,} {latest.space} points of {latest.seconds:g} s, "
                     f"{latest.variants} variants, built in {took / 60:.1f} min)")
            return GridEstimate(seconds=wanted * took / work(latest.size, latest.seconds, latest.variants), basis=basis)
    n = max(workers, 1)
    return GridEstimate(seconds=wanted * CPU_PER_SIMULATED_SECOND / n,
                        basis=f"no grid built here yet: BENCHMARKS.md's CPU per simulated second on {n} worker"
                              f"{'s' if n != 1 else ''}")
