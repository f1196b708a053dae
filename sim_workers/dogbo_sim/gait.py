"""Gait records: a run (simulated, or a robot's log) segmented into steps at touch-down.

A run is described by the same columns whatever produced it (``GaitLog``): time, CoM x and z, trunk
pitch, both foot heights, and which foot is in contact. The simulator fills them at 1 kHz; a robot log
(CSV) is read into the same structure, so one function scores both.

The step rule (``StepCounter``, one home for the simulator, which advances the speed profile on it while
it runs, and for the log scorer): a touch-down closes a step and opens the next only if the stance it
ends lasted at least ``MIN_STEP_DURATION`` (0.1 s: the paper's "chattering steps under 100 ms") and,
when the step's target speed is forward, the CoM moved forward by at least ``MIN_STEP_ADVANCE`` since
the step began. Any other touch-down (feet chattering, a scuff, a shuffle in place) is part of the step
under way. A run is a walk only if it did not fall, never went ``STALL_TIME`` without a step, and took
at least ``MIN_WALK_STEPS`` steps (or all its profile's): a chattering run is neither a step nor a walk.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from dogbo_sim.profiles import SpeedProfile

WINDOW = 0.020  # s, the start/end windows of a step
FALL_COM_HEIGHT = 0.6  # m: a log whose CoM drops below this is taken as a fall when no flag is given
CONTACT_HEIGHT = 0.03  # m above the lowest foot height: contact, when a log has foot heights only
MIN_STEP_DURATION = 0.1  # s
MIN_STEP_ADVANCE = 0.02  # m of forward CoM travel over a step whose target speed is forward
STALL_TIME = 2.0  # s without a step: the run has stopped walking (a fall)
MIN_WALK_STEPS = 3


class GaitLogError(ValueError):
    """A run log that cannot be scored; the message says what to fix."""


class StepRecord(BaseModel):
    model_config = ConfigDict(frozen=True)

    index: int
    start: float
    end: float
    stance_leg: int
    com_z_start: float
    com_z_end: float
    pitch_start: float
    pitch_end: float
    swing_rise: float  # max swing-foot height above the stance foot during the step, m
    speed: float  # mean forward CoM speed over the step, m/s
    target_speed: float

    @property
    def duration(self) -> float:
        return self.end - self.start


class GaitRecord(BaseModel):
    model_config = ConfigDict(frozen=True)

    steps: list[StepRecord]
    fell: bool
    fall_time: float | None
    x_fall: float | None  # distance walked before the fall, m
    distance: float  # CoM travel over the run, m
    duration: float  # when the run ended, s
    t_max: float  # its intended length, s
    torque_sq_integral: float = 0.0  # sum over motors of int tau^2 dt, N^2 m^2 s (0 when unknown)
    torque_abs_integral: float = 0.0
    end_reason: str = "time limit"


class GaitLog(BaseModel):
    """Columns of a run; lengths must agree. ``contact`` may be omitted for logs with foot heights."""

    t: list[float]
    com_x: list[float]
    com_z: list[float]
    pitch: list[float]
    foot_z: tuple[list[float], list[float]]
    contact: tuple[list[int], list[int]] | None = None


class StepCounter:
    """The step rule, applied touch-down by touch-down (online in the simulator, offline on a log)."""

    def __init__(self, profile: SpeedProfile, t0: float, x0: float) -> None:
        self.profile = profile
        self.steps = 0
        self.last_t = t0  # when the step under way began
        self.last_x = x0
        self._last_touchdown = t0  # the latest touch-down of any kind

    @property
    def target(self) -> float:
        """Target speed of the step under way."""
        return self.profile.target(self.steps)

    def touchdown(self, t: float, com_x: float) -> bool:
        """Whether a touch-down at time ``t`` with the CoM at ``com_x`` closes a real step (and opens the next)."""
        lasted = t - self._last_touchdown >= MIN_STEP_DURATION
        self._last_touchdown = t
        if not lasted or (self.target > 0 and com_x - self.last_x < MIN_STEP_ADVANCE):
            return False
        self.steps += 1
        self.last_t, self.last_x = t, com_x
        return True

    def stalled(self, t: float) -> bool:
        return t - self.last_t > STALL_TIME


def contacts_from_heights(foot_z: np.ndarray) -> np.ndarray:
    """Stance foot per sample from two foot-height columns: a foot touches down when it comes within
    ``CONTACT_HEIGHT`` of the ground (the lowest height seen); the stance foot is the latest to touch
    down (no double stance)."""
    ground = float(np.min(foot_z))
    near = foot_z < ground + CONTACT_HEIGHT
    stance = np.empty(foot_z.shape[1], dtype=int)
    current = int(np.argmin(foot_z[:, 0]))
    for i in range(foot_z.shape[1]):
        other = 1 - current
        if i > 0 and near[other, i] and not near[other, i - 1]:
            current = other
        stance[i] = current
    out = np.zeros_like(foot_z, dtype=int)
    out[stance, np.arange(foot_z.shape[1])] = 1
    return out


def segment(
    log: GaitLog,
    profile: SpeedProfile,
    t_max: float,
    fell: bool | None = None,
    torque_sq_integral: float = 0.0,
    torque_abs_integral: float = 0.0,
    end_reason: str | None = None,
) -> GaitRecord:
    """Cut a run into steps (real touch-down to real touch-down, ``StepCounter``) and summarize it.

    ``fell`` is the simulator's own verdict; for a log without one, a CoM below ``FALL_COM_HEIGHT`` is a
    fall. Either way, a stall (no step for ``STALL_TIME``) or fewer than ``MIN_WALK_STEPS`` steps make
    the run a fall, at the stall or at the run's end."""
    t, x, z, pitch, feet, contact = _columns(log)
    opened, stall_at = _step_openings(_touchdowns(contact), t, x, profile)
    steps = _step_records(opened, t, x, z, pitch, feet, profile)
    fell, i_fall, reason = _verdict(z, steps, profile, fell, stall_at, end_reason)
    fall_time = None
    x_fall = None
    duration = float(t[-1] - t[0])
    if fell:
        fall_time = float(t[i_fall] - t[0])
        x_fall = float(x[i_fall] - x[0])
        duration = fall_time
    return GaitRecord(
        steps=steps, fell=fell, fall_time=fall_time, x_fall=x_fall, distance=float(x[-1] - x[0]),
        duration=duration, t_max=t_max, torque_sq_integral=torque_sq_integral,
        torque_abs_integral=torque_abs_integral,
        end_reason=reason or ("fall" if fell else "log end"),
    )


