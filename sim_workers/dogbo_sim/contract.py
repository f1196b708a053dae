"""The worker contract: one validated job spec in, one gait result out.

The same ``evaluate`` serves grid chunks, previews and the stand-in robot; ``evaluate_batch`` reuses one
pybullet client for a chunk. The backend imports these types rather than defining its own.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from dogbo_sim.costs import Costs, costs
from dogbo_sim.dog import DogScore, DogThresholds, dog_score
from dogbo_sim.fields import ProfileText, Seconds, SpaceName
from dogbo_sim.gait import GaitLog, GaitRecord, segment
from dogbo_sim.profiles import SpeedProfile
from dogbo_sim.reactive_controller import RaibertGains
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant
from dogbo_sim.vnmc_parameters import VnmcGains

if TYPE_CHECKING:  # the simulator, and pybullet with it, loads with the first run, not with the contract's types
    from dogbo_sim.simulation import RunLog, Simulator

MAX_SECONDS = 120.0


class Trajectory(BaseModel):
    """Downsampled replay frames: time, base (x, z, pitch) and the four leg joints."""

    model_config = ConfigDict(frozen=True)

    hz: float
    columns: tuple[str, ...] = ("t", "x", "z", "pitch", "hip_0", "knee_0", "hip_1", "knee_1")
    frames: list[list[float]]
    switch_time: float | None = Field(None, description="VNMC: when it took over from the start-up controller (s)")


class JobSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    space: SpaceName = Field(description="controller parameter space, e.g. raibert5d")
    params: list[float] | Literal["default"] = "default"
    profile: ProfileText = Field("0.5", description="speed profile, e.g. '0.4x15,1.0x15,0.2x15,0x5' or '0.5'")
    seconds: Seconds = Field(5.0, le=MAX_SECONDS)
    variant: ModelVariant = Field(default_factory=ModelVariant)
    thresholds: DogThresholds = Field(default_factory=DogThresholds)
    trajectory_hz: float | None = Field(None, ge=1.0, le=200.0, description="keep replay frames at this rate")
    keep_log: bool = Field(False, description="return the 1 kHz run log (the columns a robot log has)")

    @model_validator(mode="after")
    def _valid_params(self) -> JobSpec:
        if self.params != "default":
            get_space(self.space).validate(self.params)
        return self

    def parameter_values(self) -> list[float]:
        space = get_space(self.space)
        return space.defaults if self.params == "default" else space.validate(self.params)

    def gains(self) -> RaibertGains:
        """The reactive controller's gains: the whole run's, or a VNMC run's start-up."""
        return RaibertGains(**get_space(self.space).full_raibert(self.parameter_values()))

    def vnmc_gains(self) -> VnmcGains | None:
        if get_space(self.space).controller != "vnmc":
            return None
        return VnmcGains.from_multipliers(self.parameter_values())


class JobResult(BaseModel):
    model_config = ConfigDict(frozen=True)

    spec: JobSpec
    record: GaitRecord
    dog: DogScore
    costs: Costs
    trajectory: Trajectory | None = None
    log: GaitLog | None = None

    @property
    def phi(self) -> float:
        return self.dog.phi

    @property
    def walked(self) -> bool:
        return not self.record.fell


def score_log(log: GaitLog, spec: JobSpec, *, fell: bool | None = None, torque_sq_integral: float = 0.0,
              torque_abs_integral: float = 0.0, end_reason: str | None = None) -> tuple[GaitRecord, DogScore, Costs]:
    """Gait record, DoG score and costs of a run log (simulated or the robot's)."""
    record = segment(
        log, SpeedProfile.parse(spec.profile), spec.seconds, fell=fell, torque_sq_integral=torque_sq_integral,
        torque_abs_integral=torque_abs_integral, end_reason=end_reason,
    )
    return record, dog_score(record, spec.thresholds), costs(record)


def window_phi(log: GaitLog, spec: JobSpec, window: float, record: GaitRecord) -> float:
    """phi of a run's first ``window`` s, scored as a run of that length: how a trial (a robot's log, or a
    simulation) is put on the footing of a grid that simulates ``window`` s. ``record`` is the whole run's
    record: a fall it found inside the window stays a fall; later ones are no business of the window's."""
    t0 = log.t[0]
    n = sum(1 for v in log.t if v <= t0 + window + 1e-9)
    cut = GaitLog(t=log.t[:n], com_x=log.com_x[:n], com_z=log.com_z[:n], pitch=log.pitch[:n],
                  foot_z=(log.foot_z[0][:n], log.foot_z[1][:n]),
                  contact=(log.contact[0][:n], log.contact[1][:n]) if log.contact is not None else None)
    fell = True if record.fell and record.fall_time is not None and record.fall_time <= window else None
    rec = segment(cut, SpeedProfile.parse(spec.profile), window, fell=fell)
    return dog_score(rec, spec.thresholds).phi


def _scored_part(spec: JobSpec, run: RunLog) -> GaitLog:
    """What a run is scored on: all of it, or for the VNMC the part after the switch (a run that fell in
    its start-up: its last two samples, a fall with no step)."""
    from dogbo_sim.simulation import DT

    i = 0
    if get_space(spec.space).controller == "vnmc":
        i = round(run.switch_time / DT) if run.switch_time is not None else len(run.t) - 2
    return GaitLog(t=run.t[i:], com_x=run.com_x[i:], com_z=run.com_z[i:], pitch=run.pitch[i:],
                   foot_z=(run.foot_z[0][i:], run.foot_z[1][i:]), contact=(run.contact[0][i:], run.contact[1][i:]))


def result_of(spec: JobSpec, run: RunLog) -> JobResult:
    """Score a simulated run of ``spec``."""
    log = _scored_part(spec, run)
    record, dog, cost = score_log(
        log, spec, fell=run.fell, torque_sq_integral=run.torque_sq_integral,
        torque_abs_integral=run.torque_abs_integral, end_reason=run.fall_reason or run.end_reason,
    )
    trajectory = (Trajectory(hz=run.frames_hz, frames=run.frames, switch_time=run.switch_time)
                  if run.frames_hz else None)
    return JobResult(spec=spec, record=record, dog=dog, costs=cost, trajectory=trajectory,
                     log=log if spec.keep_log else None)


def _run(sim: Simulator, spec: JobSpec) -> JobResult:
    run = sim.run(spec.gains(), SpeedProfile.parse(spec.profile), spec.seconds, spec.variant, spec.trajectory_hz,
                  vnmc=spec.vnmc_gains())
    return result_of(spec, run)


def evaluate(spec: JobSpec) -> JobResult:
    """Simulate one controller and score it."""
    from dogbo_sim.simulation import Simulator

    with Simulator() as sim:
        return _run(sim, spec)


def iter_batch(specs: Iterable[JobSpec], sim: Simulator | None = None) -> Iterator[JobResult]:
    """Evaluate specs one after another on one pybullet client (``sim``, or a new one), yielding as each
    finishes."""
    if sim is not None:
        for spec in specs:
            yield _run(sim, spec)
        return
    from dogbo_sim.simulation import Simulator

    with Simulator() as own:
        yield from iter_batch(specs, own)


def evaluate_batch(specs: Sequence[JobSpec]) -> list[JobResult]:
    return list(iter_batch(specs))