def _columns(log: GaitLog) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The log's columns as arrays (t, com_x, com_z, pitch, foot_z, contact), checked: as long as time, finite,
    time strictly increasing. A log without contact columns gets them from its foot heights."""
    t = np.asarray(log.t, dtype=float)
    n = len(t)
    cols = {"com_x": log.com_x, "com_z": log.com_z, "pitch": log.pitch, "foot_z[0]": log.foot_z[0],
            "foot_z[1]": log.foot_z[1]}
    if n < 2:
        raise GaitLogError(f"run log has {n} samples; it needs at least 2")
    for name, col in cols.items():
        if len(col) != n:
            raise GaitLogError(f"run log column {name} has {len(col)} samples, but time has {n}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise GaitLogError("run log time must be finite and strictly increasing")
    x = np.asarray(log.com_x, dtype=float)
    z = np.asarray(log.com_z, dtype=float)
    pitch = np.asarray(log.pitch, dtype=float)
    feet = np.asarray(log.foot_z, dtype=float)
    for name, arr in (("com_x", x), ("com_z", z), ("pitch", pitch), ("foot_z", feet)):
        if not np.all(np.isfinite(arr)):
            raise GaitLogError(f"run log column {name} has NaN or infinite values")
    if log.contact is not None:
        if any(len(col) != n for col in log.contact):
            raise GaitLogError(f"run log contact columns must both have {n} samples")
        contact = np.asarray(log.contact, dtype=int)
    else:
        contact = contacts_from_heights(feet)
    return t, x, z, pitch, feet, contact


def _touchdowns(contact: np.ndarray) -> list[tuple[int, int]]:
    """(sample, leg) of every touch-down, in time order: the rising edges of either foot's contact; the foot in
    contact at the start opens step 0."""
    rises = [(0, int(np.argmax(contact[:, 0])))] if contact[:, 0].any() else []
    for leg in (0, 1):
        edges = np.flatnonzero((contact[leg, 1:] == 1) & (contact[leg, :-1] == 0)) + 1
        rises += [(int(i), leg) for i in edges]
    rises.sort()
    return rises


def _step_openings(rises: list[tuple[int, int]], t: np.ndarray, x: np.ndarray,
                   profile: SpeedProfile) -> tuple[list[tuple[int, int]], int | None]:
    """The touch-downs that open a step (the step rule, up to a stall), and the first sample past
    ``STALL_TIME`` without a step (from the start when nothing touched down), if any."""
    opened: list[tuple[int, int]] = []  # (sample, leg)
    counter: StepCounter | None = None
    for i, leg in rises:
        if counter is None:
            counter = StepCounter(profile, t[i], x[i])
            opened.append((i, leg))
        elif counter.stalled(t[i]):
            break
        elif counter.touchdown(t[i], x[i]):
            opened.append((i, leg))
    late = np.flatnonzero(t - (counter.last_t if counter else t[0]) > STALL_TIME)
    return opened, int(late[0]) if len(late) else None


def _step_records(opened: list[tuple[int, int]], t: np.ndarray, x: np.ndarray, z: np.ndarray, pitch: np.ndarray,
                  feet: np.ndarray, profile: SpeedProfile) -> list[StepRecord]:
    """One record per step, from the touch-down that opens it to the one that opens the next."""
    steps: list[StepRecord] = []
    for k in range(len(opened) - 1):
        i0, leg = opened[k]
        i1 = opened[k + 1][0]
        t0, t1 = t[i0], t[i1]
        start = (t >= t0) & (t < t0 + WINDOW)
        end = (t > t1 - WINDOW) & (t <= t1)
        sl = slice(i0, i1 + 1)
        rise = float(np.max(feet[1 - leg, sl] - feet[leg, sl]))
        steps.append(
            StepRecord(
                index=len(steps), start=float(t0), end=float(t1), stance_leg=leg,
                com_z_start=float(z[start].mean()), com_z_end=float(z[end].mean()),
                pitch_start=float(pitch[start].mean()), pitch_end=float(pitch[end].mean()),
                swing_rise=rise, speed=float((x[i1] - x[i0]) / (t1 - t0)),
                target_speed=profile.target(len(steps)),
            )
        )
    return steps


def _verdict(z: np.ndarray, steps: list[StepRecord], profile: SpeedProfile, fell: bool | None, stall_at: int | None,
             end_reason: str | None) -> tuple[bool, int, str | None]:
    """Whether the run fell, at which sample, and why: the given verdict (else a CoM below
    ``FALL_COM_HEIGHT``), overruled by an earlier stall, or by fewer than ``MIN_WALK_STEPS`` steps."""
    n = len(z)
    reason = end_reason
    low = np.flatnonzero(z < FALL_COM_HEIGHT)
    if fell is None:
        fell = len(low) > 0
    i_fall = int(low[0]) if len(low) else n - 1
    if stall_at is not None and (not fell or stall_at < i_fall):
        fell, i_fall, reason = True, stall_at, "no step for 2 s"
    if not fell and len(steps) < MIN_WALK_STEPS and profile.total_steps != len(steps):
        fell, i_fall, reason = True, n - 1, f"fewer than {MIN_WALK_STEPS} steps"
    return fell, i_fall, reason
